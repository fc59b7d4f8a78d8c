//! Identification: scoring walks against enrolled models, deciding match or unknown, baselines.

mod cohort;
mod compact;
mod dtw;
mod gallery;
mod identify;
mod normalisation;
mod prescreen;
mod probe_rate;
mod quality;
mod screen;

pub use cohort::{COHORT_WINDOW_FRAMES, Cohort, CohortError, CohortWalk};
pub use compact::{CompactError, CompactModel, Layouts, MAX_COMPACT_STATES};
pub use dtw::dtw_distance;
pub use gallery::{
    GalleryEntry, ProbeFeatures, SHORTLIST_EXTRA, finish, finish_with_background,
    finish_with_backgrounds, score_exactly, shortlist_gallery, shortlist_gallery_with,
};
pub use identify::{
    Candidate, DEFAULT_THRESHOLD, Decision, Identification, IdentifyOptions, REFERENCE_THRESHOLD,
    UnknownReason, Verification, decide, identify, rank, score_gallery, score_gallery_with,
    score_walk, verify,
};
pub use normalisation::{
    RawScore, ScoreNormalisation, T_NORM_COHORT, calibrate, cohort_scores, cohort_stats, normalise,
    reference_score, shipped_segment_ubm, shipped_ubm, shipped_ubms, stats_of, ubm_ratio, z_norm,
};
pub use prescreen::{PrescreenPolicy, SAMPLED_FRAMES, SampledProbe, prescreen_medians};
pub use probe_rate::{gallery_rate_hz, probe_at_rate};
pub use quality::{Quality, QualityOptions, assess_quality};
pub use screen::{Probe, Screened, screen_scores, shortlist};
