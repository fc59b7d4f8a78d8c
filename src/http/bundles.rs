//! Export and import of a subject's models as a portable, checksummed bundle.

use super::AppState;
use super::auth::{Auth, RequestId};
use super::error::{ApiResult, Problem};
use crate::service::Bundle;
use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Bundle routes.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(export_subject))
        .routes(routes!(import_bundle))
}

#[utoipa::path(get, path = "/v1/subjects/{subject_id}/export", tag = "bundles",
    params(("subject_id" = String, Path)),
    responses(
        (status = 200, description = "The subject and every model version (no samples); `checksum` is sha256 of `payload`", body = Bundle),
        (status = 404, description = "No such subject", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["read"])))]
async fn export_subject(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Path(subject_id): Path<String>,
) -> ApiResult<Json<Bundle>> {
    Ok(Json(
        state
            .service
            .export_subject(&who, &subject_id, request_id.as_deref())
            .await?,
    ))
}

/// The subject an import created.
#[derive(Debug, Serialize, ToSchema)]
struct Imported {
    subject_id: String,
}

#[utoipa::path(post, path = "/v1/subjects/import", tag = "bundles",
    request_body = Bundle,
    params(("Idempotency-Key" = Option<String>, Header, description = "Makes retries safe")),
    responses(
        (status = 201, description = "Imported; its active version serves at once", body = Imported,
            headers(("location" = String, description = "The subject's URL"))),
        (status = 409, description = "The subject exists", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Bad checksum or content", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["enroll"])))]
async fn import_bundle(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Json(bundle): Json<Bundle>,
) -> ApiResult<Response> {
    let subject_id = state
        .service
        .import_bundle(&who, &bundle, request_id.as_deref())
        .await?;
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, format!("/v1/subjects/{subject_id}"))],
        Json(Imported { subject_id }),
    )
        .into_response())
}
