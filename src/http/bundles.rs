//! Export and import of a subject's models as a portable, checksummed bundle.

use super::AppState;
use super::auth::{Auth, RequestId};
use super::error::{ApiResult, Problem};
use super::idempotent::{self, Created};
use crate::service::{Bundle, Fingerprint, Scope};
use axum::Json;
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::Response;
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Bundle routes.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(export_subject))
        .routes(routes!(import_bundle))
}

#[utoipa::path(get, path = "/v1/subjects/{subject_id}/export", tag = "bundles",
    params(("subject_id" = String, Path)),
    responses(
        (status = 200, description = "The subject, its skeleton and every model version (no samples); `checksum` is sha256 of `payload`, `signature` this deployment's HMAC", body = Bundle),
        (status = 404, description = "No such subject", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["read"])))]
async fn export_subject(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Path(subject_id): Path<String>,
) -> ApiResult<Json<Bundle>> {
    Ok(Json(
        state
            .service
            .export_subject(&who, &subject_id, request_id.as_deref())
            .await?,
    ))
}

/// The subject an import created.
#[derive(Debug, Serialize, ToSchema)]
struct Imported {
    subject_id: String,
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
struct ImportQuery {
    /// Accept a bundle that is unsigned or signed by a deployment this one does not trust
    /// (admin keys only; every other check still applies). Default false.
    allow_unsigned: Option<bool>,
}

#[utoipa::path(post, path = "/v1/subjects/import", tag = "bundles",
    request_body = Bundle,
    params(ImportQuery,
        ("Idempotency-Key" = Option<String>, Header, description = "Makes retries safe")),
    responses(
        (status = 201, description = "Imported; its active version serves at once", body = Imported,
            headers(("location" = String, description = "The subject's URL"))),
        (status = 403, description = "allow_unsigned without an admin key", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The subject exists", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Bad checksum or signature, or content a trained model or a new subject could not have", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["enroll"])))]
async fn import_bundle(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Query(query): Query<ImportQuery>,
    headers: HeaderMap,
    Json(bundle): Json<Bundle>,
) -> ApiResult<Response> {
    who.require(Scope::Enroll)?;
    let allow_unsigned = query.allow_unsigned.unwrap_or(false);
    if allow_unsigned {
        who.require(Scope::Admin)?;
    }
    let fingerprint = Fingerprint::new("POST /v1/subjects/import")
        .field("format", bundle.format.as_bytes())
        .field("checksum", bundle.checksum.as_bytes())
        .optional("signature", bundle.signature.as_deref().map(str::as_bytes))
        .field("allow_unsigned", &[u8::from(allow_unsigned)]);
    let key = idempotent::key_of(&headers);
    idempotent::run(&state, &who, key, fingerprint, None, || async {
        let subject_id = state
            .service
            .import_bundle(&who, bundle, allow_unsigned, request_id.as_deref())
            .await?;
        Ok(Created::json(
            StatusCode::CREATED,
            &Imported {
                subject_id: subject_id.clone(),
            },
        )
        .at(format!("/v1/subjects/{subject_id}"))
        .about(&subject_id))
    })
    .await
}
