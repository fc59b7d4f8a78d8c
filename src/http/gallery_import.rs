//! Bulk import of a gallery: a stream of signed bundles, one JSON bundle per line (NDJSON),
//! stored in batches of one transaction each.

use super::AppState;
use super::auth::{Auth, RequestId};
use super::error::{ApiResult, Problem};
use crate::service::{IMPORT_BATCH, Scope, ServiceError};
use axum::Json;
use axum::body::{Body, Bytes};
use axum::extract::{Query, State};
use futures_util::{Stream, StreamExt};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Most bundles one request may carry (a request must also finish within the request timeout:
/// send a large gallery as several requests).
pub const MAX_IMPORT_ITEMS: usize = 20_000;

/// Gallery routes.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(import_gallery))
}

/// What a bulk import stored.
#[derive(Debug, Serialize, ToSchema)]
struct GalleryImported {
    /// Subjects created, each with its active version serving.
    imported: usize,
    /// Transactions they were stored in (at most 256 subjects each).
    batches: usize,
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
struct GalleryImportQuery {
    /// Accept bundles that are unsigned or signed by a deployment this one does not trust
    /// (admin keys only; every other check still applies). Default false.
    allow_unsigned: Option<bool>,
}

/// The lines of a body, without their line ends; empty lines are skipped. A line longer than
/// `max_line` bytes, more than [`MAX_IMPORT_ITEMS`] lines, or a failed read ends the stream
/// with an error.
fn lines(
    body: impl Stream<Item = Result<Bytes, axum::Error>> + Send + Unpin + 'static,
    max_line: usize,
) -> impl Stream<Item = Result<Vec<u8>, ServiceError>> + Send {
    struct State<B> {
        body: B,
        buffer: Vec<u8>,
        done: bool,
        items: usize,
    }
    let state = State {
        body,
        buffer: Vec::new(),
        done: false,
        items: 0,
    };
    futures_util::stream::unfold(state, move |mut state| async move {
        loop {
            if let Some(end) = state.buffer.iter().position(|&b| b == b'\n') {
                let mut line: Vec<u8> = state.buffer.drain(..=end).collect();
                line.pop();
                if line.last() == Some(&b'\r') {
                    line.pop();
                }
                if line.iter().all(u8::is_ascii_whitespace) {
                    continue;
                }
                if line.len() > max_line {
                    state.done = true;
                    let error = ServiceError::PayloadTooLarge(format!(
                        "a bundle is longer than {max_line} bytes"
                    ));
                    return Some((Err(error), state));
                }
                state.items += 1;
                if state.items > MAX_IMPORT_ITEMS {
                    state.done = true;
                    let error = ServiceError::PayloadTooLarge(format!(
                        "at most {MAX_IMPORT_ITEMS} bundles per request"
                    ));
                    return Some((Err(error), state));
                }
                return Some((Ok(line), state));
            }
            if state.done {
                // The last line may lack its line end.
                if state.buffer.iter().all(u8::is_ascii_whitespace) {
                    return None;
                }
                state.buffer.push(b'\n');
                continue;
            }
            if state.buffer.len() > max_line {
                state.done = true;
                state.buffer.clear();
                let error = ServiceError::PayloadTooLarge(format!(
                    "a bundle is longer than {max_line} bytes"
                ));
                return Some((Err(error), state));
            }
            match state.body.next().await {
                Some(Ok(chunk)) => state.buffer.extend_from_slice(&chunk),
                Some(Err(error)) => {
                    state.done = true;
                    state.buffer.clear();
                    let error = if error.to_string().contains("length limit") {
                        ServiceError::PayloadTooLarge("the request body is too large".into())
                    } else {
                        ServiceError::invalid(
                            "body",
                            format!("the body could not be read: {error}"),
                        )
                    };
                    return Some((Err(error), state));
                }
                None => state.done = true,
            }
        }
    })
}

#[utoipa::path(post, path = "/v1/gallery/import", tag = "bundles",
    request_body(content = String, content_type = "application/x-ndjson",
        description = "One bundle per line, as `GET /v1/subjects/{id}/export` answers it (at most 20,000 per request)"),
    params(GalleryImportQuery),
    responses(
        (status = 200, description = "Every bundle imported; their active versions serve at once", body = GalleryImported),
        (status = 403, description = "allow_unsigned without an admin key", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "A subject exists already (or appears twice): `item` names it; the bundles before its batch (`imported`) were stored, none of its batch", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "A bundle over the bundle size limit, or too many bundles", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "A bundle with a bad checksum or signature, or content a trained model could not have: `item` names it; `imported` bundles before its batch were stored, none of its batch", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["enroll"])))]
async fn import_gallery(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Query(query): Query<GalleryImportQuery>,
    body: Body,
) -> ApiResult<Json<GalleryImported>> {
    who.require(Scope::Enroll)?;
    let allow_unsigned = query.allow_unsigned.unwrap_or(false);
    if allow_unsigned {
        who.require(Scope::Admin)?;
    }
    const { assert!(IMPORT_BATCH <= MAX_IMPORT_ITEMS) };
    let lines = lines(body.into_data_stream(), state.config.max_bundle_bytes);
    let summary = state
        .service
        .import_bundles(&who, lines, allow_unsigned, request_id.as_deref())
        .await?;
    Ok(Json(GalleryImported {
        imported: summary.imported,
        batches: summary.batches,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    async fn split(chunks: &[&str], max_line: usize) -> Vec<Result<String, String>> {
        let owned: Vec<Result<Bytes, axum::Error>> = chunks
            .iter()
            .map(|c| Ok(Bytes::from(c.to_string())))
            .collect();
        lines(futures_util::stream::iter(owned), max_line)
            .map(|r| {
                r.map(|l| String::from_utf8(l).unwrap_or_default())
                    .map_err(|e| e.to_string())
            })
            .collect()
            .await
    }

    #[tokio::test]
    async fn lines_across_chunks_without_empty_ones() {
        let got = split(&["a\r\nb", "c\n\n", "  \nd"], 10).await;
        assert_eq!(got, vec![Ok("a".into()), Ok("bc".into()), Ok("d".into())]);
    }

    #[tokio::test]
    async fn a_long_line_ends_the_stream_with_an_error() {
        let got = split(&["ok\n", "0123456789abc", "def\nnext\n"], 10).await;
        assert_eq!(got.len(), 2, "{got:?}");
        assert_eq!(got[0], Ok("ok".into()));
        assert!(got[1].as_ref().is_err_and(|e| e.contains("longer than 10")));
    }
}
