//! Identification: scoring walks against enrolled models, deciding match or unknown, baselines.

mod dtw;
mod identify;
mod quality;

pub use dtw::dtw_distance;
pub use identify::{
    Candidate, DEFAULT_THRESHOLD, Decision, Identification, IdentifyOptions, UnknownReason,
    Verification, identify, score_gallery, verify,
};
pub use quality::{Quality, QualityOptions, assess_quality};
