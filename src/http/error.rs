//! RFC 9457 problem+json: the one error format, the one place where errors become status codes.

use crate::service::ServiceError;
use axum::Json;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// Media type of problem documents.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// A problem document (RFC 9457) with gaitkeeper's extension members.
#[derive(Debug, Clone, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct Problem {
    /// Stable identifier of the problem type, e.g. `urn:gaitkeeper:problem:not-found`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Short summary of the type.
    pub title: String,
    /// HTTP status.
    pub status: u16,
    /// What happened this time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
    /// The request path.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instance: Option<String>,
    /// The request id (also in the `x-request-id` header).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub request_id: Option<String>,
    /// The field or upload part at fault.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// 1-based line of an upload error (0 = the whole input).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line: Option<usize>,
    /// 1-based column of an upload error.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub column: Option<usize>,
    /// Stable code of an upload error or quality-gate failure, e.g. `unknown-bone`, `too-short`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub code: Option<String>,
    /// Scope the key lacks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub required_scope: Option<String>,
    /// Seconds to wait (also in `Retry-After`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub retry_after_s: Option<u64>,
    /// The 0-based position of the bundle a bulk import stopped at.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub item: Option<usize>,
    /// Bundles a stopped bulk import had stored before the failing item's batch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imported: Option<usize>,
}

impl Problem {
    /// A problem of type `slug`.
    pub fn new(status: StatusCode, slug: &str, title: &str) -> Problem {
        Problem {
            kind: format!("urn:gaitkeeper:problem:{slug}"),
            title: title.to_string(),
            status: status.as_u16(),
            detail: None,
            instance: None,
            request_id: None,
            field: None,
            line: None,
            column: None,
            code: None,
            required_scope: None,
            retry_after_s: None,
            item: None,
            imported: None,
        }
    }

    /// Sets the detail.
    pub fn detail(mut self, detail: impl Into<String>) -> Problem {
        self.detail = Some(detail.into());
        self
    }

    /// The problem for a bare framework status (404, 405, 413, 408, ...).
    pub fn for_status(status: StatusCode) -> Problem {
        let (slug, title) = match status {
            StatusCode::NOT_FOUND => ("not-found", "Not found"),
            StatusCode::METHOD_NOT_ALLOWED => ("method-not-allowed", "Method not allowed"),
            StatusCode::PAYLOAD_TOO_LARGE => ("payload-too-large", "Request body too large"),
            StatusCode::REQUEST_TIMEOUT => ("timeout", "The request took too long"),
            StatusCode::UNSUPPORTED_MEDIA_TYPE => {
                ("unsupported-media-type", "Unsupported content type")
            }
            StatusCode::NOT_ACCEPTABLE => ("not-acceptable", "Not acceptable"),
            StatusCode::UNPROCESSABLE_ENTITY => ("invalid-request", "Invalid request"),
            StatusCode::BAD_REQUEST => ("bad-request", "Bad request"),
            StatusCode::URI_TOO_LONG => ("uri-too-long", "Request line too long"),
            StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE => {
                ("headers-too-large", "Request headers too large")
            }
            StatusCode::UNAUTHORIZED => ("unauthenticated", "Authentication required"),
            StatusCode::SERVICE_UNAVAILABLE => ("unavailable", "Service unavailable"),
            s if s.is_server_error() => ("internal", "Internal server error"),
            _ => ("http-error", "Request failed"),
        };
        Problem::new(status, slug, title)
    }
}

impl IntoResponse for Problem {
    fn into_response(self) -> Response {
        let status = StatusCode::from_u16(self.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
        let retry = self.retry_after_s;
        let mut response = (status, Json(self)).into_response();
        let headers = response.headers_mut();
        headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
        if let Some(seconds) = retry {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(seconds));
        }
        if status == StatusCode::UNAUTHORIZED {
            headers.insert(
                header::WWW_AUTHENTICATE,
                HeaderValue::from_static("Bearer realm=\"gaitkeeper\""),
            );
        }
        response
    }
}

/// A service error on its way out as a problem document.
#[derive(Debug)]
pub struct ApiError(pub ServiceError);

impl From<ServiceError> for ApiError {
    fn from(error: ServiceError) -> Self {
        ApiError(error)
    }
}

fn problem(status: StatusCode, slug: &str, title: &str, error: &ServiceError) -> Problem {
    Problem::new(status, slug, title).detail(error.to_string())
}

/// Converts a service error to its problem document: the exhaustive status mapping.
pub fn problem_for(error: &ServiceError) -> Problem {
    use ServiceError as E;
    use StatusCode as S;
    match error {
        E::NotFound { .. } => problem(S::NOT_FOUND, "not-found", "Not found", error),
        E::Conflict(_) => problem(S::CONFLICT, "conflict", "Conflict", error),
        E::Invalid { field, .. } => Problem {
            field: Some(field.clone()),
            ..problem(
                S::UNPROCESSABLE_ENTITY,
                "invalid-request",
                "Invalid request",
                error,
            )
        },
        E::Upload { part, error: parse } => Problem {
            field: Some(part.clone()),
            line: Some(parse.line),
            column: parse.column,
            code: Some(parse.kind.code().to_string()),
            ..Problem::new(
                S::UNPROCESSABLE_ENTITY,
                "invalid-upload",
                "The uploaded file does not parse",
            )
            // What went wrong; where it went wrong travels once, in `field`, `line` and `column`.
            .detail(parse.kind.to_string())
        },
        E::DuplicateWalk { .. } => Problem {
            code: Some("duplicate-walk".into()),
            ..problem(
                S::CONFLICT,
                "duplicate-walk",
                "The subject already holds this walk",
                error,
            )
        },
        E::LayoutMismatch(_) => problem(
            S::UNPROCESSABLE_ENTITY,
            "layout-mismatch",
            "The walk's skeleton layout does not match",
            error,
        ),
        E::QualityGate { code, .. } => Problem {
            code: Some((*code).to_string()),
            ..problem(
                S::UNPROCESSABLE_ENTITY,
                "quality-gate",
                "The walk failed the quality gate",
                error,
            )
        },
        E::NotReady(_) => problem(
            S::CONFLICT,
            "not-ready",
            "The subject is not ready for this",
            error,
        ),
        E::Unauthenticated => Problem::new(
            S::UNAUTHORIZED,
            "unauthenticated",
            "Authentication required",
        )
        .detail("send `Authorization: Bearer <key>` with a valid, unrevoked key"),
        E::Forbidden(scope) => Problem {
            required_scope: Some((*scope).to_string()),
            ..problem(S::FORBIDDEN, "forbidden", "The key lacks a scope", error)
        },
        E::RateLimited { retry_after_s } => Problem {
            retry_after_s: Some(*retry_after_s),
            ..Problem::new(S::TOO_MANY_REQUESTS, "rate-limited", "Too many requests")
                .detail("this key exceeded its request rate")
        },
        E::Saturated { retry_after_s } => Problem {
            retry_after_s: Some(*retry_after_s),
            ..Problem::new(S::SERVICE_UNAVAILABLE, "busy", "The server is busy")
                .detail("every worker is busy and the queue is full; retry later")
        },
        E::IdempotencyMismatch => problem(
            S::UNPROCESSABLE_ENTITY,
            "idempotency-key-reused",
            "Idempotency-Key reused",
            error,
        ),
        E::IdempotencyInFlight => problem(
            S::CONFLICT,
            "idempotency-in-flight",
            "Request in progress",
            error,
        ),
        E::PayloadTooLarge(_) => problem(
            S::PAYLOAD_TOO_LARGE,
            "payload-too-large",
            "Request body too large",
            error,
        ),
        E::Unavailable(_) => problem(
            S::NOT_IMPLEMENTED,
            "not-implemented",
            "Not available in this build",
            error,
        ),
        E::ImportStopped {
            item,
            imported,
            source,
            ..
        } => {
            let inner = problem_for(source);
            // A 5xx stays opaque; a 4xx says which item and why.
            let detail = if inner.status >= 500 {
                inner.detail.clone()
            } else {
                Some(error.to_string())
            };
            Problem {
                item: Some(*item),
                imported: Some(*imported),
                detail,
                ..inner
            }
        }
        E::Internal(cause) => {
            tracing::error!(%cause, "internal error");
            Problem::new(
                S::INTERNAL_SERVER_ERROR,
                "internal",
                "Internal server error",
            )
            .detail("the error was logged; quote the request id when reporting it")
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        problem_for(&self.0).into_response()
    }
}

/// Result of a handler.
pub type ApiResult<T> = Result<T, ApiError>;
