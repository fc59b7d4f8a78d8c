//! The HTTP server (axum): routes under `/v1`, operations routes, the OpenAPI document and its
//! docs page, and the layers every request passes (request id, tracing, problem+json, timeout,
//! metrics, body limits, idempotency).
//!
//! Handlers are thin: they parse the request, call the service layer, and shape the answer.

mod auth;
mod bundles;
mod connection;
mod console;
mod error;
mod gallery_import;
mod generate;
mod idempotent;
mod keys;
mod middleware;
mod models;
mod ops;
mod positions;
mod recognition;
mod server;
mod skeleton;
mod subjects;
mod training;
mod upload;

pub use error::{PROBLEM_JSON, Problem};

use crate::service::Service;
use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::StatusCode;
use metrics_exporter_prometheus::{Matcher, PrometheusBuilder, PrometheusHandle};
use std::future::Future;
use std::sync::{Arc, OnceLock};
use std::time::Duration;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::request_id::{PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::TraceLayer;
use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
use utoipa::{Modify, OpenApi};
use utoipa_axum::router::OpenApiRouter;
use utoipa_swagger_ui::SwaggerUi;

/// Settings of the HTTP layer.
#[derive(Debug, Clone)]
pub struct HttpConfig {
    /// Largest walk upload (samples, identify, verify), bytes. Default 32 MiB.
    pub max_upload_bytes: usize,
    /// Largest bundle import, bytes (also each bundle of a gallery import). Default 16 MiB.
    pub max_bundle_bytes: usize,
    /// Largest gallery import (`POST /v1/gallery/import`), bytes. Default 4 GiB.
    pub max_gallery_import_bytes: usize,
    /// Largest JSON body elsewhere, bytes. Default 64 KiB.
    pub max_json_bytes: usize,
    /// Time to produce response headers. Default 60 s.
    pub request_timeout: Duration,
    /// Time a client has to send a request's headers (also how long an idle keep-alive
    /// connection stays open). Default 15 s.
    pub header_read_timeout: Duration,
    /// Time a connection may make no progress at all while the server waits to read. Default
    /// 120 s.
    pub idle_timeout: Duration,
    /// Time a client may leave a response unread before its connection is closed. Default 30 s.
    pub write_timeout: Duration,
    /// Connections open at once; beyond, a connection is answered 503 and closed. Default 1024.
    pub max_connections: usize,
    /// Longest request target (path and query), bytes. Default 8 KiB.
    pub max_uri_bytes: usize,
    /// Largest request header block, bytes. Default 32 KiB.
    pub max_header_bytes: usize,
}

impl Default for HttpConfig {
    fn default() -> Self {
        HttpConfig {
            max_upload_bytes: 32 << 20,
            max_bundle_bytes: 16 << 20,
            max_gallery_import_bytes: 4 << 30,
            max_json_bytes: 64 << 10,
            request_timeout: Duration::from_secs(60),
            header_read_timeout: Duration::from_secs(15),
            idle_timeout: Duration::from_secs(120),
            write_timeout: Duration::from_secs(30),
            max_connections: 1024,
            max_uri_bytes: 8 << 10,
            max_header_bytes: 32 << 10,
        }
    }
}

/// Shared state of every handler.
#[derive(Clone)]
pub struct AppState {
    /// The service layer.
    pub service: Arc<Service>,
    /// HTTP settings.
    pub config: Arc<HttpConfig>,
    /// The Prometheus renderer.
    pub metrics: PrometheusHandle,
}

impl AppState {
    /// State over a service.
    pub fn new(service: Arc<Service>, config: HttpConfig) -> AppState {
        AppState {
            service,
            config: Arc::new(config),
            metrics: metrics_handle(),
        }
    }
}

/// The process-wide Prometheus recorder (installed once).
pub fn metrics_handle() -> PrometheusHandle {
    static HANDLE: OnceLock<PrometheusHandle> = OnceLock::new();
    HANDLE
        .get_or_init(|| {
            let buckets = [
                0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0,
                60.0, 300.0,
            ];
            let recorder = PrometheusBuilder::new()
                .set_buckets_for_metric(Matcher::Suffix("seconds".into()), &buckets)
                .map(|b| b.build_recorder())
                .unwrap_or_else(|_| PrometheusBuilder::new().build_recorder());
            let handle = recorder.handle();
            if metrics::set_global_recorder(recorder).is_err() {
                tracing::warn!("a metrics recorder was installed already");
            }
            handle
        })
        .clone()
}

struct Security;

impl Modify for Security {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "An API key made by `gaitkeeper keys create` or `POST /v1/keys`",
                    ))
                    .build(),
            ),
        );
    }
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "gaitkeeper",
        description = "Recognise people by their gait and generate walks in their style. Errors are RFC 9457 problem+json."
    ),
    modifiers(&Security),
    components(schemas(Problem)),
    tags(
        (name = "subjects", description = "Enrolled people: consent, retention, erasure"),
        (name = "samples", description = "Uploaded walks with quality reports"),
        (name = "training", description = "Training jobs"),
        (name = "models", description = "Immutable model versions"),
        (name = "recognition", description = "Identify and verify"),
        (name = "generation", description = "Walks in a subject's style"),
        (name = "bundles", description = "Portable export and import"),
        (name = "admin", description = "API keys and the audit trail"),
        (name = "operations", description = "Health, metrics")
    )
)]
struct ApiDoc;

/// Declares a `default` problem+json answer on every operation (auth, limits, validation, busy).
fn with_problem_defaults(mut openapi: utoipa::openapi::OpenApi) -> utoipa::openapi::OpenApi {
    // Every operation may answer a problem document (auth, limits, validation, busy, ...).
    let problem = utoipa::openapi::ResponseBuilder::new()
        .description("An error, as RFC 9457 problem+json")
        .content(
            PROBLEM_JSON,
            utoipa::openapi::ContentBuilder::new()
                .schema(Some(utoipa::openapi::Ref::from_schema_name("Problem")))
                .build(),
        )
        .build();
    for item in openapi.paths.paths.values_mut() {
        for operation in [
            &mut item.get,
            &mut item.post,
            &mut item.put,
            &mut item.delete,
            &mut item.patch,
        ]
        .into_iter()
        .flatten()
        {
            operation
                .responses
                .responses
                .entry("default".to_string())
                .or_insert_with(|| problem.clone().into());
        }
    }
    openapi
}

fn with_limit(router: OpenApiRouter<AppState>, bytes: usize) -> OpenApiRouter<AppState> {
    router
        .layer(DefaultBodyLimit::max(bytes))
        .layer(RequestBodyLimitLayer::new(bytes))
}

fn routes(config: &HttpConfig) -> OpenApiRouter<AppState> {
    let json = config.max_json_bytes;
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .merge(with_limit(subjects::router(), json))
        .merge(with_limit(
            subjects::samples_router(),
            config.max_upload_bytes,
        ))
        .merge(with_limit(training::router(), json))
        .merge(with_limit(recognition::router(), config.max_upload_bytes))
        .merge(with_limit(generate::router(), json))
        .merge(with_limit(bundles::router(), config.max_bundle_bytes))
        .merge(with_limit(
            gallery_import::router(),
            config.max_gallery_import_bytes,
        ))
        .merge(with_limit(keys::router(), json))
        .merge(with_limit(positions::router(), config.max_upload_bytes))
        .merge(with_limit(skeleton::router(), config.max_upload_bytes))
        .merge(ops::router())
}

/// The OpenAPI document the server serves at `/openapi.json`.
pub fn openapi() -> utoipa::openapi::OpenApi {
    with_problem_defaults(routes(&HttpConfig::default()).split_for_parts().1)
}

/// The same document as YAML (what `openapi.yaml` holds).
pub fn openapi_yaml() -> String {
    openapi().to_yaml().unwrap_or_default()
}

async fn not_found() -> Problem {
    Problem::for_status(StatusCode::NOT_FOUND).detail("no such route")
}

/// The application: every route and layer.
pub fn app(state: AppState) -> Router {
    let (router, api) = routes(&state.config).split_for_parts();
    let api = with_problem_defaults(api);
    let timeout = state.config.request_timeout;
    router
        .merge(SwaggerUi::new("/docs").url("/openapi.json", api))
        .merge(console::router())
        .fallback(not_found)
        .layer(axum::middleware::from_fn(middleware::record_metrics))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            timeout,
        ))
        .layer(CatchPanicLayer::new())
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            middleware::request_limits,
        ))
        .layer(axum::middleware::from_fn(middleware::problem_responses))
        .layer(axum::middleware::from_fn(middleware::security_headers))
        .layer(
            TraceLayer::new_for_http().make_span_with(|request: &axum::http::Request<_>| {
                // Route template only: paths carry subject ids, and nothing biometric is logged.
                let route = request
                    .extensions()
                    .get::<axum::extract::MatchedPath>()
                    .map_or("unmatched", |p| p.as_str())
                    .to_string();
                let request_id = request
                    .headers()
                    .get(middleware::REQUEST_ID)
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or_default()
                    .to_string();
                tracing::info_span!("request", method = %request.method(), route, request_id,
                    key_id = tracing::field::Empty)
            }),
        )
        .layer(PropagateRequestIdLayer::new(middleware::REQUEST_ID))
        .layer(SetRequestIdLayer::new(
            middleware::REQUEST_ID,
            middleware::RandomRequestId,
        ))
        .with_state(state)
}

/// Serves until `shutdown` resolves, then stops accepting, reports not ready, and finishes the
/// requests and streams in flight. Connections are bounded as [`HttpConfig`] says.
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let service = state.service.clone();
    let sweeper = tokio::spawn({
        let service = service.clone();
        async move {
            let mut every = tokio::time::interval(Duration::from_secs(30));
            let mut ticks: u64 = 0;
            loop {
                every.tick().await;
                ticks += 1;
                if let Err(error) = service.refresh_keys().await {
                    tracing::error!(%error, "key refresh failed");
                }
                if ticks % 10 == 1
                    && let Err(error) = service.prune_idempotency().await
                {
                    tracing::error!(%error, "idempotency records could not be pruned");
                }
                if ticks % 120 != 1 {
                    continue;
                }
                match service.enforce_retention().await {
                    Ok(0) => {}
                    Ok(erased) => {
                        tracing::info!(erased, "subjects past their retention date erased")
                    }
                    Err(error) => tracing::error!(%error, "retention sweep failed"),
                }
            }
        }
    });
    let config = state.config.clone();
    let app = app(state);
    let draining = service.clone();
    let result = server::run(listener, app, &config, async move {
        shutdown.await;
        draining.set_draining();
        tracing::info!("shutting down: finishing requests in flight");
    })
    .await;
    sweeper.abort();
    result
}
