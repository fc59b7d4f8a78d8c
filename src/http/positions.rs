//! Joint positions for players such as the console: `POST /v1/positions` of an uploaded walk,
//! `GET /v1/subjects/{subject_id}/samples/{sample_id}/positions` of a stored one.

use super::AppState;
use super::auth::Auth;
use super::error::ApiResult;
use super::error::Problem;
use super::upload::{UploadRejection, WalkForm, WalkUpload};
use crate::service::ServiceError;
use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Media type of the positions stream.
const NDJSON: &str = "application/x-ndjson";

/// Positions routes.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(positions))
        .routes(routes!(sample_positions))
}

#[utoipa::path(post, path = "/v1/positions", tag = "samples",
    request_body(content = WalkForm, content_type = "multipart/form-data",
        description = "One walk: `asf` and one `amc`, or one `bvh` (plain or gzip)"),
    responses(
        (status = 200, description = "Forward kinematics of the walk as NDJSON: a header line \
            `{\"fps\",\"units\":\"m\",\"up\":\"y\",\"joints\",\"parents\",\"frame_count\"}`, then one \
            `[[x, y, z] per joint]` line per frame. Nothing is stored; any valid key may ask.",
            content_type = "application/x-ndjson"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Not multipart/form-data", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Unreadable walk (with line/column)", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = [])))]
async fn positions(
    State(state): State<AppState>,
    Auth(who): Auth,
    WalkUpload(mut parts): WalkUpload,
) -> Result<Response, UploadRejection> {
    let asf = parts.asf.take();
    if parts.amcs.len() != 1 {
        return Err(ServiceError::invalid("amc", "send exactly one `amc` or `bvh` part").into());
    }
    let (_, amc) = parts.amcs.remove(0);
    let body = state.service.walk_positions(&who, asf, amc).await?;
    Ok(ndjson(body))
}

/// An NDJSON answer that is not cached.
fn ndjson(body: Vec<u8>) -> Response {
    (
        [
            (header::CONTENT_TYPE, NDJSON),
            (header::CACHE_CONTROL, "no-store"),
        ],
        body,
    )
        .into_response()
}

#[utoipa::path(get, path = "/v1/subjects/{subject_id}/samples/{sample_id}/positions", tag = "samples",
    params(("subject_id" = String, Path), ("sample_id" = String, Path)),
    responses(
        (status = 200, description = "Forward kinematics of a stored sample, in the NDJSON of \
            `POST /v1/positions`: the walk as it was enrolled, to replay it.",
            content_type = "application/x-ndjson"),
        (status = 403, description = "The key lacks the `enroll` scope (a `read` key never sees walks)", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such subject or sample", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["enroll"])))]
async fn sample_positions(
    State(state): State<AppState>,
    Auth(who): Auth,
    Path((subject_id, sample_id)): Path<(String, String)>,
) -> ApiResult<Response> {
    let body = state
        .service
        .sample_positions(&who, &subject_id, &sample_id)
        .await?;
    Ok(ndjson(body))
}
