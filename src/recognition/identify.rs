//! Identification (1:N) and verification (1:1) of a walk against enrolled subject models.
//!
//! Every candidate gets a reference score: how much worse than that model's own training walks the
//! median frame of the probe fits, in nats per frame per dimension (the median makes it robust to
//! a stretch of frames that fits no one: a stumble, a turn). The reference score is then made
//! comparable across models by a [`ScoreNormalisation`] (Z-norm against the shipped cohort by default).
//! Candidates are ranked by the normalised score (ties by per-frame log-likelihood), and the top
//! one is accepted when its score reaches the threshold.

use super::gallery::{ProbeFeatures, finish, score_exactly};
use super::normalisation::{ScoreNormalisation, shipped_ubms};
use super::quality::{Quality, QualityOptions, assess_quality};
use crate::mocap::{Motion, Skeleton};
use crate::model::{ModelError, SubjectModel};
use serde::{Deserialize, Serialize};

/// Decision threshold on the reference score ([`ScoreNormalisation::Reference`]).
pub const REFERENCE_THRESHOLD: f64 = -2.5;

/// Default decision threshold: that of the default normalisation.
pub const DEFAULT_THRESHOLD: f64 = ScoreNormalisation::Ubm.default_threshold();

/// Options of [`identify`] and [`verify`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IdentifyOptions {
    /// Candidates returned. Default 5.
    pub top_k: usize,
    /// Threshold on the normalised score. Default [`DEFAULT_THRESHOLD`].
    pub threshold: f64,
    /// How scores are normalised across models. Default: the ratio against the background model.
    #[serde(default)]
    pub normalisation: ScoreNormalisation,
    /// The input-quality gate.
    pub quality: QualityOptions,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        IdentifyOptions {
            top_k: 5,
            threshold: DEFAULT_THRESHOLD,
            normalisation: ScoreNormalisation::default(),
            quality: QualityOptions::default(),
        }
    }
}

/// Match or unknown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Decision {
    /// The top candidate is accepted.
    Match,
    /// Nobody enrolled is accepted.
    Unknown,
}

/// Why a decision is `unknown`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnknownReason {
    /// The best normalised score is below the threshold.
    BelowThreshold,
    /// The probe failed the quality gate.
    Quality,
    /// No model could score the probe.
    EmptyGallery,
}

/// One enrolled subject's scores for the probe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Subject id.
    pub subject: String,
    /// Normalised score (higher is better; compared with the threshold).
    pub score: f64,
    /// Raw log-likelihood of the probe's joint angles (nats).
    pub log_likelihood: f64,
    /// Raw log-likelihood per frame.
    pub log_likelihood_per_frame: f64,
}

/// The answer to "who is this?".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identification {
    /// Match or unknown.
    pub decision: Decision,
    /// The matched subject.
    pub subject: Option<String>,
    /// Why the decision is unknown.
    pub reason: Option<UnknownReason>,
    /// The threshold applied.
    pub threshold: f64,
    /// Best candidates first (at most `top_k`).
    pub candidates: Vec<Candidate>,
    /// The quality gate's findings.
    pub quality: Quality,
}

/// The answer to "is this subject X?".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// Whether the claim is accepted.
    pub accepted: bool,
    /// The claimed subject's scores.
    pub candidate: Candidate,
    /// The threshold applied.
    pub threshold: f64,
    /// The quality gate's findings.
    pub quality: Quality,
}

/// Scores the probe against every model whose layout it has, with the reference score; fails
/// only if none can score it.
pub fn score_gallery(
    gallery: &[&SubjectModel],
    motion: &Motion,
) -> Result<Vec<Candidate>, ModelError> {
    score_gallery_with(gallery, motion, ScoreNormalisation::Reference)
}

/// Scores the probe against every model whose layout it has, normalised as asked; fails only if
/// none can score it.
pub fn score_gallery_with(
    gallery: &[&SubjectModel],
    motion: &Motion,
    normalisation: ScoreNormalisation,
) -> Result<Vec<Candidate>, ModelError> {
    score_exactly(
        gallery,
        &mut ProbeFeatures::new(motion.clone()),
        normalisation,
        &shipped_ubms(),
    )
}

/// Scores a walk captured on `skeleton` against every model whose layout it has (segment layouts
/// included), normalised as asked; fails only if none can score it.
pub fn score_walk(
    gallery: &[&SubjectModel],
    skeleton: &Skeleton,
    motion: &Motion,
    normalisation: ScoreNormalisation,
) -> Result<Vec<Candidate>, ModelError> {
    score_exactly(
        gallery,
        &mut ProbeFeatures::of_walk(skeleton.clone(), motion.clone()),
        normalisation,
        &shipped_ubms(),
    )
}

/// Who is this walk? Ranks the gallery and decides match or unknown.
pub fn identify(
    gallery: &[&SubjectModel],
    skeleton: &Skeleton,
    motion: &Motion,
    options: &IdentifyOptions,
) -> Result<Identification, ModelError> {
    let quality = assess_quality(skeleton, motion, &options.quality);
    finish(
        gallery,
        &mut ProbeFeatures::of_walk(skeleton.clone(), motion.clone()),
        quality,
        options,
    )
}

/// Orders candidates best first (by score, then per-frame log-likelihood, then subject id).
pub fn rank(candidates: &mut [Candidate]) {
    candidates.sort_by(|a, b| {
        b.score
            .total_cmp(&a.score)
            .then_with(|| {
                b.log_likelihood_per_frame
                    .total_cmp(&a.log_likelihood_per_frame)
            })
            .then_with(|| a.subject.cmp(&b.subject))
    });
}

/// The decision on ranked candidates (best first): match when the probe passed the quality gate
/// and the top score reaches the threshold; keeps the `top_k` best.
pub fn decide(
    mut candidates: Vec<Candidate>,
    quality: Quality,
    options: &IdentifyOptions,
) -> Identification {
    let (decision, subject, reason) = match candidates.first() {
        None => (Decision::Unknown, None, Some(UnknownReason::EmptyGallery)),
        Some(_) if !quality.passed => (Decision::Unknown, None, Some(UnknownReason::Quality)),
        Some(top) if top.score >= options.threshold => {
            (Decision::Match, Some(top.subject.clone()), None)
        }
        Some(_) => (Decision::Unknown, None, Some(UnknownReason::BelowThreshold)),
    };
    candidates.truncate(options.top_k.max(1));
    Identification {
        decision,
        subject,
        reason,
        threshold: options.threshold,
        candidates,
        quality,
    }
}

/// Is this walk the claimed subject's?
pub fn verify(
    claimed: &SubjectModel,
    skeleton: &Skeleton,
    motion: &Motion,
    options: &IdentifyOptions,
) -> Result<Verification, ModelError> {
    let quality = assess_quality(skeleton, motion, &options.quality);
    let candidate = score_exactly(
        &[claimed],
        &mut ProbeFeatures::of_walk(skeleton.clone(), motion.clone()),
        options.normalisation,
        &shipped_ubms(),
    )?
    .into_iter()
    .next()
    .ok_or(ModelError::NoWalks)?;
    Ok(Verification {
        accepted: quality.passed && candidate.score >= options.threshold,
        candidate,
        threshold: options.threshold,
        quality,
    })
}
