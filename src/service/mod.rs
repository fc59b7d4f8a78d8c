//! The service layer: everything the HTTP server (and the CLI) does, without HTTP.
//!
//! It owns the store, the in-memory registry of active models (compact scoring forms) with a cache
//! of full models, the key ring, the rate limiter, the bounded CPU pools, and the training jobs.
//! CPU-heavy work (parsing uploads, training, scoring) runs on the pools, never on the async
//! runtime.

mod bundle;
mod bundle_batch;
mod bundle_import;
mod config;
mod error;
mod first_start;
mod generation;
mod heap;
mod idempotency;
mod keys;
mod limits;
mod model_cache;
mod models;
mod positions;
mod recognition;
mod registry;
mod scopes;
mod signing;
mod snapshot;
mod subject_models;
mod subjects;
mod sync;
mod time;
mod training;
mod walks;

pub use bundle::{BUNDLE_FORMAT, Bundle};
pub use bundle_batch::{IMPORT_BATCH, IMPORT_BATCH_BYTES, ImportSummary};
pub use config::ServiceConfig;
pub use error::ServiceError;
pub use generation::{GenerateRequest, WalkFormat, WalkStream};
pub use idempotency::{Fingerprint, IdempotencyOutcome, StoredAnswer};
pub use keys::{KeyInfo, KeyRing, NewKey, Principal, Scope, hash_key};
pub use limits::{CpuPool, RateLimiter};
pub use model_cache::ModelCache;
pub use recognition::{IdentifyRequest, RankedCandidate, Recognition, VerifyOutcome};
pub use registry::{Gallery, RegisteredModel, Registry, Scoring};
pub use signing::{BundleKey, BundleKeys, Signer, hmac_sha256};
pub use subjects::{
    CreateSubject, SampleUpload, SubjectPage, UploadOutcome, UploadedSample, check_subject,
};
pub use time::{now_ms, random_hex, rfc3339, today};
pub use training::{JobState, pipeline_id};
pub use walks::{Quality, WalkLimits};

use crate::model::SubjectModel;
use crate::store::{AuditRow, BundleKeyRow, Store};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The running service; share it as `Arc<Service>`.
#[derive(Debug)]
pub struct Service {
    store: Store,
    config: ServiceConfig,
    registry: Registry,
    models: ModelCache<SubjectModel>,
    keys: KeyRing,
    limiter: RateLimiter,
    /// Failed authentications per client address.
    failures: RateLimiter,
    bundle_keys: BundleKeys,
    cpu: CpuPool,
    training: CpuPool,
    /// Serialises the writes that change the registry (model commits, erasure, import).
    registry_writes: tokio::sync::Mutex<()>,
    /// The store's [scoring generation](Store::scoring_generation) the registry is known to be
    /// in step with: reconciling is skipped while the store's is still this one.
    in_step_with: std::sync::Mutex<Option<(i64, String)>>,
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
    /// worker, following other replicas' changes) unless `config.workers` is false; ready on
    /// return. Safe to run on several replicas at once. Jobs a killed process left running are
    /// taken up again once their lease runs out.
    pub async fn open(config: ServiceConfig) -> Result<Arc<Service>, ServiceError> {
        let store = Store::connect_with(&config.database_url, config.db_connections).await?;
        store.migrate().await?;
        let bundle_keys = load_bundle_keys(&store, &config).await?;
        let service = Service {
            limiter: RateLimiter::new(config.rate_per_s, config.rate_burst),
            failures: RateLimiter::new(config.auth_failures_per_s, config.auth_failure_burst),
            bundle_keys,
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
            in_step_with: std::sync::Mutex::new(None),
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
        let service = Arc::new(service);
        if service.config.workers {
            // Follow changes before loading, so nothing committed in between is missed.
            let follower = service.follow_changes().await?;
            service.load_registry().await?;
            let jobs = tokio::spawn(Arc::clone(&service).work_jobs());
            service
                .background
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .extend(follower.into_iter().chain([jobs]));
        }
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

    /// Checks a presented key and takes a token from its rate limit. A failure costs the client
    /// address a token of its own limit; once that is spent the client gets
    /// [`ServiceError::RateLimited`], and keys unknown to this replica are not looked up.
    pub async fn authenticate(
        &self,
        key_text: &str,
        client: Option<std::net::IpAddr>,
    ) -> Result<Principal, ServiceError> {
        let address = client.map(|ip| ip.to_string()).unwrap_or_default();
        let may_look_up = self.failures.has_token(&address);
        match self
            .keys
            .authenticate(&self.store, key_text, may_look_up)
            .await
        {
            Ok(principal) => {
                self.limiter.check(&principal.key_id)?;
                Ok(principal)
            }
            Err(ServiceError::Unauthenticated) => Err(self.authentication_failed(client)),
            Err(other) => Err(other),
        }
    }

    /// Records a failed authentication of `client` (no key, a malformed or wrong one) and
    /// returns the error to answer: unauthenticated, or rate limited once the client's failures
    /// exceed their limit.
    pub fn authentication_failed(&self, client: Option<std::net::IpAddr>) -> ServiceError {
        let address = client.map(|ip| ip.to_string()).unwrap_or_default();
        metrics::counter!("gaitkeeper_auth_failures_total").increment(1);
        match self.failures.check(&address) {
            Ok(()) => ServiceError::Unauthenticated,
            Err(limited) => limited,
        }
    }

    /// The bundle keys (signing and trusted).
    pub fn bundle_keys(&self) -> &BundleKeys {
        &self.bundle_keys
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

    /// Deletes idempotency records older than a day; returns how many.
    pub async fn prune_idempotency(&self) -> Result<u64, ServiceError> {
        Ok(self
            .store
            .prune_idempotency(now_ms() - idempotency::RETENTION_MS)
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

    /// Stops the background work, hands the jobs this replica was training back to the queue
    /// (another replica, or this one restarted, takes them at once; the interrupted attempt is
    /// not counted, and a late result of this replica's training is refused), and closes the
    /// database.
    pub async fn close(&self) {
        self.closing.store(true, Ordering::SeqCst);
        self.ready.store(false, Ordering::SeqCst);
        let tasks = std::mem::take(&mut *self.background.lock().unwrap_or_else(|e| e.into_inner()));
        for task in tasks {
            task.abort();
        }
        if self.config.workers {
            match self.store.release_jobs(&self.replica_id, now_ms()).await {
                Ok(0) => {}
                Ok(jobs) => tracing::info!(jobs, "training jobs handed back to the queue"),
                Err(error) => tracing::error!(%error, "training jobs could not be handed back"),
            }
        }
        self.store.close().await;
    }
}

/// The bundle keys: the configured signing key, or the one stored in the database (made now if
/// there is none; replicas starting together agree on one), and the trusted keys.
async fn load_bundle_keys(
    store: &Store,
    config: &ServiceConfig,
) -> Result<BundleKeys, ServiceError> {
    let signing = match &config.bundle_key {
        Some(text) => BundleKey::parse(text)?,
        None => {
            let stored = match store.signing_key().await? {
                Some(row) => row,
                None => {
                    let fresh = BundleKey::generate();
                    let row = BundleKeyRow {
                        key_id: fresh.id.clone(),
                        secret: fresh.secret().to_vec(),
                    };
                    store.adopt_signing_key(&row, now_ms()).await?
                }
            };
            BundleKey::new(&stored.key_id, stored.secret)?
        }
    };
    let trusted = config
        .trusted_bundle_keys
        .iter()
        .filter(|text| !text.trim().is_empty())
        .map(|text| BundleKey::parse(text))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(BundleKeys::new(signing, trusted))
}
