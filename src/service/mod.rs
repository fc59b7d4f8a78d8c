//! The service layer: everything the HTTP server (and the CLI) does, without HTTP.
//!
//! It owns the store, the in-memory registry of active models (compact scoring forms) with a cache
//! of full models, the key ring, the rate limiter, the bounded CPU pools, and the training jobs.
//! CPU-heavy work (parsing uploads, training, scoring) runs on the pools, never on the async
//! runtime.

mod bundle;
mod error;
mod generation;
mod idempotency;
mod keys;
mod limits;
mod model_cache;
mod models;
mod positions;
mod recognition;
mod registry;
mod subjects;
mod sync;
mod time;
mod training;
mod walks;

pub use bundle::{BUNDLE_FORMAT, Bundle};
pub use error::ServiceError;
pub use generation::{GenerateRequest, WalkFormat, WalkStream};
pub use idempotency::{IdempotencyOutcome, StoredAnswer};
pub use keys::{KeyInfo, KeyRing, NewKey, Principal, Scope, hash_key};
pub use limits::{CpuPool, RateLimiter};
pub use model_cache::ModelCache;
pub use recognition::{IdentifyRequest, RankedCandidate, Recognition, VerifyOutcome};
pub use registry::{Gallery, RegisteredModel, Registry, Scoring};
pub use subjects::{CreateSubject, SampleUpload, SubjectPage, UploadOutcome, UploadedSample};
pub use time::{now_ms, random_hex, rfc3339, today};
pub use training::{JobState, pipeline_id};
pub use walks::{Quality, WalkLimits};

use crate::model::{SubjectModel, TrainConfig};
use crate::store::{AuditRow, Store};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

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
        }
    }
}

/// The running service; share it as `Arc<Service>`.
#[derive(Debug)]
pub struct Service {
    store: Store,
    config: ServiceConfig,
    registry: Registry,
    models: ModelCache<SubjectModel>,
    keys: KeyRing,
    limiter: RateLimiter,
    cpu: CpuPool,
    training: CpuPool,
    /// Serialises the writes that change the registry (model commits, erasure, import).
    registry_writes: tokio::sync::Mutex<()>,
    ready: AtomicBool,
    /// This process's name in the job queue's `owner` column.
    replica_id: String,
    /// Wakes the job worker when this replica queues a job.
    jobs_wakeup: tokio::sync::Notify,
    closing: AtomicBool,
    background: std::sync::Mutex<Vec<tokio::task::JoinHandle<()>>>,
}

impl Service {
    /// Connects, migrates, loads keys and the registry, and starts the background work (the job
    /// worker, following other replicas' changes); ready on return. Jobs a stopped process left
    /// running are taken up again once their lease runs out.
    pub async fn open(config: ServiceConfig) -> Result<Arc<Service>, ServiceError> {
        let store = Store::connect(&config.database_url).await?;
        store.migrate().await?;
        let service = Service {
            limiter: RateLimiter::new(config.rate_per_s, config.rate_burst),
            cpu: CpuPool::new(
                "cpu",
                config.cpu_workers,
                config.cpu_queue,
                config.busy_retry_after_s,
            ),
            training: CpuPool::new(
                "training",
                config.train_workers,
                0,
                config.busy_retry_after_s.max(5),
            ),
            registry: Registry::default(),
            models: ModelCache::new(config.model_cache),
            keys: KeyRing::default(),
            registry_writes: tokio::sync::Mutex::new(()),
            ready: AtomicBool::new(false),
            replica_id: format!("{}-{}", std::process::id(), random_hex(6)),
            jobs_wakeup: tokio::sync::Notify::new(),
            closing: AtomicBool::new(false),
            background: std::sync::Mutex::new(Vec::new()),
            store,
            config,
        };
        service.keys.load(&service.store).await?;
        if let Some(text) = service.config.bootstrap_admin_key.clone()
            && service.keys.is_empty()
        {
            let info = service
                .keys
                .adopt(&service.store, "bootstrap", &[Scope::Admin], &text)
                .await?;
            tracing::info!(key_id = %info.id, "registered the bootstrap admin key");
        }
        // Follow changes before loading, so nothing committed in between is missed.
        let service = Arc::new(service);
        let follower = service.follow_changes().await?;
        service.load_registry().await?;
        let jobs = tokio::spawn(Arc::clone(&service).work_jobs());
        service
            .background
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend(follower.into_iter().chain([jobs]));
        service.ready.store(true, Ordering::SeqCst);
        tracing::info!(replica = %service.replica_id, "service ready");
        Ok(service)
    }

    /// The store.
    pub fn store(&self) -> &Store {
        &self.store
    }

    /// The settings.
    pub fn config(&self) -> &ServiceConfig {
        &self.config
    }

    /// The registry of active models.
    pub fn registry(&self) -> &Registry {
        &self.registry
    }

    /// The pool that parses uploads and scores walks.
    pub fn cpu_pool(&self) -> &CpuPool {
        &self.cpu
    }

    /// The key ring.
    pub fn keys(&self) -> &KeyRing {
        &self.keys
    }

    /// Whether the service accepts traffic (migrated, loaded, not shutting down).
    pub fn is_ready(&self) -> bool {
        self.ready.load(Ordering::SeqCst)
    }

    /// Stops reporting ready (at the start of a graceful shutdown).
    pub fn set_draining(&self) {
        self.ready.store(false, Ordering::SeqCst);
    }

    /// Checks a presented key and takes a token from its rate limit.
    pub async fn authenticate(&self, key_text: &str) -> Result<Principal, ServiceError> {
        let principal = self.keys.authenticate(&self.store, key_text).await?;
        self.limiter.check(&principal.key_id)?;
        Ok(principal)
    }

    /// Appends an audit event; a failure is logged, never shown to the caller.
    pub async fn audit(
        &self,
        actor: &str,
        action: &str,
        subject_id: Option<&str>,
        request_id: Option<&str>,
        outcome: &str,
    ) {
        let row = AuditRow {
            id: random_hex(12),
            at: now_ms(),
            actor: actor.to_string(),
            action: action.to_string(),
            subject_id: subject_id.map(str::to_string),
            request_id: request_id.map(str::to_string),
            outcome: outcome.to_string(),
        };
        if let Err(error) = self.store.insert_audit(&row).await {
            tracing::error!(%error, action, "audit event could not be stored");
        }
    }

    /// Audit events, newest first.
    pub async fn audit_page(
        &self,
        before: Option<i64>,
        limit: i64,
    ) -> Result<Vec<AuditRow>, ServiceError> {
        Ok(self
            .store
            .audit_page(before.unwrap_or(i64::MAX), limit.clamp(1, 500))
            .await?)
    }

    /// Erases every subject whose retention date has passed; returns their number.
    pub async fn enforce_retention(&self) -> Result<usize, ServiceError> {
        let expired = self.store.expired_subjects(&today()).await?;
        for id in &expired {
            self.erase_subject("retention", id, None).await?;
        }
        Ok(expired.len())
    }

    /// Reloads the keys from the store (revocations made by the CLI or another replica).
    pub async fn refresh_keys(&self) -> Result<(), ServiceError> {
        self.keys.load(&self.store).await
    }

    /// This replica's name in the job queue.
    pub fn replica_id(&self) -> &str {
        &self.replica_id
    }

    fn is_closing(&self) -> bool {
        self.closing.load(Ordering::SeqCst)
    }

    /// Stops the background work and closes the database. A job this replica was training is
    /// taken up by another replica (or this one, restarted) when its lease runs out.
    pub async fn close(&self) {
        self.closing.store(true, Ordering::SeqCst);
        let tasks = std::mem::take(&mut *self.background.lock().unwrap_or_else(|e| e.into_inner()));
        for task in tasks {
            task.abort();
        }
        self.store.close().await;
    }
}
