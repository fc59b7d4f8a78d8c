//! `POST /v1/subjects/{id}/generate`: a new walk in the subject's style, streamed as produced.
//!
//! The walk is generated and encoded on the CPU pool (its length is bounded), then sent in
//! chunks: AMC (default), BVH or NDJSON joint positions. No worker waits for the client; a client
//! that stops reading has its connection closed after the write timeout.

use super::AppState;
use super::auth::Auth;
use super::error::{ApiResult, Problem};
use crate::generation::Method;
use crate::service::{GenerateRequest, Scope, ServiceError, WalkFormat};
use axum::Json;
use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, header};
use axum::response::Response;
use serde::Deserialize;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Bytes per chunk sent to the client.
const CHUNK_BYTES: usize = 16 * 1024;

/// Largest seed: integers beyond 2^53 − 1 are not exact in JSON clients that read numbers as
/// doubles.
const MAX_SEED: u64 = (1 << 53) - 1;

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
    /// Seed of the sampler (default 0): the same seed gives the same walk. At most 2^53 − 1,
    /// so every JSON client can write it exactly.
    #[schema(minimum = 0, maximum = 9007199254740991_i64)]
    seed: Option<u64>,
    /// Generator (default `default`).
    method: Option<GenerationMethod>,
    /// Output format (default `amc`; the `Accept` header may also choose).
    format: Option<Format>,
    /// Leave out the capture's frame-to-frame jitter of the arms, for smooth
    /// animation curves (default false: the walk wobbles as the subject's captures do).
    smooth: Option<bool>,
}

#[utoipa::path(post, path = "/v1/subjects/{subject_id}/generate", tag = "generation",
    params(("subject_id" = String, Path)),
    request_body = GenerateBody,
    responses(
        (status = 200, description = "The walk, sent in chunks: AMC (text/plain), BVH or NDJSON joint positions",
            content(("text/plain"), ("application/x-bvh"), ("application/x-ndjson"))),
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
    let seed = body.seed.unwrap_or(0);
    if seed > MAX_SEED {
        return Err(ServiceError::invalid("seed", "an integer from 0 to 9007199254740991").into());
    }
    let request = GenerateRequest {
        cycles: body.cycles.unwrap_or(4) as usize,
        seed,
        method: match body.method.unwrap_or_default() {
            GenerationMethod::Default => Method::Default,
            GenerationMethod::Paper => Method::Paper,
        },
        format,
        smooth: body.smooth.unwrap_or(false),
    };
    let stream = state
        .service
        .generate_walk(&who, &subject_id, request)
        .await?;
    let body = stream.body;
    let chunks = (0..body.len().div_ceil(CHUNK_BYTES)).map(move |i| {
        let end = ((i + 1) * CHUNK_BYTES).min(body.len());
        Ok::<_, std::convert::Infallible>(body.slice(i * CHUNK_BYTES..end))
    });
    let mut response = Response::new(Body::from_stream(futures_util::stream::iter(chunks)));
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(format.content_type()),
    );
    if let Ok(value) = HeaderValue::from_str(&format!(
        "attachment; filename=\"generated.{}\"",
        format.extension()
    )) {
        headers.insert(header::CONTENT_DISPOSITION, value);
    }
    headers.insert("x-model-version", HeaderValue::from(stream.model_version));
    headers.insert("x-frame-count", HeaderValue::from(stream.frames as u64));
    Ok(response)
}
