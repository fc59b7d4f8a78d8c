//! The persisted model of one subject: feature layout, normalisation, HMM and how it was trained.

use super::config::TrainConfig;
use super::error::ModelError;
use crate::features::{FeatureLayout, Normalisation, extract_features};
use crate::hmm::frame_log_likelihoods;
use crate::hmm::{FitReport, GaussianHmm};
use crate::mocap::Motion;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Version of the model file format this build writes and reads.
pub const MODEL_FORMAT_VERSION: u32 = 1;

/// What a model was trained on (names and counts only; never motion data).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingSummary {
    /// Names of the training walks.
    pub walks: Vec<String>,
    /// Frames per walk.
    pub frames: Vec<usize>,
}

/// How well the model fits its own training walks, the reference for normalised scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Median over frames of `log p(x_t | x_<t)` (raw-angle scale), for each training walk.
    pub training_frame_median: Vec<f64>,
    /// Their mean: the fit a genuine walk is compared with.
    pub reference: f64,
}

/// One subject's gait model, self-contained: it can refuse a walk whose layout differs.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SubjectModel {
    /// File format version ([`MODEL_FORMAT_VERSION`]).
    pub format_version: u32,
    /// The subject's id.
    pub subject: String,
    /// Feature channels the model expects.
    pub layout: FeatureLayout,
    /// Transform from raw joint angles to the HMM's features.
    pub normalisation: Normalisation,
    /// The gait HMM.
    pub hmm: GaussianHmm,
    /// Settings it was trained with.
    pub config: TrainConfig,
    /// How the fit went.
    pub fit_report: FitReport,
    /// Reference fit for normalised scores.
    pub calibration: Calibration,
    /// What it was trained on.
    pub training: TrainingSummary,
}

/// A walk's likelihood under one model, on the raw joint-angle scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModelScore {
    /// Total log-likelihood (nats) of the walk's raw angles.
    pub log_likelihood: f64,
    /// `log_likelihood` divided by the number of frames.
    pub log_likelihood_per_frame: f64,
    /// Frames scored.
    pub frames: usize,
}

impl SubjectModel {
    /// Raw joint-angle features of `motion` in this model's layout.
    pub fn raw_features(&self, motion: &Motion) -> Result<DMatrix<f64>, ModelError> {
        extract_features(motion, &self.layout).map_err(|source| ModelError::Features {
            walk: "probe".into(),
            source,
        })
    }

    /// Scores raw features (rows = frames in this model's layout).
    pub fn score_features(&self, raw: &DMatrix<f64>) -> Result<ModelScore, ModelError> {
        let z = self
            .normalisation
            .apply(raw)
            .map_err(|source| ModelError::Features {
                walk: "probe".into(),
                source,
            })?;
        let frames = raw.nrows();
        let log_likelihood = self.hmm.log_likelihood(&z)?
            + frames as f64 * self.normalisation.log_jacobian_per_frame();
        Ok(ModelScore {
            log_likelihood,
            log_likelihood_per_frame: log_likelihood / frames.max(1) as f64,
            frames,
        })
    }

    /// Per-frame conditional log-likelihoods of raw features, on the raw-angle scale.
    pub fn frame_log_likelihoods(&self, raw: &DMatrix<f64>) -> Result<Vec<f64>, ModelError> {
        let z = self
            .normalisation
            .apply(raw)
            .map_err(|source| ModelError::Features {
                walk: "probe".into(),
                source,
            })?;
        let jacobian = self.normalisation.log_jacobian_per_frame();
        Ok(frame_log_likelihoods(&self.hmm, &z)?
            .into_iter()
            .map(|value| value + jacobian)
            .collect())
    }

    /// The normalised score of a walk from its per-frame log-likelihoods: how much worse than the
    /// training walks its median frame fits, in nats per frame per feature dimension (0 = as well
    /// as training; genuine walks stay near 0, other people's walks fall far below).
    pub fn normalised_score(&self, frame_log_likelihoods: Vec<f64>) -> f64 {
        (median(frame_log_likelihoods) - self.calibration.reference)
            / self.layout.len().max(1) as f64
    }

    /// Scores a motion.
    pub fn score(&self, motion: &Motion) -> Result<ModelScore, ModelError> {
        self.score_features(&self.raw_features(motion)?)
    }

    /// The model as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Reads a model from JSON, refusing other format versions.
    pub fn from_json(text: &str) -> Result<SubjectModel, ModelError> {
        #[derive(Deserialize)]
        struct Header {
            format_version: u32,
        }
        let header: Header =
            serde_json::from_str(text).map_err(|e| ModelError::Invalid(e.to_string()))?;
        if header.format_version != MODEL_FORMAT_VERSION {
            return Err(ModelError::UnsupportedVersion {
                found: header.format_version,
                supported: MODEL_FORMAT_VERSION,
            });
        }
        let model: SubjectModel =
            serde_json::from_str(text).map_err(|e| ModelError::Invalid(e.to_string()))?;
        if model.layout.len() != model.hmm.n_features()
            || model.normalisation.dims() != model.layout.len()
        {
            return Err(ModelError::Invalid(format!(
                "layout has {} channels, normalisation {}, HMM {} features",
                model.layout.len(),
                model.normalisation.dims(),
                model.hmm.n_features()
            )));
        }
        Ok(model)
    }
}

/// The median of the non-NaN values (the lower middle for even counts); −∞ when there are none.
pub fn median(mut values: Vec<f64>) -> f64 {
    values.retain(|v| !v.is_nan());
    if values.is_empty() {
        return f64::NEG_INFINITY;
    }
    values.sort_by(f64::total_cmp);
    values[(values.len() - 1) / 2]
}
