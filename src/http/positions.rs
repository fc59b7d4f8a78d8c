//! `POST /v1/positions`: joint positions of an uploaded walk, for players such as the console.

use super::AppState;
use super::auth::Auth;
use super::error::Problem;
use super::upload::{UploadRejection, WalkForm, WalkUpload};
use crate::service::ServiceError;
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Media type of the positions stream.
const NDJSON: &str = "application/x-ndjson";

/// Positions routes.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(positions))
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
    Ok((
        [
            (header::CONTENT_TYPE, NDJSON),
            (header::CACHE_CONTROL, "no-store"),
        ],
        body,
    )
        .into_response())
}
