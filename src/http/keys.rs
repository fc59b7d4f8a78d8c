//! Admin routes: API keys (create, list, rotate, revoke) and the audit trail.

use super::AppState;
use super::auth::{Auth, RequestId};
use super::error::{ApiResult, Problem};
use super::idempotent::{self, Created};
use crate::service::{Fingerprint, KeyInfo, NewKey, Scope, ServiceError, rfc3339};
use axum::Json;
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Admin routes.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(create_key, list_keys))
        .routes(routes!(revoke_key))
        .routes(routes!(rotate_key))
        .routes(routes!(audit))
}

#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
struct NewKeyBody {
    /// A label for the key's holder.
    #[schema(min_length = 1, max_length = 100)]
    name: String,
    /// Scopes: `admin`, `enroll`, `identify`, `generate`, `read`.
    #[schema(min_items = 1)]
    scopes: Vec<Scope>,
}

/// A key's description (never its secret).
#[derive(Debug, Serialize, ToSchema)]
struct KeyView {
    id: String,
    name: String,
    scopes: Vec<Scope>,
    #[schema(format = DateTime)]
    created_at: String,
    /// When the key stops working (after a rotation).
    #[schema(format = DateTime)]
    expires_at: Option<String>,
    #[schema(format = DateTime)]
    revoked_at: Option<String>,
}

impl From<KeyInfo> for KeyView {
    fn from(k: KeyInfo) -> Self {
        KeyView {
            id: k.id,
            name: k.name,
            scopes: k.scopes,
            created_at: rfc3339(k.created_at),
            expires_at: k.expires_at.map(rfc3339),
            revoked_at: k.revoked_at.map(rfc3339),
        }
    }
}

/// A new key: `key` is shown this once and stored only as a hash.
#[derive(Debug, Serialize, ToSchema)]
struct KeyCreated {
    #[serde(flatten)]
    info: KeyView,
    /// The secret: send as `Authorization: Bearer <key>`. Absent when an Idempotency-Key
    /// replays the creation: the secret is never kept.
    #[serde(skip_serializing_if = "Option::is_none")]
    key: Option<String>,
}

impl From<NewKey> for KeyCreated {
    fn from(k: NewKey) -> Self {
        KeyCreated {
            info: k.info.into(),
            key: Some(k.secret),
        }
    }
}

#[derive(Debug, Serialize, ToSchema)]
struct KeyList {
    keys: Vec<KeyView>,
}

fn admin(who: &crate::service::Principal) -> Result<(), ServiceError> {
    who.require(Scope::Admin)
}

#[utoipa::path(post, path = "/v1/keys", tag = "admin", request_body = NewKeyBody,
    params(("Idempotency-Key" = Option<String>, Header, description = "Makes retries safe")),
    responses(
        (status = 201, description = "Created; the secret is shown once (a replay by Idempotency-Key describes the key without it)", body = KeyCreated),
        (status = 403, description = "Not an admin key", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid fields", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["admin"])))]
async fn create_key(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    headers: HeaderMap,
    Json(body): Json<NewKeyBody>,
) -> ApiResult<Response> {
    admin(&who)?;
    let name = body.name.trim().to_string();
    if name.is_empty() || name.chars().count() > 100 || name.chars().any(char::is_control) {
        return Err(ServiceError::invalid("name", "1 to 100 printable characters").into());
    }
    let mut scopes = body.scopes.clone();
    scopes.sort();
    scopes.dedup();
    let mut fingerprint = Fingerprint::new("POST /v1/keys").field("name", name.as_bytes());
    for scope in &scopes {
        fingerprint = fingerprint.field("scope", scope.as_str().as_bytes());
    }
    let key = idempotent::key_of(&headers);
    idempotent::run(&state, &who, key, fingerprint, None, || async {
        let key = state
            .service
            .keys()
            .create(state.service.store(), &name, &scopes)
            .await?;
        state
            .service
            .audit(
                &who.key_id,
                "key.create",
                None,
                request_id.as_deref(),
                &format!("key={}", key.info.id),
            )
            .await;
        let mut created = KeyCreated::from(key);
        let answer = Created::json(StatusCode::CREATED, &created);
        created.key = None;
        Ok(Created {
            replay_body: Some(serde_json::to_vec(&created).unwrap_or_default()),
            ..answer
        })
    })
    .await
}

#[utoipa::path(get, path = "/v1/keys", tag = "admin",
    responses((status = 200, description = "Every key, revoked ones included", body = KeyList)),
    security(("bearer" = ["admin"])))]
async fn list_keys(State(state): State<AppState>, Auth(who): Auth) -> ApiResult<Json<KeyList>> {
    admin(&who)?;
    Ok(Json(KeyList {
        keys: state
            .service
            .keys()
            .list()
            .into_iter()
            .map(KeyView::from)
            .collect(),
    }))
}

#[utoipa::path(delete, path = "/v1/keys/{key_id}", tag = "admin",
    params(("key_id" = String, Path)),
    responses(
        (status = 204, description = "Revoked"),
        (status = 404, description = "No such live key", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["admin"])))]
async fn revoke_key(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Path(key_id): Path<String>,
) -> ApiResult<StatusCode> {
    admin(&who)?;
    state
        .service
        .keys()
        .revoke(state.service.store(), &key_id)
        .await?;
    state
        .service
        .audit(
            &who.key_id,
            "key.revoke",
            None,
            request_id.as_deref(),
            &format!("key={key_id}"),
        )
        .await;
    Ok(StatusCode::NO_CONTENT)
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
struct RotateQuery {
    /// Seconds the old key keeps working (default 86400; 0 = stop now).
    #[param(minimum = 0, maximum = 2592000)]
    grace_s: Option<u64>,
}

#[utoipa::path(post, path = "/v1/keys/{key_id}/rotate", tag = "admin",
    params(("key_id" = String, Path), RotateQuery),
    responses(
        (status = 201, description = "A new key with the same scopes; the old one expires after the grace period", body = KeyCreated),
        (status = 404, description = "No such live key (revoked and expired keys cannot be rotated)", body = Problem, content_type = "application/problem+json"),
    ),
    security(("bearer" = ["admin"])))]
async fn rotate_key(
    State(state): State<AppState>,
    Auth(who): Auth,
    request_id: RequestId,
    Path(key_id): Path<String>,
    Query(query): Query<RotateQuery>,
) -> ApiResult<Response> {
    admin(&who)?;
    let grace = query.grace_s.unwrap_or(86_400).min(2_592_000);
    let key = state
        .service
        .keys()
        .rotate(state.service.store(), &key_id, grace)
        .await?;
    state
        .service
        .audit(
            &who.key_id,
            "key.rotate",
            None,
            request_id.as_deref(),
            &format!("old={key_id} new={}", key.info.id),
        )
        .await;
    Ok((StatusCode::CREATED, Json(KeyCreated::from(key))).into_response())
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
struct AuditQuery {
    /// Only events before this Unix time in milliseconds (the `next_before` of the previous page).
    before: Option<i64>,
    /// Page size, 1 to 500 (default 100).
    #[param(minimum = 1, maximum = 500)]
    limit: Option<i64>,
}

/// One audit event (never motion data).
#[derive(Debug, Serialize, ToSchema)]
struct AuditView {
    id: String,
    #[schema(format = DateTime)]
    at: String,
    at_ms: i64,
    /// Key id of the caller, or `retention`.
    actor: String,
    action: String,
    subject_id: Option<String>,
    request_id: Option<String>,
    outcome: String,
}

#[derive(Debug, Serialize, ToSchema)]
struct AuditList {
    events: Vec<AuditView>,
    next_before: Option<i64>,
}

#[utoipa::path(get, path = "/v1/audit", tag = "admin", params(AuditQuery),
    responses((status = 200, description = "Newest events first", body = AuditList)),
    security(("bearer" = ["admin"])))]
async fn audit(
    State(state): State<AppState>,
    Auth(who): Auth,
    Query(query): Query<AuditQuery>,
) -> ApiResult<Json<AuditList>> {
    admin(&who)?;
    let limit = query.limit.unwrap_or(100).clamp(1, 500);
    let rows = state.service.audit_page(query.before, limit).await?;
    let next_before = (rows.len() as i64 == limit)
        .then(|| rows.last().map(|r| r.at))
        .flatten();
    Ok(Json(AuditList {
        events: rows
            .into_iter()
            .map(|r| AuditView {
                id: r.id,
                at: rfc3339(r.at),
                at_ms: r.at,
                actor: r.actor,
                action: r.action,
                subject_id: r.subject_id,
                request_id: r.request_id,
                outcome: r.outcome,
            })
            .collect(),
        next_before,
    }))
}
