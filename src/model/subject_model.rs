//! The persisted model of one subject: feature layout, normalisation, HMM and how it was trained.

use super::config::TrainConfig;
use super::enrollment::EnrollmentReport;
use super::error::ModelError;
use crate::features::{FeatureLayout, Normalisation, Projection, extract_features, walk_features};
use crate::generation::{GaitStyle, GenerationInput};
use crate::hmm::{FitReport, GaussianHmm};
use crate::hmm::{
    conditional_log_likelihoods, frame_log_likelihoods, weighted_emission_log_densities,
};
use crate::mocap::{Motion, Skeleton};
use nalgebra::{DMatrix, DVector};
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
    /// Optional PCA reduction after normalisation.
    pub projection: Option<Projection>,
    /// Optional per-feature stream weights (joint weighting).
    pub weights: Option<DVector<f64>>,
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
    /// What generation needs beyond the HMM (durations, cycle shape, root motion, joint ranges);
    /// `None` for models trained on plain feature matrices or with PCA features.
    #[serde(default)]
    pub style: Option<GaitStyle>,
    /// Why no style could be learnt, when it could not.
    #[serde(default)]
    pub style_error: Option<String>,
    /// The rig of a subject enrolled from BVH walks, on which their walks are generated; `None`
    /// for subjects enrolled from AMC (generation then takes their ASF).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rig: Option<Skeleton>,
    /// For a model of segment directions, which do not determine joint angles: a joint-angle
    /// model of the same walks, which generation uses; `None` otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<Box<SubjectModel>>,
    /// For a joint-angle model: a model of rig-independent segment directions of the same walks,
    /// which scores walks captured on other rigs; `None` otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cross_rig: Option<Box<SubjectModel>>,
    /// What enrollment modelled of each sample and what it found; `None` for models trained on
    /// plain feature matrices or written before enrollment reports existed.
    #[serde(default)]
    pub enrollment: Option<EnrollmentReport>,
    /// Its scores on the shipped impostor cohort (Z-norm); `None` in models written before it.
    #[serde(default)]
    pub cohort: Option<CohortStats>,
}

/// Smallest cohort spread a model may store: Z-norm divides by it.
pub const MIN_COHORT_SD: f64 = 0.05;

/// A model's normalised scores on walks of people it was not trained on, for Z-norm: an impostor
/// scores about 0 after `(score - mean) / sd` whatever the model's breadth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CohortStats {
    /// Mean normalised score of the cohort walks.
    pub mean: f64,
    /// Their standard deviation.
    pub sd: f64,
    /// Cohort walks scored.
    pub walks: usize,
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

    /// Raw features of a walk captured on `skeleton` in this model's layout (segment layouts need
    /// the skeleton; joint-angle layouts read the motion's channels).
    pub fn walk_features(
        &self,
        skeleton: &Skeleton,
        motion: &Motion,
    ) -> Result<DMatrix<f64>, ModelError> {
        walk_features(skeleton, motion, &self.layout).map_err(|source| ModelError::Features {
            walk: "probe".into(),
            source,
        })
    }

    /// Raw features to the HMM's feature space, with each frame's residual log density when a
    /// projection discards dimensions.
    pub fn to_model_space(
        &self,
        raw: &DMatrix<f64>,
    ) -> Result<(DMatrix<f64>, Vec<f64>), ModelError> {
        let z = self
            .normalisation
            .apply(raw)
            .map_err(|source| ModelError::Features {
                walk: "probe".into(),
                source,
            })?;
        Ok(match &self.projection {
            Some(projection) => {
                let residual = projection.residual_log_densities(&z);
                (projection.project(&z), residual)
            }
            None => {
                let frames = z.nrows();
                (z, vec![0.0; frames])
            }
        })
    }

    /// The HMM's feature space back to raw joint angles (rows = frames).
    pub fn from_model_space(&self, y: &DMatrix<f64>) -> Result<DMatrix<f64>, ModelError> {
        let z = match &self.projection {
            Some(projection) => projection.reconstruct(y),
            None => y.clone(),
        };
        self.normalisation
            .invert(&z)
            .map_err(|source| ModelError::Features {
                walk: "generated".into(),
                source,
            })
    }

    /// Per-frame conditional log-likelihoods `log p(x_t | x_<t)` of raw features, on the raw-angle
    /// scale (weighted by joint when the model has weights).
    pub fn frame_log_likelihoods(&self, raw: &DMatrix<f64>) -> Result<Vec<f64>, ModelError> {
        let (y, residual) = self.to_model_space(raw)?;
        let conditionals = match &self.weights {
            Some(weights) => conditional_log_likelihoods(
                &weighted_emission_log_densities(&self.hmm, &y, weights)?,
                self.hmm.startprob(),
                self.hmm.transmat(),
            ),
            None => frame_log_likelihoods(&self.hmm, &y)?,
        };
        let jacobian = self.normalisation.log_jacobian_per_frame();
        Ok(conditionals
            .into_iter()
            .zip(residual)
            .map(|(value, residual)| value + residual + jacobian)
            .collect())
    }

    /// The median per-frame log-likelihood of one training walk given as its stretches.
    pub(super) fn training_frame_median(&self, pieces: &[DMatrix<f64>]) -> Result<f64, ModelError> {
        let mut values = Vec::new();
        for x in pieces {
            values.extend(self.frame_log_likelihoods(x)?);
        }
        Ok(median(values))
    }

    /// The frame rate of the walks the model was trained on (CMU's 120 Hz when not recorded).
    pub fn frame_rate_hz(&self) -> f64 {
        self.enrollment
            .as_ref()
            .map_or(crate::mocap::CMU_FRAME_RATE_HZ, |e| e.frame_rate_hz)
    }

    /// Scores raw features (rows = frames in this model's layout).
    pub fn score_features(&self, raw: &DMatrix<f64>) -> Result<ModelScore, ModelError> {
        let frames = raw.nrows();
        let log_likelihood: f64 = self.frame_log_likelihoods(raw)?.iter().sum();
        Ok(ModelScore {
            log_likelihood,
            log_likelihood_per_frame: log_likelihood / frames.max(1) as f64,
            frames,
        })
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

    /// Everything a generator needs, for this subject's skeleton (from the joint-angle model
    /// kept beside a model of segment directions).
    pub fn generation_input<'a>(
        &'a self,
        skeleton: &'a Skeleton,
    ) -> Result<GenerationInput<'a>, ModelError> {
        if let Some(generator) = &self.generator {
            return generator.generation_input(skeleton);
        }
        let style = self.style.as_ref().ok_or_else(|| {
            ModelError::Invalid(format!(
                "the model of `{}` cannot generate walks: {}",
                self.subject,
                self.style_error
                    .as_deref()
                    .unwrap_or("it has no generation style")
            ))
        })?;
        Ok(GenerationInput {
            hmm: &self.hmm,
            normalisation: &self.normalisation,
            layout: &self.layout,
            style,
            skeleton,
        })
    }

    /// Gives the model, and the models kept beside it, the subject id `subject`.
    pub fn rename(&mut self, subject: &str) {
        self.subject = subject.to_string();
        for beside in [&mut self.generator, &mut self.cross_rig]
            .into_iter()
            .flatten()
        {
            beside.rename(subject);
        }
    }

    /// The model as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Reads a model from JSON and [validates](SubjectModel::validate) it: other format
    /// versions, inconsistent shapes and implausible numbers are refused. Its generation style
    /// is read at the precision a learnt one is stored with.
    pub fn from_json(text: &str) -> Result<SubjectModel, ModelError> {
        let mut value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ModelError::Invalid(e.to_string()))?;
        let version = value
            .get("format_version")
            .and_then(serde_json::Value::as_u64);
        if version != Some(u64::from(MODEL_FORMAT_VERSION)) {
            return Err(match version.and_then(|v| u32::try_from(v).ok()) {
                Some(found) => ModelError::UnsupportedVersion {
                    found,
                    supported: MODEL_FORMAT_VERSION,
                },
                None => ModelError::Invalid("format_version: missing or not a number".into()),
            });
        }
        super::validate::check_matrix_shapes(&value)?;
        round_styles(&mut value);
        let model: SubjectModel =
            serde_json::from_value(value).map_err(|e| ModelError::Invalid(e.to_string()))?;
        model.validate()?;
        Ok(model)
    }
}

/// Brings the styles of a model's JSON and of the models kept beside it to the precision a
/// learnt style has.
fn round_styles(model: &mut serde_json::Value) {
    if let Some(style) = model.get_mut("style") {
        crate::generation::round_style_numbers(style);
    }
    for beside in ["generator", "cross_rig"] {
        if let Some(beside) = model.get_mut(beside) {
            round_styles(beside);
        }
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
