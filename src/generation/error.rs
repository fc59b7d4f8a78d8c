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
    /// Features could not be transformed.
    #[error(transparent)]
    Features(#[from] FeatureError),
    /// The HMM could not decode a walk.
    #[error(transparent)]
    Hmm(#[from] HmmError),
}
