//! Errors of style learning, walk generation and generation metrics.

use crate::features::FeatureError;
use crate::hmm::HmmError;

/// Why a style could not be learnt, a walk generated, or a metric computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GenerationError {
    /// No training walks, or none long enough to hold a complete gait cycle.
    #[error("not enough training data: {0}")]
    NotEnoughData(String),
    /// The skeleton lacks a bone generation needs (feet, legs).
    #[error("the skeleton has no bone `{0}`")]
    MissingBone(String),
    /// The model, normalisation, layout and style do not fit together.
    #[error("inconsistent model: {0}")]
    Inconsistent(String),
    /// A generation option out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// A style number outside what learning produces (from a damaged or crafted model file).
    #[error("implausible model: {0}")]
    Implausible(String),
    /// The walk asked for would be longer than allowed.
    #[error("the walk would have {frames} frames; at most {max_frames} are allowed")]
    TooLong {
        /// Frames the walk would have.
        frames: usize,
        /// The limit.
        max_frames: usize,
    },
    /// Generation produced a non-finite value (a degenerate model or skeleton).
    #[error("generation produced a non-finite value in {0}")]
    NonFinite(String),
    /// Features could not be transformed.
    #[error(transparent)]
    Features(#[from] FeatureError),
    /// The HMM could not decode a walk.
    #[error(transparent)]
    Hmm(#[from] HmmError),
}
