//! Cross-cutting layers: request ids, per-route metrics, problem+json for framework errors,
//! request size limits, security and cache headers.

use super::AppState;
use super::error::{PROBLEM_JSON, Problem};
use axum::body::to_bytes;
use axum::extract::{MatchedPath, Request, State};
use axum::http::{HeaderName, HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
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

/// Refuses a request whose target or header block exceeds the configured sizes, as problem+json
/// (hyper itself only stops far larger ones).
pub async fn request_limits(
    State(state): State<AppState>,
    request: Request,
    next: Next,
) -> Response {
    let target = request
        .uri()
        .path_and_query()
        .map_or(0, |p| p.as_str().len());
    if target > state.config.max_uri_bytes {
        return Problem::for_status(StatusCode::URI_TOO_LONG)
            .detail(format!(
                "the request target has {target} bytes; at most {} are accepted",
                state.config.max_uri_bytes
            ))
            .into_response();
    }
    let headers: usize = request
        .headers()
        .iter()
        .map(|(name, value)| name.as_str().len() + value.len() + 4)
        .sum();
    if headers > state.config.max_header_bytes {
        return Problem::for_status(StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE)
            .detail(format!(
                "the request headers have {headers} bytes; at most {} are accepted",
                state.config.max_header_bytes
            ))
            .into_response();
    }
    next.run(request).await
}

/// The policy of every response other than the console's and the docs page's: nothing may load
/// from it, and nothing may frame it.
const API_POLICY: &str = "default-src 'none'; frame-ancestors 'none'";

/// The docs page's policy: its own scripts and styles (Swagger UI sets styles from script and
/// uses data: icons), nothing from elsewhere, no framing.
const DOCS_POLICY: &str = "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; \
    img-src 'self' data:; connect-src 'self'; object-src 'none'; base-uri 'none'; \
    form-action 'self'; frame-ancestors 'none'";

/// Security headers on every response: a Content-Security-Policy (the console sets its own),
/// no MIME sniffing, no framing, no referrer; and `Cache-Control: no-store` on every API answer
/// (keys, decisions, walks and templates must not sit in caches) unless the route set one.
pub async fn security_headers(request: Request, next: Next) -> Response {
    let path = request.uri().path().to_string();
    let mut response = next.run(request).await;
    let headers = response.headers_mut();
    let policy = if path == "/docs" || path.starts_with("/docs/") {
        DOCS_POLICY
    } else {
        API_POLICY
    };
    if !headers.contains_key(header::CONTENT_SECURITY_POLICY) {
        headers.insert(
            header::CONTENT_SECURITY_POLICY,
            HeaderValue::from_static(policy),
        );
    }
    headers.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    headers.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    if !headers.contains_key(header::REFERRER_POLICY) {
        headers.insert(
            header::REFERRER_POLICY,
            HeaderValue::from_static("no-referrer"),
        );
    }
    if path.starts_with("/v1/") && !headers.contains_key(header::CACHE_CONTROL) {
        headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    }
    response
}
