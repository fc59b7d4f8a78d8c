//! Scores that mean the same for every model, however broad: Z-norm against the shipped impostor
//! cohort (statistics stored with each model version), a likelihood ratio against the shipped
//! universal background model, T-norm against the other models' scores for the probe, and ZT-norm.
//!
//! Every option starts from the reference score (median frame against the model's own training
//! fit, in nats per frame per channel). A broad model loses little on anybody's walk, so its
//! reference scores of impostors sit high; Z-norm measures a probe in units of the model's own
//! impostor spread above its own impostor mean, so an impostor scores about 0 under every model.

use super::cohort::Cohort;
use crate::model::{CohortStats, MIN_COHORT_SD, SubjectModel, median};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use std::sync::OnceLock;

/// Other models' scores a T-norm uses: the best this many (the top of the cohort, as adaptive
/// S-norm does), so the screening shortlist always holds them.
pub const T_NORM_COHORT: usize = 16;

/// How candidates' scores are made comparable across models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScoreNormalisation {
    /// Against the model's own training fit only (the score before cohorts; wolves win).
    Reference,
    /// Z-norm: the reference score in units of the model's impostor spread above its impostor
    /// mean, both measured on the shipped cohort at training.
    ZNorm,
    /// Median per-frame log-likelihood ratio against the universal background model, per channel.
    #[default]
    Ubm,
    /// T-norm: the reference score against the other models' reference scores for the probe.
    TNorm,
    /// Z-norm, then T-norm over the other models' Z-norm scores.
    ZtNorm,
}

impl ScoreNormalisation {
    /// Every option, the default first.
    pub const ALL: [ScoreNormalisation; 5] = [
        ScoreNormalisation::Ubm,
        ScoreNormalisation::Reference,
        ScoreNormalisation::ZNorm,
        ScoreNormalisation::TNorm,
        ScoreNormalisation::ZtNorm,
    ];

    /// The decision threshold that means the same for every model under this option. Z-norm
    /// scores are impostor standard deviations: 3.0 accepts about 0.1 % of a normal impostor
    /// distribution; T-norm and ZT-norm likewise, over the other models; the UBM ratio accepts a
    /// walk its model fits at least a quarter nat per frame per channel better than the background.
    pub const fn default_threshold(self) -> f64 {
        match self {
            ScoreNormalisation::Reference => super::identify::REFERENCE_THRESHOLD,
            ScoreNormalisation::ZNorm | ScoreNormalisation::TNorm | ScoreNormalisation::ZtNorm => {
                3.0
            }
            ScoreNormalisation::Ubm => 0.25,
        }
    }

    /// Its name in options and answers.
    pub fn name(self) -> &'static str {
        match self {
            ScoreNormalisation::Reference => "reference",
            ScoreNormalisation::ZNorm => "z_norm",
            ScoreNormalisation::Ubm => "ubm",
            ScoreNormalisation::TNorm => "t_norm",
            ScoreNormalisation::ZtNorm => "zt_norm",
        }
    }
}

impl fmt::Display for ScoreNormalisation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ScoreNormalisation {
    type Err = String;

    fn from_str(text: &str) -> Result<ScoreNormalisation, String> {
        let wanted = text.trim().replace('-', "_").to_ascii_lowercase();
        ScoreNormalisation::ALL
            .into_iter()
            .find(|n| n.name() == wanted)
            .ok_or_else(|| {
                format!(
                    "unknown normalisation `{text}` (one of {})",
                    ScoreNormalisation::ALL
                        .map(ScoreNormalisation::name)
                        .join(", ")
                )
            })
    }
}

/// A model's unnormalised scores of one probe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawScore {
    /// The reference score (median frame against the training fit, per channel).
    pub reference: f64,
    /// The median per-frame ratio against the background model, per channel, when the
    /// background model has the model's layout.
    pub ubm_ratio: Option<f64>,
}

/// Normalised scores of one probe under every scored model: `raw[i]` and `stats[i]` of model `i`.
/// Z-norm of a model without statistics, and the ratio of a model the background model cannot
/// score (another layout), fall back to the reference score, shifted so the reference threshold
/// lands on theirs; T-norm with fewer than two other models uses Z-norm.
pub fn normalise(
    raw: &[RawScore],
    stats: &[Option<&CohortStats>],
    normalisation: ScoreNormalisation,
) -> Vec<f64> {
    let z: Vec<f64> = raw
        .iter()
        .zip(stats)
        .map(|(r, s)| z_norm(r.reference, *s))
        .collect();
    match normalisation {
        ScoreNormalisation::Reference => raw.iter().map(|r| r.reference).collect(),
        ScoreNormalisation::ZNorm => z,
        ScoreNormalisation::Ubm => raw
            .iter()
            .map(|r| {
                r.ubm_ratio.unwrap_or(
                    r.reference - super::identify::REFERENCE_THRESHOLD
                        + ScoreNormalisation::Ubm.default_threshold(),
                )
            })
            .collect(),
        ScoreNormalisation::TNorm => {
            let reference: Vec<f64> = raw.iter().map(|r| r.reference).collect();
            t_norm(&reference, &z)
        }
        ScoreNormalisation::ZtNorm => t_norm(&z, &z),
    }
}

/// `(score - mean) / sd` of the model's cohort; without statistics, the reference score shifted so
/// the reference threshold lands on the Z-norm one.
pub fn z_norm(reference: f64, stats: Option<&CohortStats>) -> f64 {
    match stats {
        Some(s) => (reference - s.mean) / s.sd.max(MIN_COHORT_SD),
        None => {
            reference - super::identify::REFERENCE_THRESHOLD
                + ScoreNormalisation::ZNorm.default_threshold()
        }
    }
}

/// Each value against the best [`T_NORM_COHORT`] of the others (`fallback[i]` where fewer than two
/// others are finite).
fn t_norm(values: &[f64], fallback: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len())
        .filter(|&i| values[i].is_finite())
        .collect();
    order.sort_by(|&a, &b| values[b].total_cmp(&values[a]).then(a.cmp(&b)));
    (0..values.len())
        .map(|i| {
            let others: Vec<f64> = order
                .iter()
                .filter(|&&j| j != i)
                .take(T_NORM_COHORT)
                .map(|&j| values[j])
                .collect();
            if others.len() < 2 {
                return fallback[i];
            }
            let (mean, sd) = mean_sd(&others);
            (values[i] - mean) / sd.max(MIN_COHORT_SD)
        })
        .collect()
}

fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, var.sqrt())
}

/// The reference score of raw features under `model`.
pub fn reference_score(model: &SubjectModel, raw: &nalgebra::DMatrix<f64>) -> Option<f64> {
    let frames = model.frame_log_likelihoods(raw).ok()?;
    Some(model.normalised_score(frames))
}

/// Z-norm statistics of `model` on `cohort`, leaving out every person whose capture the model was
/// trained on (a cohort must hold impostors only). `None` when the cohort lacks the model's
/// channels or fewer than two of its walks are left or score finitely.
pub fn cohort_stats(model: &SubjectModel, cohort: &Cohort) -> Option<CohortStats> {
    let scores: Vec<f64> = cohort_scores(model, cohort)?
        .into_iter()
        .map(|(_, score)| score)
        .collect();
    stats_of(&scores)
}

/// The reference scores of the cohort's walks under `model`, with each walk's person, leaving out
/// the people whose captures the model was trained on and the walks it cannot score finitely.
pub fn cohort_scores<'c>(model: &SubjectModel, cohort: &'c Cohort) -> Option<Vec<(&'c str, f64)>> {
    let trained_on: Vec<&str> = cohort
        .walks
        .iter()
        .filter(|w| {
            model
                .training
                .walks
                .iter()
                .any(|t| capture_name(t) == w.capture())
        })
        .map(|w| w.person.as_str())
        .collect();
    let features = cohort.features_in(&model.layout)?;
    Some(
        cohort
            .walks
            .iter()
            .zip(&features)
            .filter(|(w, _)| !trained_on.contains(&w.person.as_str()))
            .filter_map(|(w, raw)| Some((w.person.as_str(), reference_score(model, raw)?)))
            .filter(|(_, s)| s.is_finite())
            .collect(),
    )
}

/// Mean and spread (floored at [`MIN_COHORT_SD`]) of cohort scores; `None` for fewer than two.
pub fn stats_of(scores: &[f64]) -> Option<CohortStats> {
    if scores.len() < 2 {
        return None;
    }
    let (mean, sd) = mean_sd(scores);
    Some(CohortStats {
        mean,
        sd: sd.max(MIN_COHORT_SD),
        walks: scores.len(),
    })
}

/// A training walk's capture: its file name without directories and extensions (`07_01` for
/// `data/07_01.amc.gz`).
fn capture_name(walk: &str) -> &str {
    let file = walk.rsplit(['/', '\\']).next().unwrap_or(walk);
    file.split('.').next().unwrap_or(file)
}

/// Stores the model's Z-norm statistics on the shipped cohort, and those of the cross-rig model
/// kept beside it (each left as it was when the cohort cannot score it).
pub fn calibrate(model: &mut SubjectModel) {
    if let Some(stats) = cohort_stats(model, Cohort::shipped()) {
        model.cohort = Some(stats);
    }
    if let Some(cross_rig) = model.cross_rig.as_deref_mut() {
        calibrate(cross_rig);
    }
}

/// The universal background model shipped with the project: one 8-state HMM trained on the
/// shipped cohort's windows of everyone but 07, 16, 35 and 39, the people the walk-through and
/// the tests enroll (`data/cohort/ubm.json.gz`): a background must not hold the people it is
/// compared with, as a deployment's enrolled people are never in it.
pub fn shipped_ubm() -> Option<&'static SubjectModel> {
    static UBM: OnceLock<Option<SubjectModel>> = OnceLock::new();
    UBM.get_or_init(|| read_ubm(include_bytes!("../../data/cohort/ubm.json.gz")))
        .as_ref()
}

/// The background model of the rig-independent segment layout, trained on the same people's
/// walks as [`shipped_ubm`] (`data/cohort/ubm_segments.json.gz`).
pub fn shipped_segment_ubm() -> Option<&'static SubjectModel> {
    static UBM: OnceLock<Option<SubjectModel>> = OnceLock::new();
    UBM.get_or_init(|| read_ubm(include_bytes!("../../data/cohort/ubm_segments.json.gz")))
        .as_ref()
}

/// Every shipped background model, one per layout.
pub fn shipped_ubms() -> Vec<&'static SubjectModel> {
    [shipped_ubm(), shipped_segment_ubm()]
        .into_iter()
        .flatten()
        .collect()
}

fn read_ubm(gzip: &[u8]) -> Option<SubjectModel> {
    use std::io::Read;
    let mut text = String::new();
    flate2::read::GzDecoder::new(gzip)
        .take(64 << 20)
        .read_to_string(&mut text)
        .ok()?;
    SubjectModel::from_json(&text).ok()
}

/// The median per-frame log-likelihood ratio of a model's frames against the background's, per
/// channel.
pub fn ubm_ratio(model_frames: &[f64], ubm_frames: &[f64], dims: usize) -> Option<f64> {
    if model_frames.len() != ubm_frames.len() || model_frames.is_empty() {
        return None;
    }
    let ratios = model_frames
        .iter()
        .zip(ubm_frames)
        .map(|(m, u)| m - u)
        .collect();
    Some(median(ratios) / dims.max(1) as f64)
}
