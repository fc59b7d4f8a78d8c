//! `POST /v1/subjects/{id}/generate`: a new walk in the subject's style, streamed as produced.
//!
//! The response is chunked: AMC (default), BVH or NDJSON joint positions, written frame by frame on
//! the CPU pool. An error after the first byte ends the stream early (the client sees a truncated
//! body, which our readers report as an incomplete frame).

use super::AppState;
use super::auth::Auth;
use super::error::{ApiResult, Problem};
use crate::generation::Method;
use crate::service::{GenerateRequest, Scope, WalkFormat};
use axum::Json;
use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, header};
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

/// Generator.
#[derive(Debug, Clone, Copy, Deserialize, ToSchema, Default)]
#[serde(rename_all = "lowercase")]
enum GenerationMethod {
    /// Semi-Markov durations, a smooth phase-aligned cycle, learnt root motion, footskate cleanup.
    #[default]
    Default,
    /// The 2004 paper's: straight lines between state means.
    Paper,
}

/// What to generate.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
struct GenerateBody {
    /// Gait cycles, 1 to 50 (default 4).
    #[schema(minimum = 1, maximum = 50)]
    cycles: Option<u32>,
    /// Seed of the sampler (default 0): the same seed gives the same walk.
    #[schema(minimum = 0)]
    seed: Option<u64>,
    /// Generator (default `default`).
    method: Option<GenerationMethod>,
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
        (status = 422, description = "Invalid options", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["generate"])))]
async fn generate(
    State(state): State<AppState>,
    Auth(who): Auth,
    Path(subject_id): Path<String>,
    headers: HeaderMap,
    Json(body): Json<GenerateBody>,
) -> ApiResult<Response> {
    who.require(Scope::Generate)?;
    let accept = headers
        .get(header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default();
    let format = match body.format {
        Some(Format::Amc) => WalkFormat::Amc,
        Some(Format::Bvh) => WalkFormat::Bvh,
        Some(Format::Ndjson) => WalkFormat::Ndjson,
        None if accept.contains("application/x-ndjson") => WalkFormat::Ndjson,
        None => WalkFormat::Amc,
    };
    let request = GenerateRequest {
        cycles: body.cycles.unwrap_or(4) as usize,
        seed: body.seed.unwrap_or(0),
        method: match body.method.unwrap_or_default() {
            GenerationMethod::Default => Method::Default,
            GenerationMethod::Paper => Method::Paper,
        },
        format,
    };
    let stream = state
        .service
        .generate_walk(&who, &subject_id, request)
        .await?;
    let chunks = futures_util::stream::unfold(stream.chunks, |mut receiver| async move {
        receiver.recv().await.map(|chunk| (chunk, receiver))
    });
    let mut response = Response::new(Body::from_stream(chunks));
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(format.content_type()),
    );
    headers.insert("x-model-version", HeaderValue::from(stream.model_version));
    headers.insert("x-frame-count", HeaderValue::from(stream.frames as u64));
    Ok(response)
}
