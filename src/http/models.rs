//! `/v1/subjects/{id}/models`: immutable model versions, and activating one.

use super::AppState;
use super::auth::{Auth, RequestId};
use super::error::{ApiResult, Problem};
use crate::service::rfc3339;
use crate::store::ModelRow;
use axum::Json;
use axum::extract::{Path, State};
use serde::Serialize;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Model version routes.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_models))
        .routes(routes!(get_model))
        .routes(routes!(activate_model))
}

/// One immutable model version.
#[derive(Debug, Serialize, ToSchema)]
struct ModelView {
    subject_id: String,
    version: i64,
    /// Whether this version serves.
    active: bool,
    #[schema(format = DateTime)]
    created_at: String,
    /// Feature extraction and HMM settings that produced it.
    pipeline: String,
    /// Samples it was trained on.
    sample_ids: Vec<String>,
    /// The EM fit report.
    #[schema(value_type = Object)]
    fit_report: serde_json::Value,
    /// What enrollment modelled and found: `frame_rate_hz`; `steady_walking_only`; `samples`,
    /// per sample its `name` (sample id), `frames`, `kept` ranges and `dropped` ranges with a
    /// `reason` (`standing`, `backward`, `sideways`, `turning`, `irregular`, `short_stretch`),
    /// frames `start` to `end` (exclusive, 0-based), `kept_s` and `dropped_s`; and `warnings`
    /// (`code`: `broad_model`, `walk_mismatch` or `little_steady_walking`; `message`; the
    /// `sample` concerned, if one). Absent for versions trained before reports existed.
    #[schema(value_type = Option<Object>)]
    enrollment: Option<serde_json::Value>,
}

/// The enrollment report stored in a model version, if it has one.
pub(super) fn enrollment_of(row: &ModelRow) -> Option<serde_json::Value> {
    let mut model: serde_json::Value = serde_json::from_str(&row.model_json).ok()?;
    match model.get_mut("enrollment")?.take() {
        serde_json::Value::Null => None,
        report => Some(report),
    }
}

fn model_view(row: ModelRow, active: Option<i64>) -> ModelView {
    ModelView {
        enrollment: enrollment_of(&row),
        active: active == Some(row.version),
        subject_id: row.subject_id,
        version: row.version,
        created_at: rfc3339(row.created_at),
        pipeline: row.pipeline,
        sample_ids: serde_json::from_str(&row.sample_ids).unwrap_or_default(),
        fit_report: serde_json::from_str(&row.fit_report_json).unwrap_or_default(),
    }
}

#[derive(Debug, Serialize, ToSchema)]
struct ModelList {
    active_version: Option<i64>,
    models: Vec<ModelView>,
}

#[utoipa::path(get, path = "/v1/subjects/{subject_id}/models", tag = "models",
    params(("subject_id" = String, Path)),
    responses(
        (status = 200, description = "Every version, oldest first", body = ModelList),
        (status = 404, description = "No such subject", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["read"])))]
async fn list_models(
    State(state): State<AppState>,
    Auth(who): Auth,
    Path(subject_id): Path<String>,
) -> ApiResult<Json<ModelList>> {
    let (subject, rows) = state.service.models(&who, &subject_id).await?;
    Ok(Json(ModelList {
        active_version: subject.active_version,
        models: rows
            .into_iter()
            .map(|r| model_view(r, subject.active_version))
            .collect(),
    }))
}

#[utoipa::path(get, path = "/v1/subjects/{subject_id}/models/{version}", tag = "models",
    params(("subject_id" = String, Path), ("version" = i64, Path)),
    responses(
        (status = 200, description = "The version and its fit report", body = ModelView),
        (status = 404, description = "No such version", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["read"])))]
async fn get_model(
    State(state): State<AppState>,
    Auth(who): Auth,
    Path((subject_id, version)): Path<(String, i64)>,
) -> ApiResult<Json<ModelView>> {
    let (subject, row) = state.service.model(&who, &subject_id, version).await?;
    Ok(Json(model_view(row, subject.active_version)))
}

#[utoipa::path(post, path = "/v1/subjects/{subject_id}/models/{version}/activate", tag = "models",
    params(("subject_id" = String, Path), ("version" = i64, Path)),
    responses(
        (status = 200, description = "The version now serves", body = ModelView),
        (status = 404, description = "No such version", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["enroll"])))]
async fn activate_model(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Path((subject_id, version)): Path<(String, i64)>,
) -> ApiResult<Json<ModelView>> {
    let (subject, row) = state
        .service
        .activate_model(&who, &subject_id, version, request_id.as_deref())
        .await?;
    Ok(Json(model_view(row, subject.active_version)))
}
