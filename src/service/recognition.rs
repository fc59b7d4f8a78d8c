//! Identify (1:N) and verify (1:1) a walk against the registry, on the CPU pool: identify
//! screens the compact models and re-scores a shortlist exactly.

use super::error::ServiceError;
use super::walks;
use super::{Gallery, Principal, RegisteredModel, Scope, Scoring, Service};
use crate::features::FeatureError;
use crate::model::{ModelError, SubjectModel};
use crate::recognition::{
    Decision, GalleryEntry, IdentifyOptions, ProbeFeatures, Quality, SHORTLIST_EXTRA,
    ScoreNormalisation, UnknownReason, assess_quality, finish, shortlist_gallery, verify,
};
use std::sync::Arc;

/// A probe walk and how to judge it.
#[derive(Debug, Clone)]
pub struct IdentifyRequest {
    /// The probe's ASF (optional for verify: the claimed subject's stored skeleton is used).
    pub asf: Option<Vec<u8>>,
    /// The probe's AMC.
    pub amc: Vec<u8>,
    /// Candidates to return (1 to 100).
    pub top_k: usize,
    /// Threshold override on the normalised score.
    pub threshold: Option<f64>,
    /// Walking-speed floor of the quality gate override (0 for treadmill captures).
    pub min_speed_m_s: Option<f64>,
    /// Score normalisation (default Z-norm); another one brings its own default threshold.
    pub normalisation: Option<ScoreNormalisation>,
}

/// A candidate with the model version that scored it.
#[derive(Debug, Clone, PartialEq)]
pub struct RankedCandidate {
    /// Subject id.
    pub subject_id: String,
    /// Model version.
    pub model_version: i64,
    /// Normalised score (compared with the threshold).
    pub score: f64,
    /// Raw log-likelihood.
    pub log_likelihood: f64,
    /// Raw log-likelihood per frame.
    pub log_likelihood_per_frame: f64,
}

/// The answer to identify.
#[derive(Debug, Clone)]
pub struct Recognition {
    /// Match or unknown.
    pub decision: Decision,
    /// The matched subject.
    pub subject_id: Option<String>,
    /// Why unknown.
    pub reason: Option<UnknownReason>,
    /// Threshold applied.
    pub threshold: f64,
    /// Best first.
    pub candidates: Vec<RankedCandidate>,
    /// The quality gate.
    pub quality: Quality,
    /// Models in the gallery.
    pub gallery_size: usize,
    /// Pipeline of the models.
    pub pipeline: Option<String>,
}

/// The answer to verify.
#[derive(Debug, Clone)]
pub struct VerifyOutcome {
    /// Whether the claim is accepted.
    pub accepted: bool,
    /// The claimed subject's scores.
    pub candidate: RankedCandidate,
    /// Threshold applied.
    pub threshold: f64,
    /// The quality gate.
    pub quality: Quality,
    /// Pipeline of the model.
    pub pipeline: String,
}

/// The options of a request. The deployment owns the decision: a caller may ask for a stricter
/// threshold or speed floor than the deployment's, and only an admin key for a looser one.
fn options(
    request: &IdentifyRequest,
    who: &Principal,
    config: &super::ServiceConfig,
) -> Result<IdentifyOptions, ServiceError> {
    let mut options = IdentifyOptions::default();
    if !(1..=100).contains(&request.top_k) {
        return Err(ServiceError::invalid("top_k", "between 1 and 100"));
    }
    options.top_k = request.top_k;
    options.normalisation = request.normalisation.unwrap_or_default();
    let base = if options.normalisation == ScoreNormalisation::default() {
        config.threshold
    } else {
        options.normalisation.default_threshold()
    };
    options.threshold = base;
    options.quality.min_speed_m_s = config.min_speed_m_s;
    let admin = who.require(Scope::Admin).is_ok();
    if let Some(threshold) = request.threshold {
        if !(threshold.is_finite() && threshold.abs() <= 1e6) {
            return Err(ServiceError::invalid(
                "threshold",
                "a finite number between -1000000 and 1000000",
            ));
        }
        if threshold < base && !admin {
            return Err(ServiceError::Forbidden("admin"));
        }
        options.threshold = threshold;
    }
    if let Some(speed) = request.min_speed_m_s {
        if !(speed.is_finite() && (0.0..=100.0).contains(&speed)) {
            return Err(ServiceError::invalid(
                "min_speed_m_s",
                "a number from 0 to 100",
            ));
        }
        if speed < config.min_speed_m_s && !admin {
            return Err(ServiceError::Forbidden("admin"));
        }
        options.quality.min_speed_m_s = speed;
    }
    Ok(options)
}

/// A number for the answer: finite whatever the arithmetic did (an overflow to minus infinity
/// reads as the lowest finite value, far below any threshold).
fn finite(value: f64) -> f64 {
    if value.is_finite() {
        value
    } else if value > 0.0 {
        f64::MAX
    } else {
        f64::MIN
    }
}

fn model_error(error: ModelError) -> ServiceError {
    match error {
        ModelError::Features {
            source: source @ FeatureError::LayoutMismatch { .. },
            ..
        } => ServiceError::LayoutMismatch(format!("the walk does not fit the models: {source}")),
        ModelError::Features { source, .. } => ServiceError::invalid("amc", source.to_string()),
        other => ServiceError::Internal(other.to_string()),
    }
}

/// The gallery's entries as the pipeline sees them, beside the registry entries they belong to.
fn entries(gallery: &Gallery) -> (Vec<GalleryEntry<'_>>, Vec<&Arc<RegisteredModel>>) {
    gallery
        .iter()
        .map(|entry| {
            let scoring = match &entry.scoring {
                Scoring::Exact(model) => GalleryEntry::Exact(model),
                Scoring::Compact(compact) => GalleryEntry::Compact(compact),
            };
            (scoring, entry)
        })
        .unzip()
}

impl Service {
    /// Who is this walk? Screens every compact model, then scores the shortlist exactly: the
    /// scores, ranking and decision are those of exact scoring.
    pub async fn identify(
        &self,
        who: &Principal,
        request: IdentifyRequest,
        request_id: Option<&str>,
    ) -> Result<Recognition, ServiceError> {
        who.require(Scope::Identify)?;
        let options = options(&request, who, self.config())?;
        let asf = request.asf;
        let gallery = self.registry().snapshot();
        let limits = self.config().walks.clone();
        let amc = request.amc;
        let scan = gallery.clone();
        let keep = options.top_k + SHORTLIST_EXTRA;
        let (mut probe, quality, shortlisted) = self
            .cpu
            .run(move || -> Result<_, ServiceError> {
                let mut budget = walks::Budget::new(&limits);
                let walk = walks::read_any_walk(asf.as_deref(), &amc, &limits, &mut budget)?;
                let quality = assess_quality(&walk.skeleton, &walk.motion, &options.quality);
                let mut probe = ProbeFeatures::of_walk(walk.skeleton, walk.motion);
                let (scoring, members) = entries(&scan);
                let shortlisted =
                    shortlist_gallery(&scoring, &mut probe, keep, options.normalisation)
                        .map_err(model_error)?
                        .into_iter()
                        .map(|index| Arc::clone(members[index]))
                        .collect::<Vec<_>>();
                Ok((probe, quality, shortlisted))
            })
            .await??;
        let models = futures_util::future::try_join_all(
            shortlisted.iter().map(|entry| self.full_model(entry)),
        )
        .await?;
        let identification = self
            .cpu
            .run(move || -> Result<_, ServiceError> {
                let refs: Vec<&SubjectModel> = models.iter().map(|m| &**m).collect();
                finish(&refs, &mut probe, quality, &options).map_err(model_error)
            })
            .await??;
        let version_of = |subject: &str| gallery.get(subject).map_or(0, |m| m.version);
        let candidates = identification
            .candidates
            .iter()
            .map(|c| RankedCandidate {
                subject_id: c.subject.clone(),
                model_version: version_of(&c.subject),
                score: finite(c.score),
                log_likelihood: finite(c.log_likelihood),
                log_likelihood_per_frame: finite(c.log_likelihood_per_frame),
            })
            .collect();
        let outcome = match (&identification.decision, &identification.subject) {
            (Decision::Match, Some(subject)) => format!("match subject={subject}"),
            _ => format!("unknown reason={:?}", identification.reason).to_lowercase(),
        };
        self.audit(
            &who.key_id,
            "identify",
            identification.subject.as_deref(),
            request_id,
            &outcome,
        )
        .await;
        metrics::counter!("gaitkeeper_decisions_total", "call" => "identify",
            "decision" => match identification.decision { Decision::Match => "match", Decision::Unknown => "unknown" })
        .increment(1);
        Ok(Recognition {
            decision: identification.decision,
            subject_id: identification.subject,
            reason: identification.reason,
            threshold: identification.threshold,
            candidates,
            quality: identification.quality,
            gallery_size: gallery.len(),
            pipeline: gallery.first().map(|m| m.pipeline.to_string()),
        })
    }

    /// The active model of an existing subject: 404 for an unknown subject, 409 before training.
    pub(super) async fn active_model(
        &self,
        subject_id: &str,
    ) -> Result<std::sync::Arc<super::RegisteredModel>, ServiceError> {
        let subject = self
            .store()
            .subject(subject_id)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", subject_id))?;
        self.registry().get(&subject.id).ok_or_else(|| {
            ServiceError::NotReady(format!("subject `{subject_id}` has no trained model yet"))
        })
    }

    /// Is this walk `subject_id`'s?
    pub async fn verify(
        &self,
        who: &Principal,
        subject_id: &str,
        request: IdentifyRequest,
        request_id: Option<&str>,
    ) -> Result<VerifyOutcome, ServiceError> {
        who.require(Scope::Identify)?;
        let options = options(&request, who, self.config())?;
        let registered = self.active_model(subject_id).await?;
        // A BVH probe carries its own skeleton; an AMC one falls back to the stored ASF.
        let asf = match request.asf {
            Some(asf) => Some(asf),
            None if walks::is_bvh(&request.amc) => None,
            None => Some(
                self.store()
                    .subject_skeleton(subject_id)
                    .await?
                    .ok_or_else(|| {
                        ServiceError::invalid(
                            "asf",
                            "the subject has no stored skeleton; upload one",
                        )
                    })?,
            ),
        };
        let limits = self.config().walks.clone();
        let amc = request.amc;
        let model = self.full_model(&registered).await?;
        let verification = self
            .cpu
            .run(move || -> Result<_, ServiceError> {
                let mut budget = walks::Budget::new(&limits);
                let walk = walks::read_any_walk(asf.as_deref(), &amc, &limits, &mut budget)?;
                verify(&model, &walk.skeleton, &walk.motion, &options).map_err(model_error)
            })
            .await??;
        self.audit(
            &who.key_id,
            "verify",
            Some(subject_id),
            request_id,
            if verification.accepted {
                "accepted"
            } else {
                "rejected"
            },
        )
        .await;
        Ok(VerifyOutcome {
            accepted: verification.accepted,
            candidate: RankedCandidate {
                subject_id: subject_id.to_string(),
                model_version: registered.version,
                score: finite(verification.candidate.score),
                log_likelihood: finite(verification.candidate.log_likelihood),
                log_likelihood_per_frame: finite(verification.candidate.log_likelihood_per_frame),
            },
            threshold: verification.threshold,
            quality: verification.quality,
            pipeline: registered.pipeline.to_string(),
        })
    }
}
