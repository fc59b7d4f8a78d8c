//! Cross-cutting layers: request ids, per-route metrics, problem+json for framework errors,
//! Idempotency-Key replay.

use super::AppState;
use super::error::{PROBLEM_JSON, Problem, problem_for};
use crate::service::{IdempotencyOutcome, StoredAnswer, hash_key};
use axum::body::{Body, to_bytes};
use axum::extract::{MatchedPath, Request, State};
use axum::http::{HeaderName, HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use sha2::{Digest, Sha256};
use std::time::Instant;
use tower_http::request_id::{MakeRequestId, RequestId};

/// The request id header.
pub const REQUEST_ID: HeaderName = HeaderName::from_static("x-request-id");

/// Makes random 128-bit request ids.
#[derive(Debug, Clone, Copy, Default)]
pub struct RandomRequestId;

impl MakeRequestId for RandomRequestId {
    fn make_request_id<B>(&mut self, _: &axum::http::Request<B>) -> Option<RequestId> {
        HeaderValue::from_str(&crate::service::random_hex(16))
            .ok()
            .map(RequestId::new)
    }
}

/// Counts and times every request by method, route template and status.
pub async fn record_metrics(request: Request, next: Next) -> Response {
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    let method = request.method().to_string();
    let started = Instant::now();
    let response = next.run(request).await;
    let status = response.status().as_u16().to_string();
    metrics::counter!("gaitkeeper_http_requests_total", "method" => method.clone(),
        "route" => route.clone(), "status" => status)
    .increment(1);
    metrics::histogram!("gaitkeeper_http_request_duration_seconds", "method" => method,
        "route" => route)
    .record(started.elapsed().as_secs_f64());
    response
}

/// Turns every error answer into problem+json with the request id and path, whether it came from
/// a handler or from the framework (404, 405, 413, 408, ...).
pub async fn problem_responses(request: Request, next: Next) -> Response {
    let path = request.uri().path().to_string();
    let request_id = request
        .headers()
        .get(REQUEST_ID)
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    let response = next.run(request).await;
    let status = response.status();
    if !(status.is_client_error() || status.is_server_error()) {
        return response;
    }
    let is_problem = response
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(PROBLEM_JSON.as_bytes()));
    let (parts, body) = response.into_parts();
    let mut problem = if is_problem {
        match to_bytes(body, 1 << 20)
            .await
            .ok()
            .and_then(|b| serde_json::from_slice::<Problem>(&b).ok())
        {
            Some(problem) => problem,
            None => Problem::for_status(status),
        }
    } else {
        let bytes = to_bytes(body, 1 << 16).await.unwrap_or_default();
        let text = String::from_utf8_lossy(&bytes).trim().to_string();
        let mut problem = Problem::for_status(status);
        // Framework rejections explain themselves in plain text; keep that (never for 5xx).
        if !text.is_empty() && !status.is_server_error() {
            problem.detail = Some(text.chars().take(500).collect());
        }
        problem
    };
    problem.instance = Some(path);
    problem.request_id = request_id;
    let mut fresh = problem.into_response();
    for name in [header::RETRY_AFTER, header::WWW_AUTHENTICATE, header::ALLOW] {
        if let Some(value) = parts.headers.get(&name) {
            fresh.headers_mut().insert(name, value.clone());
        }
    }
    if let Some(value) = parts.headers.get(REQUEST_ID) {
        fresh.headers_mut().insert(REQUEST_ID, value.clone());
    }
    fresh
}

/// Header naming an idempotency key.
pub const IDEMPOTENCY_KEY: &str = "idempotency-key";

/// Replays the stored answer of a creating call sent again with the same `Idempotency-Key` by the
/// same credentials; refuses the key with another request. Only successful answers are stored.
pub async fn idempotency(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let Some(key) = request
        .headers()
        .get(IDEMPOTENCY_KEY)
        .and_then(|v| v.to_str().ok())
        .map(str::to_string)
    else {
        return next.run(request).await;
    };
    let Some(credentials) = request
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .map(hash_key)
    else {
        return next.run(request).await;
    };
    let (parts, body) = request.into_parts();
    let limit = state.config.max_upload_bytes;
    let bytes = match to_bytes(body, limit).await {
        Ok(bytes) => bytes,
        Err(_) => return Problem::for_status(StatusCode::PAYLOAD_TOO_LARGE).into_response(),
    };
    let mut hasher = Sha256::new();
    hasher.update(parts.method.as_str().as_bytes());
    hasher.update(b" ");
    hasher.update(parts.uri.to_string().as_bytes());
    if let Some(ct) = parts.headers.get(header::CONTENT_TYPE) {
        // Multipart boundaries differ between retries of the same upload: hash the type only.
        let ct = ct.to_str().unwrap_or_default();
        hasher.update(ct.split(';').next().unwrap_or_default().as_bytes());
    }
    hasher.update(b"\n");
    hasher.update(&bytes);
    let fingerprint = crate::service::hash_key(&format!("{:x}", hasher.finalize()));
    match state
        .service
        .idempotency_claim(&credentials, &key, &fingerprint)
        .await
    {
        Ok(IdempotencyOutcome::Replay(answer)) => {
            let status = StatusCode::from_u16(answer.status).unwrap_or(StatusCode::OK);
            let mut response = (status, answer.body).into_response();
            if let Ok(value) = HeaderValue::from_str(&answer.content_type) {
                response.headers_mut().insert(header::CONTENT_TYPE, value);
            }
            response
                .headers_mut()
                .insert("idempotent-replayed", HeaderValue::from_static("true"));
            return response;
        }
        Ok(IdempotencyOutcome::Proceed) => {}
        Err(error) => return problem_for(&error).into_response(),
    }
    let response = next
        .run(Request::from_parts(parts, Body::from(bytes)))
        .await;
    if !response.status().is_success() {
        if let Err(error) = state.service.idempotency_release(&credentials, &key).await {
            tracing::error!(%error, "idempotency key could not be released");
        }
        return response;
    }
    let (parts, body) = response.into_parts();
    let Ok(bytes) = to_bytes(body, 8 << 20).await else {
        return Problem::for_status(StatusCode::INTERNAL_SERVER_ERROR).into_response();
    };
    let answer = StoredAnswer {
        status: parts.status.as_u16(),
        content_type: parts
            .headers
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("application/json")
            .to_string(),
        body: bytes.to_vec(),
    };
    if let Err(error) = state
        .service
        .idempotency_complete(&credentials, &key, &answer)
        .await
    {
        tracing::error!(%error, "idempotent answer could not be stored");
    }
    Response::from_parts(parts, Body::from(bytes))
}
