//! `PUT /v1/subjects/{id}/skeleton`: a subject's ASF skeleton on its own (plain or gzip), for
//! AMC-only uploads, verify without an `asf` part, and generation.

use super::AppState;
use super::auth::{Auth, RequestId};
use super::error::{ApiResult, Problem};
use super::subjects::SubjectView;
use axum::Json;
use axum::body::Bytes;
use axum::extract::{Path, State};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Skeleton routes (the upload body limit).
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(set_skeleton))
}

#[utoipa::path(put, path = "/v1/subjects/{subject_id}/skeleton", tag = "samples",
    params(("subject_id" = String, Path)),
    request_body(content = String, content_type = "application/octet-stream",
        description = "The ASF file, plain or gzip"),
    responses(
        (status = 200, description = "Stored; it replaces an earlier skeleton", body = SubjectView),
        (status = 404, description = "No such subject", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Unreadable ASF, or joint channels other than the stored skeleton's or the active model's", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["enroll"])))]
async fn set_skeleton(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Path(subject_id): Path<String>,
    body: Bytes,
) -> ApiResult<Json<SubjectView>> {
    let row = state
        .service
        .set_skeleton(&who, &subject_id, body.to_vec(), request_id.as_deref())
        .await?;
    Ok(Json(row.into()))
}
