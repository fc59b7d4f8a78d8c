//! Idempotency-Key on the creating routes, run inside the handler after authentication and the
//! scope check: a claim under the caller's key id, then the work, then the answer stored (with
//! secrets removed) or the claim released when the work failed.

use super::AppState;
use super::error::{ApiError, ApiResult};
use crate::service::{Fingerprint, IdempotencyOutcome, Principal, StoredAnswer};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use std::future::Future;

/// The header naming an idempotency key.
pub const IDEMPOTENCY_KEY: &str = "idempotency-key";

/// The Idempotency-Key of a request, when it has one.
pub fn key_of(headers: &HeaderMap) -> Option<String> {
    headers
        .get(IDEMPOTENCY_KEY)
        .map(|v| String::from_utf8_lossy(v.as_bytes()).into_owned())
}

/// The answer of a creating route.
#[derive(Debug)]
pub struct Created {
    /// Status (201, 202).
    pub status: StatusCode,
    /// The new resource's URL.
    pub location: Option<String>,
    /// The JSON body sent now.
    pub body: Vec<u8>,
    /// The JSON body a replay sends (without secrets); `None`: the same as `body`.
    pub replay_body: Option<Vec<u8>>,
    /// The subject the request concerned (its records go with its erasure).
    pub subject_id: Option<String>,
}

impl Created {
    /// An answer with `body` serialised as JSON.
    pub fn json(status: StatusCode, body: &impl Serialize) -> Created {
        Created {
            status,
            location: None,
            body: serde_json::to_vec(body).unwrap_or_default(),
            replay_body: None,
            subject_id: None,
        }
    }

    /// With a `Location`.
    pub fn at(mut self, location: String) -> Created {
        self.location = Some(location);
        self
    }

    /// For a subject.
    pub fn about(mut self, subject_id: &str) -> Created {
        self.subject_id = Some(subject_id.to_string());
        self
    }
}

fn respond(status: StatusCode, location: Option<&str>, body: Vec<u8>, replayed: bool) -> Response {
    let mut response = (status, body).into_response();
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    if let Some(value) = location.and_then(|l| HeaderValue::from_str(l).ok()) {
        headers.insert(header::LOCATION, value);
    }
    if replayed {
        headers.insert("idempotent-replayed", HeaderValue::from_static("true"));
    }
    response
}

/// Runs `work` under the request's Idempotency-Key (when it has one): a retry with the same
/// `fingerprint` replays the stored answer, another request with the key is refused.
pub async fn run<F, Fut>(
    state: &AppState,
    who: &Principal,
    key: Option<String>,
    fingerprint: Fingerprint,
    subject_id: Option<&str>,
    work: F,
) -> ApiResult<Response>
where
    F: FnOnce() -> Fut,
    Fut: Future<Output = ApiResult<Created>>,
{
    let Some(key) = key else {
        let created = work().await?;
        return Ok(respond(
            created.status,
            created.location.as_deref(),
            created.body,
            false,
        ));
    };
    let service = &state.service;
    match service
        .idempotency_claim(&who.key_id, &key, fingerprint, subject_id)
        .await?
    {
        IdempotencyOutcome::Replay(answer) => {
            let status = StatusCode::from_u16(answer.status).unwrap_or(StatusCode::OK);
            return Ok(respond(
                status,
                answer.location.as_deref(),
                answer.body,
                true,
            ));
        }
        IdempotencyOutcome::Proceed => {}
    }
    let created = match work().await {
        Ok(created) => created,
        Err(ApiError(error)) => {
            if let Err(release) = service.idempotency_release(&who.key_id, &key).await {
                tracing::error!(error = %release, "idempotency key could not be released");
            }
            return Err(ApiError(error));
        }
    };
    let answer = StoredAnswer {
        status: created.status.as_u16(),
        location: created.location.clone(),
        body: created
            .replay_body
            .clone()
            .unwrap_or_else(|| created.body.clone()),
    };
    if let Err(error) = service
        .idempotency_complete(
            &who.key_id,
            &key,
            created.subject_id.as_deref().or(subject_id),
            &answer,
        )
        .await
    {
        tracing::error!(%error, "idempotent answer could not be stored");
    }
    Ok(respond(
        created.status,
        created.location.as_deref(),
        created.body,
        false,
    ))
}
