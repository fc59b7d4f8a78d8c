//! Errors of training and using subject models.

use crate::features::FeatureError;
use crate::hmm::HmmError;

/// Why a model could not be trained, loaded or applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// No training walks were given.
    #[error("no training walks")]
    NoWalks,
    /// A walk could not be turned into features (layout mismatch, …).
    #[error("walk `{walk}`: {source}")]
    Features {
        /// The walk's name.
        walk: String,
        /// What went wrong.
        source: FeatureError,
    },
    /// The HMM could not be fitted or evaluated.
    #[error("{0}")]
    Hmm(#[from] HmmError),
    /// A model file of another format version.
    #[error("model format version {found} is not supported (this build reads version {supported})")]
    UnsupportedVersion {
        /// Version in the file.
        found: u32,
        /// Version this build reads.
        supported: u32,
    },
    /// A model file that is not valid JSON for a model.
    #[error("invalid model file: {0}")]
    Invalid(String),
}
