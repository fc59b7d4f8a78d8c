//! Operations routes: liveness, readiness, Prometheus metrics, the OpenAPI document.

use super::AppState;
use super::error::Problem;
use axum::Json;
use axum::extract::State;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Operations routes (no authentication).
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(live))
        .routes(routes!(ready))
        .routes(routes!(metrics))
}

/// Health status.
#[derive(Debug, Serialize, ToSchema)]
struct Health {
    /// `ok` or `unavailable`.
    status: String,
    /// Subjects with an active model (readiness only).
    #[serde(skip_serializing_if = "Option::is_none")]
    registry_models: Option<usize>,
}

#[utoipa::path(get, path = "/health/live", tag = "operations",
    responses((status = 200, description = "The process is up", body = Health)))]
async fn live() -> Json<Health> {
    Json(Health {
        status: "ok".into(),
        registry_models: None,
    })
}

#[utoipa::path(get, path = "/health/ready", tag = "operations",
    responses(
        (status = 200, description = "Migrated, registry loaded, database answering", body = Health),
        (status = 503, description = "Not ready (starting, draining, or database down)", body = Problem, content_type = "application/problem+json"),
    ))]
async fn ready(State(state): State<AppState>) -> Response {
    let service = &state.service;
    if service.is_ready() && service.store().ping().await.is_ok() {
        Json(Health {
            status: "ok".into(),
            registry_models: Some(service.registry().len()),
        })
        .into_response()
    } else {
        Problem::for_status(StatusCode::SERVICE_UNAVAILABLE)
            .detail("not ready: starting, draining, or the database does not answer")
            .into_response()
    }
}

#[utoipa::path(get, path = "/metrics", tag = "operations",
    responses((status = 200, description = "Prometheus text exposition", content_type = "text/plain")))]
async fn metrics(State(state): State<AppState>) -> Response {
    metrics::gauge!("gaitkeeper_registry_models").set(state.service.registry().len() as f64);
    (
        [(header::CONTENT_TYPE, "text/plain; version=0.0.4")],
        state.metrics.render(),
    )
        .into_response()
}
