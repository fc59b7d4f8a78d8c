//! `gaitkeeper serve`: the HTTP service over an embedded SQLite file (or PostgreSQL), and
//! `gaitkeeper openapi`: print the API description it serves.

use anyhow::{Context, Result};
use clap::Args;
use gaitkeeper::http::{self, AppState, HttpConfig};
use gaitkeeper::service::{Service, ServiceConfig};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Where the data lives, shared by `serve` and `keys` (and accepted before or after a `keys`
/// subcommand).
#[derive(Debug, Clone, Args)]
pub struct DataArgs {
    /// Directory of the SQLite database (created if missing, readable by its owner only).
    #[arg(
        long,
        env = "GAITKEEPER_DATA",
        default_value = "gaitkeeper-data",
        global = true
    )]
    pub data: PathBuf,
    /// A database URL instead of the SQLite file in `--data` (e.g. `postgres://...`); when
    /// neither this flag nor `GAITKEEPER_DATABASE_URL` is given, `DATABASE_URL` is used if set.
    #[arg(long, env = "GAITKEEPER_DATABASE_URL", global = true)]
    pub database_url: Option<String>,
}

impl DataArgs {
    /// The database URL to connect to.
    pub fn url(&self) -> Result<String> {
        if let Some(url) = &self.database_url {
            return Ok(url.clone());
        }
        if let Ok(url) = std::env::var("DATABASE_URL")
            && !url.is_empty()
        {
            return Ok(url);
        }
        make_private_dir(&self.data)?;
        Ok(sqlite_url(&self.data.join("gaitkeeper.db")))
    }
}

/// Creates `dir` (and missing parents) and makes it accessible to its owner only (0700): it
/// holds biometric data.
fn make_private_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700))
            .with_context(|| format!("cannot restrict {} to its owner", dir.display()))?;
    }
    Ok(())
}

fn sqlite_url(path: &Path) -> String {
    format!("sqlite://{}?mode=rwc", path.display())
}

/// Arguments of `serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "GAITKEEPER_BIND", default_value = "127.0.0.1:8080")]
    bind: String,
    #[command(flatten)]
    data: DataArgs,
    /// Largest walk upload in MiB.
    #[arg(long, env = "GAITKEEPER_MAX_UPLOAD_MIB", default_value_t = 32)]
    max_upload_mib: usize,
    /// Seconds a request may take to start answering.
    #[arg(long, env = "GAITKEEPER_REQUEST_TIMEOUT_S", default_value_t = 60)]
    request_timeout_s: u64,
    /// Sustained requests per second per key (0 = unlimited).
    #[arg(long, env = "GAITKEEPER_RATE_PER_S", default_value_t = 20.0)]
    rate_per_s: f64,
    /// Burst of requests per key.
    #[arg(long, env = "GAITKEEPER_RATE_BURST", default_value_t = 40)]
    rate_burst: u32,
    /// Threads for parsing and scoring (default: all cores).
    #[arg(long, env = "GAITKEEPER_CPU_WORKERS")]
    cpu_workers: Option<usize>,
    /// Requests that may wait for a CPU thread before 503.
    #[arg(long, env = "GAITKEEPER_CPU_QUEUE", default_value_t = 64)]
    cpu_queue: usize,
    /// Full models kept in memory for verify, generate and exact re-scoring (the registry itself
    /// holds compact copies of all of them).
    #[arg(long, env = "GAITKEEPER_MODEL_CACHE", default_value_t = 1024)]
    model_cache: usize,
    /// EM restarts when training (fewer is faster).
    #[arg(long, env = "GAITKEEPER_TRAIN_RESTARTS")]
    train_restarts: Option<usize>,
    /// Train AMC subjects without the model of segment directions kept beside their joint-angle
    /// model: smaller models and registry entries, but their walks of other rigs (BVH) are then
    /// refused as `layout-mismatch`.
    #[arg(long, env = "GAITKEEPER_NO_CROSS_RIG")]
    no_cross_rig: bool,
    /// Seconds a replica holds a training job without renewing its lease; a job whose replica
    /// died is taken over by another one after this.
    #[arg(long, env = "GAITKEEPER_JOB_LEASE_S", default_value_t = 30.0)]
    job_lease_s: f64,
    /// Milliseconds between looks at the job queue.
    #[arg(long, env = "GAITKEEPER_JOB_POLL_MS", default_value_t = 500)]
    job_poll_ms: u64,
    /// Log format: `json` or `text`.
    #[arg(long, env = "GAITKEEPER_LOG_FORMAT", default_value = "json")]
    log_format: String,
    /// The deployment's decision threshold on the normalised score; callers may ask for a
    /// stricter one, only admin keys for a looser one.
    #[arg(long, env = "GAITKEEPER_THRESHOLD", allow_hyphen_values = true)]
    threshold: Option<f64>,
    /// The quality gate's walking-speed floor in m/s (0 for treadmill captures).
    #[arg(long, env = "GAITKEEPER_MIN_SPEED_M_S")]
    min_speed_m_s: Option<f64>,
    /// Connections open at once; more are answered 503 and closed.
    #[arg(long, env = "GAITKEEPER_MAX_CONNECTIONS", default_value_t = 1024)]
    max_connections: usize,
    /// Seconds a client has to send a request's headers (and an idle keep-alive connection
    /// stays open).
    #[arg(long, env = "GAITKEEPER_HEADER_TIMEOUT_S", default_value_t = 15)]
    header_timeout_s: u64,
    /// Seconds a client may leave a response unread before its connection is closed.
    #[arg(long, env = "GAITKEEPER_WRITE_TIMEOUT_S", default_value_t = 30)]
    write_timeout_s: u64,
    /// Seconds a connection may make no progress while the server waits to read.
    #[arg(long, env = "GAITKEEPER_IDLE_TIMEOUT_S", default_value_t = 120)]
    idle_timeout_s: u64,
    /// MiB the files of one upload may decompress to, together.
    #[arg(long, env = "GAITKEEPER_MAX_DECOMPRESSED_MIB", default_value_t = 128)]
    max_decompressed_mib: u64,
    /// Most samples one subject may have.
    #[arg(long, env = "GAITKEEPER_MAX_SAMPLES", default_value_t = 100)]
    max_samples: usize,
    /// Most frames of one generated walk.
    #[arg(
        long,
        env = "GAITKEEPER_MAX_GENERATED_FRAMES",
        default_value_t = 24_000
    )]
    max_generated_frames: usize,
    /// Failed authentications per second per client address (0 = unlimited).
    #[arg(long, env = "GAITKEEPER_AUTH_FAILURES_PER_S", default_value_t = 5.0)]
    auth_failures_per_s: f64,
    /// PostgreSQL connections of this replica's pool (one more listens for changes).
    #[arg(long, env = "GAITKEEPER_DB_CONNECTIONS", default_value_t = 8)]
    db_connections: u32,
    /// The bundle signing key, `<id>:<64+ hex digits>`; without it the key stored in the
    /// database is used (made at first start). Replicas share the database's key.
    #[arg(long, env = "GAITKEEPER_BUNDLE_KEY", hide_env_values = true)]
    bundle_key: Option<String>,
    /// Signing keys of other deployments whose bundles are imported, `<id>:<hex>`,
    /// comma-separated.
    #[arg(
        long,
        env = "GAITKEEPER_TRUSTED_BUNDLE_KEYS",
        value_delimiter = ',',
        hide_env_values = true
    )]
    trusted_bundle_keys: Vec<String>,
}

fn init_logs(format: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_env("GAITKEEPER_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt().with_env_filter(filter);
    let _ = if format == "text" {
        builder.try_init()
    } else {
        builder.json().flatten_event(true).try_init()
    };
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = terminate => {},
    }
}

/// Runs the server until SIGINT or SIGTERM, then drains it, hands its training jobs back and
/// exits without waiting for the interrupted training to finish.
pub fn run(args: &ServeArgs) -> Result<()> {
    init_logs(&args.log_format);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    let result = runtime.block_on(serve(args));
    // A training thread may still be computing a result that is no longer wanted.
    runtime.shutdown_timeout(Duration::from_millis(200));
    tracing::info!("stopped");
    result
}

async fn serve(args: &ServeArgs) -> Result<()> {
    let mut config = ServiceConfig::new(args.data.url()?);
    config.rate_per_s = args.rate_per_s;
    config.rate_burst = args.rate_burst;
    config.cpu_queue = args.cpu_queue;
    config.model_cache = args.model_cache;
    if let Some(workers) = args.cpu_workers {
        config.cpu_workers = workers;
    }
    config.job_lease_ms = (args.job_lease_s * 1000.0).max(100.0) as i64;
    config.job_poll_ms = args.job_poll_ms.max(10);
    if let Some(restarts) = args.train_restarts {
        config.train.restarts = restarts.max(1);
    }
    config.train.cross_rig = !args.no_cross_rig;
    config.bootstrap_admin_key = std::env::var("GAITKEEPER_ADMIN_KEY").ok();
    if let Some(threshold) = args.threshold {
        anyhow::ensure!(threshold.is_finite(), "--threshold must be a finite number");
        config.threshold = threshold;
    }
    if let Some(speed) = args.min_speed_m_s {
        anyhow::ensure!(
            speed.is_finite() && speed >= 0.0,
            "--min-speed-m-s must be a number >= 0"
        );
        config.min_speed_m_s = speed;
    }
    config.walks.max_request_bytes = args.max_decompressed_mib.max(1) << 20;
    config.max_samples_per_subject = args.max_samples.max(1);
    config.max_generated_frames = args.max_generated_frames.max(1);
    config.auth_failures_per_s = args.auth_failures_per_s.max(0.0);
    config.db_connections = args.db_connections.max(2);
    config.bundle_key = args.bundle_key.clone();
    config.trusted_bundle_keys = args.trusted_bundle_keys.clone();
    let request_timeout = Duration::from_secs(args.request_timeout_s.max(1));
    config.idempotency_lease_ms = (request_timeout.as_millis() as i64).saturating_add(5_000);
    let service = Service::open(config)
        .await
        .context("cannot open the store")?;
    let http = HttpConfig {
        max_upload_bytes: args.max_upload_mib << 20,
        request_timeout,
        max_connections: args.max_connections.max(1),
        header_read_timeout: Duration::from_secs(args.header_timeout_s.max(1)),
        write_timeout: Duration::from_secs(args.write_timeout_s.max(1)),
        idle_timeout: Duration::from_secs(args.idle_timeout_s.max(1)),
        ..HttpConfig::default()
    };
    let listener = tokio::net::TcpListener::bind(&args.bind)
        .await
        .with_context(|| format!("cannot listen on {}", args.bind))?;
    let address = listener.local_addr()?;
    tracing::info!(address = %address, "listening");
    announce_first_key(&service, address).await?;
    let state = AppState::new(service.clone(), http);
    http::serve(listener, state, shutdown_signal()).await?;
    service.close().await;
    Ok(())
}

/// On the first start of an empty store without a key, makes an admin key and prints it once,
/// with the console's address, as one plain line on stderr (not a log event, so log collectors
/// keep nothing but that line). Later starts find the key and print nothing.
async fn announce_first_key(service: &Service, address: std::net::SocketAddr) -> Result<()> {
    if let Some(key) = service.first_start_key().await? {
        eprintln!(
            "gaitkeeper: first start: admin API key {} (shown only now, stored hashed); \
             open the console at {} and paste the key there",
            key.secret,
            console_url(address)
        );
    } else if service.keys().is_empty() {
        tracing::warn!(
            "no API key exists: create one with `gaitkeeper keys create --scope admin` \
             or start with GAITKEEPER_ADMIN_KEY"
        );
    }
    Ok(())
}

/// The console's URL for a listening address (a wildcard address is reached through loopback).
fn console_url(mut address: std::net::SocketAddr) -> String {
    if address.ip().is_unspecified() {
        address.set_ip(if address.is_ipv4() {
            std::net::Ipv4Addr::LOCALHOST.into()
        } else {
            std::net::Ipv6Addr::LOCALHOST.into()
        });
    }
    format!("http://{address}/")
}

/// Arguments of `openapi`.
#[derive(Debug, Args)]
pub struct OpenApiArgs {
    /// Print JSON instead of YAML.
    #[arg(long)]
    json: bool,
}

/// Prints the OpenAPI document (`gaitkeeper openapi > openapi.yaml`).
pub fn run_openapi(args: &OpenApiArgs) -> Result<()> {
    if args.json {
        println!("{}", http::openapi().to_pretty_json()?);
    } else {
        print!("{}", http::openapi_yaml());
    }
    Ok(())
}
