//! `POST /v1/identify` and `POST /v1/subjects/{id}/verify`: a walk in, a decision out.

use super::AppState;
use super::auth::{Auth, RequestId};
use super::error::Problem;
use super::upload::{UploadRejection, WalkForm, WalkParts, WalkUpload};
use crate::recognition::{Decision, UnknownReason};
use crate::service::{IdentifyRequest, RankedCandidate, ServiceError};
use axum::Json;
use axum::extract::{Path, Query, State};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Recognition routes.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(identify))
        .routes(routes!(verify))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
struct JudgeQuery {
    /// Candidates returned, 1 to 100 (default 5).
    #[param(minimum = 1, maximum = 100)]
    top_k: Option<usize>,
    /// A stricter decision threshold on the normalised score than the deployment's (default 3.0
    /// under Z-norm; another normalisation's own default otherwise); a looser one needs an admin
    /// key (403 otherwise).
    #[param(minimum = -1000000, maximum = 1000000)]
    threshold: Option<f64>,
    /// Score normalisation: `z_norm` (default: impostor standard deviations above the model's
    /// impostor mean, measured on the shipped cohort), `reference` (against the model's own
    /// training fit only), `ubm` (ratio against the shipped background model), `t_norm`
    /// (against the other models' scores for the walk) or `zt_norm`.
    normalisation: Option<String>,
    /// A higher walking-speed floor of the quality gate in m/s than the deployment's (default
    /// 0.1); a lower one (0 for treadmills) needs an admin key.
    #[param(minimum = 0, maximum = 100)]
    min_speed_m_s: Option<f64>,
}

/// One subject's scores.
#[derive(Debug, Serialize, ToSchema)]
struct CandidateView {
    subject_id: String,
    /// The model version that scored the walk.
    model_version: i64,
    /// The ranking key, compared with `threshold`: the normalised score under the request's
    /// `normalisation` (by default `ubm`: the median over frames of the log-likelihood ratio
    /// against the background model, nats per frame per channel).
    score: f64,
    /// Raw log-likelihood of the walk's joint angles (nats).
    log_likelihood: f64,
    /// Raw log-likelihood per frame. Not the ranking key: it only orders candidates of equal
    /// `score`.
    log_likelihood_per_frame: f64,
}

impl From<RankedCandidate> for CandidateView {
    fn from(c: RankedCandidate) -> Self {
        CandidateView {
            subject_id: c.subject_id,
            model_version: c.model_version,
            score: c.score,
            log_likelihood: c.log_likelihood,
            log_likelihood_per_frame: c.log_likelihood_per_frame,
        }
    }
}

/// The input-quality gate, separate from the match threshold.
#[derive(Debug, Serialize, ToSchema)]
struct QualityView {
    frames: usize,
    duration_s: f64,
    speed_m_s: f64,
    passed: bool,
    issues: Vec<String>,
}

impl From<crate::recognition::Quality> for QualityView {
    fn from(q: crate::recognition::Quality) -> Self {
        QualityView {
            frames: q.frames,
            duration_s: q.duration_s,
            speed_m_s: q.speed_m_s,
            passed: q.passed,
            issues: q.issues,
        }
    }
}

/// `match` or `unknown`.
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
enum DecisionView {
    Match,
    Unknown,
}

/// Why the decision is unknown.
#[derive(Debug, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
enum ReasonView {
    BelowThreshold,
    Quality,
    EmptyGallery,
}

/// Who the walk belongs to.
#[derive(Debug, Serialize, ToSchema)]
struct IdentifyView {
    decision: DecisionView,
    /// The matched subject.
    subject_id: Option<String>,
    reason: Option<ReasonView>,
    /// The threshold applied.
    threshold: f64,
    /// Best first, one per subject.
    candidates: Vec<CandidateView>,
    quality: QualityView,
    /// Subjects with a model.
    gallery_size: usize,
    /// Pipeline of the models.
    pipeline: Option<String>,
}

/// Whether the walk is the claimed subject's.
#[derive(Debug, Serialize, ToSchema)]
struct VerifyView {
    accepted: bool,
    candidate: CandidateView,
    threshold: f64,
    quality: QualityView,
    pipeline: String,
}

fn probe(mut parts: WalkParts, query: &JudgeQuery) -> Result<IdentifyRequest, UploadRejection> {
    if parts.amcs.len() != 1 {
        return Err(ServiceError::invalid("amc", "send exactly one `amc` or `bvh` part").into());
    }
    let (_, amc) = parts.amcs.remove(0);
    let normalisation = query
        .normalisation
        .as_deref()
        .map(str::parse)
        .transpose()
        .map_err(|e: String| ServiceError::invalid("normalisation", e))?;
    Ok(IdentifyRequest {
        asf: parts.asf,
        amc,
        top_k: query.top_k.unwrap_or(5),
        threshold: query.threshold,
        min_speed_m_s: query.min_speed_m_s,
        normalisation,
    })
}

#[utoipa::path(post, path = "/v1/identify", tag = "recognition", params(JudgeQuery),
    request_body(content = WalkForm, content_type = "multipart/form-data",
        description = "The probe walk: `asf` and `amc`, or one `bvh` (plain or gzip)"),
    responses(
        (status = 200, description = "Decision, threshold, top candidates", body = IdentifyView),
        (status = 403, description = "A looser threshold or speed floor than the deployment's, without an admin key", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not multipart/form-data", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Unreadable walk (with line/column), layout mismatch, or too short", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Saturated", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["identify"])))]
async fn identify(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Query(query): Query<JudgeQuery>,
    WalkUpload(parts): WalkUpload,
) -> Result<Json<IdentifyView>, UploadRejection> {
    let request = probe(parts, &query)?;
    let r = state
        .service
        .identify(&who, request, request_id.as_deref())
        .await?;
    Ok(Json(IdentifyView {
        decision: match r.decision {
            Decision::Match => DecisionView::Match,
            Decision::Unknown => DecisionView::Unknown,
        },
        subject_id: r.subject_id,
        reason: r.reason.map(|reason| match reason {
            UnknownReason::BelowThreshold => ReasonView::BelowThreshold,
            UnknownReason::Quality => ReasonView::Quality,
            UnknownReason::EmptyGallery => ReasonView::EmptyGallery,
        }),
        threshold: r.threshold,
        candidates: r.candidates.into_iter().map(CandidateView::from).collect(),
        quality: r.quality.into(),
        gallery_size: r.gallery_size,
        pipeline: r.pipeline,
    }))
}

#[utoipa::path(post, path = "/v1/subjects/{subject_id}/verify", tag = "recognition",
    params(("subject_id" = String, Path), JudgeQuery),
    request_body(content = WalkForm, content_type = "multipart/form-data",
        description = "The probe walk: `amc`, and `asf` unless the subject's stored skeleton applies; or one `bvh`"),
    responses(
        (status = 200, description = "Accepted or not, with the claimed subject's scores", body = VerifyView),
        (status = 404, description = "No such subject", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The subject has no model yet", body = Problem, content_type = "application/problem+json"),
        (status = 403, description = "A looser threshold or speed floor than the deployment's, without an admin key", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not multipart/form-data", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Unreadable walk or layout mismatch", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["identify"])))]
async fn verify(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Path(subject_id): Path<String>,
    Query(query): Query<JudgeQuery>,
    WalkUpload(parts): WalkUpload,
) -> Result<Json<VerifyView>, UploadRejection> {
    let request = probe(parts, &query)?;
    let v = state
        .service
        .verify(&who, &subject_id, request, request_id.as_deref())
        .await?;
    Ok(Json(VerifyView {
        accepted: v.accepted,
        candidate: v.candidate.into(),
        threshold: v.threshold,
        quality: v.quality.into(),
        pipeline: v.pipeline,
    }))
}
