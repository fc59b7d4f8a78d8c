//! Request context extractors: the authenticated key (Bearer) and the request id.

use super::AppState;
use super::error::ApiError;
use crate::service::{Principal, ServiceError};
use axum::extract::FromRequestParts;
use axum::http::header::AUTHORIZATION;
use axum::http::request::Parts;

/// The caller, authenticated by `Authorization: Bearer <key>` (never a URL parameter) and
/// charged one token of its rate limit.
#[derive(Debug, Clone)]
pub struct Auth(pub Principal);

impl FromRequestParts<AppState> for Auth {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        let header = parts
            .headers
            .get(AUTHORIZATION)
            .and_then(|value| value.to_str().ok())
            .ok_or(ServiceError::Unauthenticated)?;
        let (scheme, token) = header
            .split_once(' ')
            .ok_or(ServiceError::Unauthenticated)?;
        if !scheme.eq_ignore_ascii_case("bearer") {
            return Err(ServiceError::Unauthenticated.into());
        }
        let principal = state.service.authenticate(token.trim()).await?;
        tracing::Span::current().record("key_id", principal.key_id.as_str());
        Ok(Auth(principal))
    }
}

/// The request id set by the request-id layer (`x-request-id`).
#[derive(Debug, Clone)]
pub struct RequestId(pub Option<String>);

impl RequestId {
    /// As an optional string slice.
    pub fn as_deref(&self) -> Option<&str> {
        self.0.as_deref()
    }
}

impl<S: Send + Sync> FromRequestParts<S> for RequestId {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        Ok(RequestId(
            parts
                .headers
                .get(super::middleware::REQUEST_ID)
                .and_then(|v| v.to_str().ok())
                .map(str::to_string),
        ))
    }
}
