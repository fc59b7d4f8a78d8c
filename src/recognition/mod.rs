//! Identification: scoring walks against enrolled models, deciding match or unknown, baselines.

mod compact;
mod dtw;
mod identify;
mod probe_rate;
mod quality;
mod screen;

pub use compact::{CompactError, CompactModel, Layouts, MAX_COMPACT_STATES};
pub use dtw::dtw_distance;
pub use identify::{
    Candidate, DEFAULT_THRESHOLD, Decision, Identification, IdentifyOptions, UnknownReason,
    Verification, decide, identify, rank, score_gallery, verify,
};
pub use probe_rate::{gallery_rate_hz, probe_at_rate};
pub use quality::{Quality, QualityOptions, assess_quality};
pub use screen::{Probe, Screened, screen_scores, shortlist};
