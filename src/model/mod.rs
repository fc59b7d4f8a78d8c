//! Subject models: training a person's gait HMM from walks, scoring walks, the model file.

mod config;
mod error;
mod subject_model;
mod train;
mod validate;

pub use config::TrainConfig;
pub use error::ModelError;
pub use subject_model::{
    Calibration, CohortStats, MIN_COHORT_SD, MODEL_FORMAT_VERSION, ModelScore, SubjectModel,
    TrainingSummary, median,
};
pub use train::{
    TrainingWalk, train_from_features, train_subject, train_subject_with_progress,
    training_features,
};
pub use validate::{MAX_CHANNELS, MAX_STATES};
