//! The one error type of the HMM layer: parameter errors, input errors and model errors.

use thiserror::Error;

/// Everything that can go wrong in `gaitkeeper::hmm`. No input makes the engine panic; it returns one
/// of these instead.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HmmError {
    /// A fit option is out of range (a parameter error, found before any data is looked at).
    #[error("invalid option `{name}`: {reason}")]
    InvalidOption {
        /// The builder method / field name.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// `fit` was given no sequences.
    #[error("no training sequences")]
    NoSequences,
    /// A sequence has no frames.
    #[error("sequence {sequence}: no frames")]
    EmptySequence {
        /// 0-based index of the sequence.
        sequence: usize,
    },
    /// A sequence has a different number of features (columns) than expected.
    #[error("sequence {sequence}: {found} features, expected {expected}")]
    DimensionMismatch {
        /// 0-based index of the sequence.
        sequence: usize,
        /// Columns expected (the model's or the first sequence's).
        expected: usize,
        /// Columns found.
        found: usize,
    },
    /// A NaN or infinity in the input.
    #[error("sequence {sequence}: non-finite value {value} at frame {frame}, feature {feature}")]
    NonFinite {
        /// 0-based index of the sequence.
        sequence: usize,
        /// 0-based frame (row).
        frame: usize,
        /// 0-based feature (column).
        feature: usize,
        /// The offending value.
        value: f64,
    },
    /// A training sequence is shorter than the number of states of a left-right or cyclic model.
    #[error(
        "sequence {sequence}: {frames} frames is shorter than the {n_states} states of a {topology} model"
    )]
    SequenceTooShort {
        /// 0-based index of the sequence.
        sequence: usize,
        /// Its number of frames.
        frames: usize,
        /// The number of states.
        n_states: usize,
        /// The topology that needs at least one frame per state.
        topology: String,
    },
    /// Fewer distinct frames than states: clustering cannot produce `n_states` clusters.
    #[error("{frames} frames in total, fewer than the {n_states} states")]
    TooFewFrames {
        /// Total frames over all sequences.
        frames: usize,
        /// The number of states.
        n_states: usize,
    },
    /// Model parameters are inconsistent (from `from_parts` or a deserialised model).
    #[error("invalid model: {reason}")]
    InvalidModel {
        /// What is inconsistent.
        reason: String,
    },
    /// A covariance could not be factorised even with the largest jitter.
    #[error("state {state}: covariance is not positive definite ({reason})")]
    NotPositiveDefinite {
        /// 0-based state.
        state: usize,
        /// Details.
        reason: String,
    },
    /// The sequence has probability zero under the model (e.g. forbidden by the topology).
    #[error("sequence {sequence}: log-likelihood is {value} under the model")]
    NoFiniteLikelihood {
        /// 0-based index of the sequence (0 for single-sequence calls).
        sequence: usize,
        /// The non-finite value.
        value: f64,
    },
}
