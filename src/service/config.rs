//! Settings of the service layer, with the defaults a deployment starts from.

use super::walks::WalkLimits;
use crate::model::TrainConfig;
use crate::recognition::IdentifyOptions;

/// Settings of the service layer.
#[derive(Debug, Clone)]
pub struct ServiceConfig {
    /// Database URL (`sqlite://file?mode=rwc`, `postgres://...`).
    pub database_url: String,
    /// Limits on uploaded walks.
    pub walks: WalkLimits,
    /// How models are trained.
    pub train: TrainConfig,
    /// Threads scoring and parsing uploads at once.
    pub cpu_workers: usize,
    /// Requests that may wait for a CPU thread before the server answers 503.
    pub cpu_queue: usize,
    /// Training jobs running at once.
    pub train_workers: usize,
    /// How long a claimed training job stays this replica's without a heartbeat, ms; another
    /// replica takes over a job whose lease ran out.
    pub job_lease_ms: i64,
    /// How often the job worker looks for queued jobs, ms.
    pub job_poll_ms: u64,
    /// How often the registry is compared with the database in full (a safety net behind the
    /// PostgreSQL notifications), ms.
    pub reconcile_ms: u64,
    /// Sustained requests per second per key (0 = unlimited).
    pub rate_per_s: f64,
    /// Burst per key.
    pub rate_burst: u32,
    /// Retry-After sent with 503 when saturated.
    pub busy_retry_after_s: u64,
    /// A key text to register as the first admin key when the store has no key at all.
    pub bootstrap_admin_key: Option<String>,
    /// Full models kept in memory (the most recently used).
    pub model_cache: usize,
    /// The deployment's decision threshold on the normalised score. A caller may ask for a
    /// stricter (higher) one; only an admin key may loosen it.
    pub threshold: f64,
    /// The deployment's walking-speed floor of the quality gate (m/s); a caller may raise it,
    /// only an admin key may lower it.
    pub min_speed_m_s: f64,
    /// How long an Idempotency-Key stays claimed by a request that never finished (its server
    /// died), ms; a retry after that runs again.
    pub idempotency_lease_ms: i64,
    /// Run the job worker and follow other replicas' changes (`false` for one-off commands such
    /// as `gaitkeeper keys`, which must not claim training jobs).
    pub workers: bool,
    /// The bundle signing key, `<id>:<hex>`; without it the key stored in the database is used
    /// (made at first start).
    pub bundle_key: Option<String>,
    /// Signing keys of other deployments whose bundles are accepted, `<id>:<hex>` each.
    pub trusted_bundle_keys: Vec<String>,
    /// Most samples one subject may have.
    pub max_samples_per_subject: usize,
    /// Most frames a training job reads (over all the subject's samples).
    pub max_training_frames: usize,
    /// Most frames one generated walk may have.
    pub max_generated_frames: usize,
    /// Failed authentications per second per client address (0 = unlimited); beyond them the
    /// client gets 429, and unknown keys are no longer looked up in the database.
    pub auth_failures_per_s: f64,
    /// Burst of failed authentications per client address.
    pub auth_failure_burst: u32,
    /// PostgreSQL connections in this replica's pool (SQLite uses one).
    pub db_connections: u32,
}

impl ServiceConfig {
    /// Defaults for a database URL: pools sized to the machine, 20 requests/s per key.
    pub fn new(database_url: impl Into<String>) -> ServiceConfig {
        let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
        ServiceConfig {
            database_url: database_url.into(),
            walks: WalkLimits::default(),
            train: TrainConfig::default(),
            cpu_workers: cores,
            cpu_queue: 64,
            train_workers: 1,
            job_lease_ms: 30_000,
            job_poll_ms: 500,
            reconcile_ms: 30_000,
            rate_per_s: 20.0,
            rate_burst: 40,
            busy_retry_after_s: 2,
            bootstrap_admin_key: None,
            model_cache: 1024,
            threshold: IdentifyOptions::default().threshold,
            min_speed_m_s: IdentifyOptions::default().quality.min_speed_m_s,
            idempotency_lease_ms: 65_000,
            workers: true,
            bundle_key: None,
            trusted_bundle_keys: Vec::new(),
            max_samples_per_subject: 100,
            max_training_frames: 300_000,
            max_generated_frames: 24_000,
            auth_failures_per_s: 5.0,
            auth_failure_burst: 20,
            db_connections: 8,
        }
    }
}
