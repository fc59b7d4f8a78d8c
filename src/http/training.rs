//! Training as a job: `POST /v1/subjects/{id}/train` answers 202 with the job's URL.

use super::AppState;
use super::auth::{Auth, RequestId};
use super::error::{ApiResult, Problem};
use super::idempotent::{self, Created};
use crate::service::{Fingerprint, Scope, rfc3339};
use crate::store::JobRow;
use axum::Json;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::Response;
use serde::Serialize;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Training routes.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(start_training))
        .routes(routes!(get_job))
}

/// A training job.
#[derive(Debug, Serialize, ToSchema)]
struct JobView {
    id: String,
    subject_id: String,
    /// `queued`, `running`, `succeeded`, `failed` or `cancelled`.
    state: String,
    /// 0 to 1.
    progress: f64,
    #[schema(format = DateTime)]
    created_at: String,
    #[schema(format = DateTime)]
    updated_at: String,
    /// The version produced (and activated) on success.
    model_version: Option<i64>,
    /// Why it failed.
    error: Option<String>,
    /// On success, the enrollment warnings of the version produced (`code`: `broad_model`,
    /// `walk_mismatch` or `little_steady_walking`; `message`; the `sample` concerned, if one);
    /// the version's `enrollment` holds the whole report.
    #[schema(value_type = Vec<Object>)]
    warnings: Vec<serde_json::Value>,
}

impl From<JobRow> for JobView {
    fn from(job: JobRow) -> Self {
        JobView {
            id: job.id,
            subject_id: job.subject_id,
            state: job.state,
            progress: job.progress,
            created_at: rfc3339(job.created_at),
            updated_at: rfc3339(job.updated_at),
            model_version: job.model_version,
            error: job.error,
            warnings: Vec::new(),
        }
    }
}

#[utoipa::path(post, path = "/v1/subjects/{subject_id}/train", tag = "training",
    params(("subject_id" = String, Path),
        ("Idempotency-Key" = Option<String>, Header, description = "Makes retries safe")),
    responses(
        (status = 202, description = "Queued; poll the Location; the old version serves until the new one is active", body = JobView,
            headers(("location" = String, description = "The job's URL"))),
        (status = 404, description = "No such subject", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "No samples yet", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Training queue full", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["enroll"])))]
async fn start_training(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Path(subject_id): Path<String>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    who.require(Scope::Enroll)?;
    let fingerprint = Fingerprint::new("POST /v1/subjects/{subject_id}/train")
        .field("subject", subject_id.as_bytes());
    let key = idempotent::key_of(&headers);
    idempotent::run(
        &state,
        &who,
        key,
        fingerprint,
        Some(&subject_id),
        || async {
            let job = state
                .service
                .start_training(&who, &subject_id, request_id.as_deref())
                .await?;
            let location = format!("/v1/jobs/{}", job.id);
            Ok(Created::json(StatusCode::ACCEPTED, &JobView::from(job))
                .at(location)
                .about(&subject_id))
        },
    )
    .await
}

#[utoipa::path(get, path = "/v1/jobs/{job_id}", tag = "training",
    params(("job_id" = String, Path)),
    responses(
        (status = 200, description = "State and progress", body = JobView),
        (status = 404, description = "No such job", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["read"])))]
async fn get_job(
    State(state): State<AppState>,
    Auth(who): Auth,
    Path(job_id): Path<String>,
) -> ApiResult<Json<JobView>> {
    let job = state.service.job(&who, &job_id).await?;
    let produced = job.model_version.map(|v| (job.subject_id.clone(), v));
    let mut view = JobView::from(job);
    if let Some((subject_id, version)) = produced
        && let Ok((_, row)) = state.service.model(&who, &subject_id, version).await
    {
        view.warnings = super::models::enrollment_of(&row)
            .and_then(|mut report| match report.get_mut("warnings")?.take() {
                serde_json::Value::Array(warnings) => Some(warnings),
                _ => None,
            })
            .unwrap_or_default();
    }
    Ok(Json(view))
}
