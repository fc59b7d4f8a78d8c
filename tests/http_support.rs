//! Shared helpers of the HTTP tests: an in-process server on 127.0.0.1 port 0 over a SQLite file,
//! and upload helpers for the CMU walks. Included by the `http_*` tests with `#[path]`.
#![allow(dead_code)]

use gaitkeeper::http::{self, AppState, HttpConfig};
use gaitkeeper::service::{Service, ServiceConfig};
use reqwest::multipart::{Form, Part};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread::JoinHandle;

/// The bootstrap admin key every test server starts with.
pub const ADMIN_KEY: &str =
    "gk_testadmin_00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff";

/// A running server.
pub struct Server {
    /// `http://127.0.0.1:PORT`.
    pub base: String,
    /// The service behind it.
    pub service: std::sync::Arc<Service>,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

/// Settings for a test server.
#[derive(Clone)]
pub struct Options {
    /// The SQLite file.
    pub db: PathBuf,
    /// Requests per second per key.
    pub rate_per_s: f64,
    /// Largest upload.
    pub max_upload_bytes: usize,
    /// Request timeout.
    pub request_timeout: std::time::Duration,
    /// Parsing and scoring threads, with no waiting places (`None`: the defaults).
    pub cpu_workers: Option<usize>,
    /// Any other settings.
    pub configure: fn(&mut ServiceConfig, &mut HttpConfig),
}

impl Options {
    /// Defaults over `db`: rate limits off, 8 MiB uploads.
    pub fn new(db: PathBuf) -> Options {
        Options {
            db,
            rate_per_s: 0.0,
            max_upload_bytes: 8 << 20,
            request_timeout: std::time::Duration::from_secs(60),
            cpu_workers: None,
            configure: |_, _| {},
        }
    }
}

impl Server {
    /// Starts a server on its own thread and runtime.
    pub fn start(options: Options) -> Server {
        let _ = tracing_subscriber::fmt()
            .with_env_filter(tracing_subscriber::EnvFilter::new(
                std::env::var("GAITKEEPER_LOG").unwrap_or_else(|_| "warn".into()),
            ))
            .with_test_writer()
            .try_init();
        let (tx, rx) = mpsc::channel();
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::spawn(move || {
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
                .expect("runtime");
            runtime.block_on(async move {
                let mut config =
                    ServiceConfig::new(format!("sqlite://{}?mode=rwc", options.db.display()));
                config.bootstrap_admin_key = Some(ADMIN_KEY.to_string());
                config.train.restarts = 1;
                config.train.max_iter = 30;
                config.rate_per_s = options.rate_per_s;
                config.rate_burst = 3;
                if let Some(workers) = options.cpu_workers {
                    config.cpu_workers = workers;
                    config.cpu_queue = 0;
                }
                let mut http_config = HttpConfig {
                    max_upload_bytes: options.max_upload_bytes,
                    request_timeout: options.request_timeout,
                    ..HttpConfig::default()
                };
                (options.configure)(&mut config, &mut http_config);
                let service = Service::open(config).await.expect("service opens");
                let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
                    .await
                    .expect("bind");
                tx.send((listener.local_addr().expect("address"), service.clone()))
                    .ok();
                let state = AppState::new(service.clone(), http_config);
                http::serve(listener, state, async {
                    stop_rx.await.ok();
                })
                .await
                .expect("serve");
                service.close().await;
            });
        });
        let (address, service) = rx.recv().expect("server started");
        Server {
            base: format!("http://{address}"),
            service,
            shutdown: Some(stop_tx),
            thread: Some(thread),
        }
    }

    /// A URL on this server.
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// Stops the server and waits for it to drain.
    pub fn stop(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        if let Some(stop) = self.shutdown.take() {
            stop.send(()).ok();
        }
        if let Some(thread) = self.thread.take() {
            thread.join().ok();
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.halt();
    }
}

/// A fresh temporary directory under the target directory.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "{name}-{}-{}",
        std::process::id(),
        gaitkeeper::service::random_hex(4)
    ));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Path of a CMU file, e.g. `cmu("07/07.asf")`.
pub fn cmu(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/cmu/subjects")
        .join(relative)
}

/// Bytes of a CMU file.
pub fn cmu_bytes(relative: &str) -> Vec<u8> {
    std::fs::read(cmu(relative)).expect("CMU file")
}

/// The ASF of subject `ss`.
pub fn asf(ss: &str) -> Vec<u8> {
    cmu_bytes(&format!("{ss}/{ss}.asf"))
}

/// The gzip AMC of trial `ss_tt`.
pub fn amc(ss: &str, tt: &str) -> Vec<u8> {
    cmu_bytes(&format!("{ss}/{ss}_{tt}.amc.gz"))
}

/// The gzip BVH conversion of trial `ss_tt` (`data/cmu-bvh`).
pub fn bvh(ss: &str, tt: &str) -> Vec<u8> {
    std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("data/cmu-bvh/{ss}/{ss}_{tt}.bvh.gz")),
    )
    .expect("bvh")
}

/// The plain-text AMC of trial `ss_tt`.
pub fn amc_text(ss: &str, tt: &str) -> String {
    use std::io::Read;
    let mut text = String::new();
    flate2::read::GzDecoder::new(&amc(ss, tt)[..])
        .read_to_string(&mut text)
        .expect("gzip");
    text
}

/// A multipart form with an optional ASF and AMC parts.
pub fn walk_form(asf: Option<Vec<u8>>, amcs: Vec<(String, Vec<u8>)>) -> Form {
    let mut form = Form::new();
    if let Some(asf) = asf {
        form = form.part("asf", Part::bytes(asf).file_name("skeleton.asf"));
    }
    for (name, bytes) in amcs {
        form = form.part("amc", Part::bytes(bytes).file_name(name));
    }
    form
}

/// A client that sends `key` as a bearer token.
/// A client that opens a connection per request, so a connection the server closed after refusing
/// a request (413 before reading the body) is never reused.
pub fn client() -> reqwest::Client {
    reqwest::Client::builder()
        .timeout(std::time::Duration::from_secs(120))
        .pool_max_idle_per_host(0)
        .build()
        .expect("client")
}

/// Checks a problem+json answer and returns its body.
pub async fn problem(response: reqwest::Response, status: u16, kind: &str) -> serde_json::Value {
    assert_eq!(response.status().as_u16(), status, "status");
    let content_type = response
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_string();
    let body: serde_json::Value = response.json().await.expect("problem body");
    assert_eq!(content_type, "application/problem+json", "{body}");
    assert_eq!(
        body["type"],
        format!("urn:gaitkeeper:problem:{kind}"),
        "{body}"
    );
    assert_eq!(body["status"], status, "{body}");
    assert!(body["request_id"].is_string(), "{body}");
    body
}

/// Polls a training job at `location` until it ends; its last state.
pub async fn wait_for_job(
    server: &Server,
    http: &reqwest::Client,
    location: &str,
) -> serde_json::Value {
    for _ in 0..600 {
        let job: serde_json::Value = http
            .get(server.url(location))
            .bearer_auth(ADMIN_KEY)
            .send()
            .await
            .expect("job")
            .json()
            .await
            .expect("json");
        match job["state"].as_str() {
            Some("succeeded") | Some("failed") | Some("cancelled") => return job,
            _ => tokio::time::sleep(std::time::Duration::from_millis(200)).await,
        }
    }
    panic!("training did not finish");
}

/// Verifies the walk in `form` against `subject`; the 200 answer's JSON.
pub async fn verify(
    server: &Server,
    http: &reqwest::Client,
    subject: &str,
    form: Form,
) -> serde_json::Value {
    let response = http
        .post(server.url(&format!("/v1/subjects/{subject}/verify")))
        .bearer_auth(ADMIN_KEY)
        .multipart(form)
        .send()
        .await
        .expect("verify");
    assert_eq!(response.status(), 200);
    response.json().await.expect("json")
}

/// Starts training `subject` (202 + Location) and waits for the job to end; its last state.
pub async fn train(server: &Server, http: &reqwest::Client, subject: &str) -> serde_json::Value {
    let started = http
        .post(server.url(&format!("/v1/subjects/{subject}/train")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("train");
    assert_eq!(started.status(), 202);
    let location = started.headers()["location"]
        .to_str()
        .expect("location")
        .to_string();
    wait_for_job(server, http, &location).await
}

/// Imports one signed bundle (a JSON line) through `POST /v1/gallery/import` as the admin;
/// the import must succeed.
pub async fn import_bundle(server: &Server, bundle: &serde_json::Value) {
    let imported = client()
        .post(server.url("/v1/gallery/import"))
        .bearer_auth(ADMIN_KEY)
        .body(format!("{bundle}\n"))
        .send()
        .await
        .expect("import");
    assert_eq!(imported.status(), 200);
}
