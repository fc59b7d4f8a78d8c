//! Request context extractors: the authenticated key (Bearer) and the request id.

use super::AppState;
use super::error::ApiError;
use crate::service::Principal;
use axum::extract::{ConnectInfo, FromRequestParts};
use axum::http::header::AUTHORIZATION;
use axum::http::request::Parts;
use std::net::SocketAddr;

/// The caller, authenticated by `Authorization: Bearer <key>` (never a URL parameter) and
/// charged one token of its rate limit; a failure is charged to the client's address.
#[derive(Debug, Clone)]
pub struct Auth(pub Principal);

impl FromRequestParts<AppState> for Auth {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        let client = parts
            .extensions
            .get::<ConnectInfo<SocketAddr>>()
            .map(|info| info.0.ip());
        let token = parts
            .headers
            .get(AUTHORIZATION)
            .and_then(|value| value.to_str().ok())
            .and_then(|header| header.split_once(' '))
            .filter(|(scheme, _)| scheme.eq_ignore_ascii_case("bearer"))
            .map(|(_, token)| token.trim().to_string());
        let Some(token) = token else {
            return Err(state.service.authentication_failed(client).into());
        };
        let principal = state.service.authenticate(&token, client).await?;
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
