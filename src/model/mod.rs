//! Subject models: training a person's gait HMM from walks, scoring walks, the model file.

mod background;
mod config;
mod enrollment;
mod enrollment_checks;
mod enrollment_plan;
mod error;
mod frozen_channels;
mod steady_walking;
mod subject_model;
mod train;
mod validate;

pub use background::shipped_background;
pub use config::TrainConfig;
pub use enrollment::{
    DropReason, DroppedRange, EnrollmentReport, EnrollmentWarning, FrameRange, SampleReport,
    WarningCode,
};
pub use enrollment_checks::{
    BROAD_ABOVE, BROAD_ABOVE_SEGMENTS, BackgroundWalk, MISMATCH_BELOW, background_score,
    broad_above, check_enrollment, leave_one_walk_out,
};
pub use enrollment_plan::{
    MIN_STEADY_SAMPLE_S, MIN_STEADY_TOTAL_S, dropped_summary, plan_enrollment,
};
pub use error::ModelError;
pub use frozen_channels::{FROZEN_RANGE_DEG, frozen_channels};
pub use steady_walking::{
    GaitSignals, SteadyWalking, SteadyWalkingOptions, crop, find_steady_walking, gait_signals,
};
pub use subject_model::{
    Calibration, CohortStats, MIN_COHORT_SD, MODEL_FORMAT_VERSION, ModelScore, SubjectModel,
    TrainingSummary, median,
};
pub use train::{
    TrainingWalk, train_from_features, train_subject, train_subject_with_progress,
    training_features,
};
pub use validate::{MAX_CHANNELS, MAX_STATES};
