//! Biometric evaluation: identification and verification rates, intervals, tests, protocols, reports.

mod cross_format;
mod identification;
mod manifest;
mod probe_conditions;
mod protocols;
mod rates;
mod report;
mod split;
mod svg;
mod verification;
mod wide_gallery;

pub use cross_format::{
    BvhWalk, CrossFormatProbe, CrossFormatResult, cross_format, cross_format_markdown,
    load_bvh_walks,
};
pub use identification::{
    ClosedSet, Confusion, OpenSet, OpenSetPoint, ProbeScores, closed_set, confusion, open_set_point,
};
pub use manifest::{Corpus, EnrolledSubject, Impostor, Manifest, Walk, combination, combinations};
pub use probe_conditions::{
    ConditionPoint, ProbeConditions, probe_conditions, probe_conditions_chart,
    probe_conditions_markdown,
};
pub use protocols::{
    Comparison, Configuration, CrossValidation, EvalOptions, MainSplitResult, OpenSetResult,
    PAPER_PPCA_LATENT_DIMS, Progress, Report, cross_validation_splits, dtw_baseline, evaluate,
    main_split, our_configurations, paper_configurations, segment_configuration,
};
pub use rates::{McNemar, Proportion};
pub use report::{PAPER_RESULTS, markdown, paper_table, write_report};
pub use split::{Method, RankBy, Split, SplitScores, run_split};
pub use svg::{Axes, Series, line_chart};
pub use verification::{OperatingPoint, Verification, operating_point};
pub use wide_gallery::{
    VerificationSummary, WideGallery, WideResult, read_wide_manifest, wide_gallery,
    wide_gallery_markdown,
};
