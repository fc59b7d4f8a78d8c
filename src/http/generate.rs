//! `POST /v1/subjects/{id}/generate`: a new walk in the subject's style, streamed as produced.
//!
//! The route and its contract are fixed here; until the generation layer lands it answers 501.

use super::AppState;
use super::auth::Auth;
use super::error::{ApiResult, Problem};
use crate::service::{Scope, ServiceError};
use axum::Json;
use axum::extract::{Path, State};
use axum::response::Response;
use serde::Deserialize;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Generation routes.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(generate))
}

/// Output format of a generated walk.
#[derive(Debug, Clone, Copy, Deserialize, ToSchema, Default)]
#[serde(rename_all = "lowercase")]
enum Format {
    /// Chunked AMC for the subject's skeleton.
    #[default]
    Amc,
    /// BVH with the subject's hierarchy.
    Bvh,
    /// One JSON object of joint positions (metres) per line.
    Ndjson,
}

/// What to generate.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct GenerateBody {
    /// Gait cycles, 1 to 50 (default 4).
    #[schema(minimum = 1, maximum = 50)]
    cycles: Option<u32>,
    /// Seed of the sampler (default 0): the same seed gives the same walk.
    #[schema(minimum = 0)]
    seed: Option<u64>,
    /// Generation method (default `sample`).
    method: Option<String>,
    /// Output format (default `amc`; the `Accept` header may also choose).
    format: Option<Format>,
}

#[utoipa::path(post, path = "/v1/subjects/{subject_id}/generate", tag = "generation",
    params(("subject_id" = String, Path)),
    request_body = GenerateBody,
    responses(
        (status = 200, description = "The walk, streamed frame by frame (chunked); errors after the start travel as a trailing comment/event",
            content(("text/plain"), ("application/x-ndjson"))),
        (status = 404, description = "No such subject", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The subject has no model yet", body = Problem, content_type = "application/problem+json"),
        (status = 501, description = "Generation is not in this build yet", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["generate"])))]
async fn generate(
    State(state): State<AppState>,
    Auth(who): Auth,
    Path(subject_id): Path<String>,
    Json(_body): Json<GenerateBody>,
) -> ApiResult<Response> {
    who.require(Scope::Generate)?;
    state
        .service
        .subject(
            &crate::service::Principal {
                key_id: who.key_id.clone(),
                scopes: vec![Scope::Read],
            },
            &subject_id,
        )
        .await?;
    Err(
        ServiceError::Unavailable("walk generation is not available in this build yet".into())
            .into(),
    )
}
