//! Errors of BVH reading and writing.

/// Why a BVH text could not be read, or frames could not be written.
#[derive(Debug, thiserror::Error)]
pub enum BvhError {
    /// The text does not follow BVH syntax; `line` is 1-based.
    #[error("line {line}: {message}")]
    Syntax {
        /// 1-based line number.
        line: usize,
        /// What was expected or found.
        message: String,
    },
    /// A frame has the wrong number of values for the layout or hierarchy.
    #[error("frame has {found} values, expected {expected}")]
    FrameWidth {
        /// Values needed.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// More or fewer frames were written than the header announced.
    #[error("the header announced {announced} frames but {written} were written")]
    FrameCount {
        /// `Frames:` in the header.
        announced: usize,
        /// Frames actually written.
        written: usize,
    },
    /// A frame rate that is not a positive finite number.
    #[error("frame rate must be positive and finite, got {0}")]
    FrameRate(f64),
    /// Writing failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}
