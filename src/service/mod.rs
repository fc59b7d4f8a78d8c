//! The service layer: everything the HTTP server (and the CLI) does, without HTTP.
//!
//! It owns the store, the in-memory registry of active models, the key ring, the rate limiter,
//! the bounded CPU pools, and the training jobs. CPU-heavy work (parsing uploads, training,
//! scoring) runs on the pools, never on the async runtime.

mod bundle;
mod error;
mod generation;
mod idempotency;
mod keys;
mod limits;
mod model_cache;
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

/// Rows turned into registry entries per blocking task at start-up.
const LOAD_BATCH: usize = 2048;

/// A compact form to store for an existing model version: subject, version, bytes.
type Backfill = (String, i64, Vec<u8>);

/// Registry entries from stored rows, and the compact forms to store for rows that had none.
fn registry_entries(
    rows: Vec<crate::store::ScoringRow>,
    layouts: &crate::recognition::Layouts,
) -> (Vec<RegisteredModel>, Vec<Backfill>) {
    let mut entries = Vec::with_capacity(rows.len());
    let mut backfill = Vec::new();
    for row in rows {
        if let Some(bytes) = &row.compact {
            match crate::recognition::CompactModel::from_bytes(bytes, layouts) {
                Ok(compact) => {
                    entries.push(RegisteredModel {
                        subject_id: row.subject_id,
                        version: row.version,
                        pipeline: row.pipeline,
                        scoring: Scoring::Compact(compact),
                    });
                    continue;
                }
                Err(error) => tracing::error!(
                    subject_id = %row.subject_id, version = row.version, %error,
                    "stored compact model cannot be read; the subject is not in the registry"
                ),
            }
            continue;
        }
        let Some(json) = &row.model_json else {
            continue;
        };
        match SubjectModel::from_json(json) {
            Ok(mut model) => {
                model.subject = row.subject_id.clone();
                let entry = RegisteredModel::from_model(
                    row.subject_id,
                    row.version,
                    row.pipeline,
                    Arc::new(model),
                    layouts,
                );
                if let Scoring::Compact(compact) = &entry.scoring {
                    backfill.push((entry.subject_id.clone(), entry.version, compact.to_bytes()));
                }
                entries.push(entry);
            }
            Err(error) => tracing::error!(
                subject_id = %row.subject_id, version = row.version, %error,
                "stored model cannot be read; the subject is not in the registry"
            ),
        }
    }
    (entries, backfill)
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

    async fn load_registry(&self) -> Result<(), ServiceError> {
        use futures_util::StreamExt;
        // Changes announced while loading are applied after it, not under it.
        let _writes = self.registry_writes.lock().await;
        let started = std::time::Instant::now();
        let mut rows = std::pin::pin!(self.store.active_scoring().chunks(LOAD_BATCH));
        let mut models = Vec::new();
        while let Some(batch) = rows.next().await {
            let batch = batch.into_iter().collect::<Result<Vec<_>, _>>()?;
            let layouts = Arc::clone(self.registry.layouts());
            let (entries, backfill) =
                tokio::task::spawn_blocking(move || registry_entries(batch, &layouts))
                    .await
                    .map_err(|e| ServiceError::Internal(format!("registry load: {e}")))?;
            for (subject_id, version, compact) in backfill {
                self.store
                    .set_compact(&subject_id, version, &compact)
                    .await?;
            }
            models.extend(entries.into_iter().map(Arc::new));
        }
        tracing::info!(
            models = models.len(),
            seconds = started.elapsed().as_secs_f64(),
            "registry loaded"
        );
        self.registry.replace(models);
        Ok(())
    }

    /// Puts a model the service holds in full into the registry and the model cache.
    pub(crate) fn register(
        &self,
        subject_id: &str,
        version: i64,
        pipeline: String,
        model: SubjectModel,
    ) {
        let mut model = model;
        model.subject = subject_id.to_string();
        let model = Arc::new(model);
        self.models.insert(subject_id, version, Arc::clone(&model));
        self.registry.upsert(RegisteredModel::from_model(
            subject_id.to_string(),
            version,
            pipeline,
            model,
            self.registry.layouts(),
        ));
    }

    /// The stored compact form of a model, when it has one.
    pub(crate) fn compact_bytes(&self, model: &SubjectModel) -> Option<Vec<u8>> {
        crate::recognition::CompactModel::from_model(
            model,
            self.registry.layouts().intern(&model.layout),
        )
        .map(|compact| compact.to_bytes())
    }

    /// Takes a subject out of the registry and the model cache; whether it was registered.
    pub(crate) fn unregister(&self, subject_id: &str) -> bool {
        self.models.remove_subject(subject_id);
        self.registry.remove(subject_id)
    }

    /// The full model behind a registry entry: held, cached, or read from the store.
    pub(crate) async fn full_model(
        &self,
        entry: &RegisteredModel,
    ) -> Result<Arc<SubjectModel>, ServiceError> {
        if let Scoring::Exact(model) = &entry.scoring {
            return Ok(Arc::clone(model));
        }
        if let Some(model) = self.models.get(&entry.subject_id, entry.version) {
            return Ok(model);
        }
        let row = self
            .store
            .model(&entry.subject_id, entry.version)
            .await
            .map_err(|e| {
                ServiceError::from_store(e, "model version", &entry.version.to_string())
            })?;
        let subject_id = entry.subject_id.clone();
        let model = self
            .cpu
            .run(move || {
                SubjectModel::from_json(&row.model_json).map(|mut model| {
                    model.subject = subject_id;
                    Arc::new(model)
                })
            })
            .await?
            .map_err(|e| ServiceError::Internal(format!("stored model unreadable: {e}")))?;
        self.models
            .insert(&entry.subject_id, entry.version, Arc::clone(&model));
        Ok(model)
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
