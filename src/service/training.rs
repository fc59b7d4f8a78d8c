//! Training jobs: a queue in the database that every replica's worker claims from under a lease,
//! the old model serving until the new version is committed and activated.

use super::error::ServiceError;
use super::time::{now_ms, random_hex};
use super::walks;
use super::{Principal, Scope, Service};
use crate::features::FeatureKind;
use crate::model::{
    MODEL_FORMAT_VERSION, TrainConfig, TrainingWalk, check_enrollment, shipped_background,
    train_subject_with_progress,
};
use crate::store::{JobRow, ModelRow, StoreError};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// How often a running job's progress is written to the store.
const PROGRESS_EVERY: Duration = Duration::from_millis(250);

/// A job abandoned by this many replicas (each died or stalled while training it) fails.
const MAX_ATTEMPTS: i64 = 3;

/// Why a claimed job did not produce a model.
#[derive(Debug)]
enum TrainOutcome {
    /// Another replica holds the job now; this one's work is discarded.
    LeaseLost,
    /// Failed or cancelled.
    Service(ServiceError),
}

impl From<ServiceError> for TrainOutcome {
    fn from(error: ServiceError) -> Self {
        TrainOutcome::Service(error)
    }
}

/// The life of a training job.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobState {
    /// Waiting for a training thread.
    Queued,
    /// Training.
    Running,
    /// A new model version is active.
    Succeeded,
    /// Training failed; the previous version (if any) still serves.
    Failed,
    /// The subject was erased meanwhile.
    Cancelled,
}

impl JobState {
    /// The stored name.
    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }
}

/// The pipeline identifier stored with every version: crate version, model format, feature
/// layout (`+segments` when a cross-rig model is kept beside), HMM settings.
pub fn pipeline_id(config: &TrainConfig, cross_rig: bool) -> String {
    format!(
        "gaitkeeper/{}; model-format/{}; features/{}{}; hmm/{}-states {:?} {:?}; restarts/{}; seed/{}",
        env!("CARGO_PKG_VERSION"),
        MODEL_FORMAT_VERSION,
        config.features.name(),
        if cross_rig { "+segments" } else { "" },
        config.n_states,
        config.covariance,
        config.topology,
        config.restarts,
        config.seed
    )
    .to_lowercase()
}

impl Service {
    /// Queues training of a new model version of `subject_id` from all its samples. A subject
    /// has at most one open job: asking again (on any replica) answers with that job.
    pub async fn start_training(
        self: &Arc<Self>,
        who: &Principal,
        subject_id: &str,
        request_id: Option<&str>,
    ) -> Result<JobRow, ServiceError> {
        who.require(Scope::Enroll)?;
        let subject = self
            .store()
            .subject(subject_id)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", subject_id))?;
        if subject.samples == 0 {
            return Err(ServiceError::NotReady(format!(
                "subject `{subject_id}` has no samples to train on"
            )));
        }
        if let Some(open) = self.store().open_job_of(subject_id).await? {
            return Ok(open);
        }
        let now = now_ms();
        let job = JobRow {
            id: random_hex(10),
            subject_id: subject_id.to_string(),
            state: JobState::Queued.as_str().into(),
            progress: 0.0,
            created_at: now,
            updated_at: now,
            model_version: None,
            error: None,
        };
        match self.store().insert_job(&job).await {
            Ok(()) => {}
            // Another request (here or on another replica) opened one meanwhile.
            Err(StoreError::Conflict) => {
                if let Some(open) = self.store().open_job_of(subject_id).await? {
                    return Ok(open);
                }
                return Err(ServiceError::Conflict(
                    "a training job of this subject changed state meanwhile; retry".into(),
                ));
            }
            Err(other) => return Err(other.into()),
        }
        self.audit(
            &who.key_id,
            "model.train",
            Some(subject_id),
            request_id,
            &format!("job={}", job.id),
        )
        .await;
        self.jobs_wakeup.notify_one();
        Ok(job)
    }

    /// The job worker of this replica: claims queued jobs (and jobs whose owner's lease ran out)
    /// while a training thread is free, until the service closes.
    pub(super) async fn work_jobs(self: Arc<Self>) {
        while !self.is_closing() {
            while let Ok(admission) = self.training.admit() {
                let now = now_ms();
                let claimed = self
                    .store()
                    .claim_job(
                        &self.replica_id,
                        now,
                        now + self.config().job_lease_ms,
                        MAX_ATTEMPTS,
                    )
                    .await;
                match claimed {
                    Ok(Some(job)) => {
                        tracing::info!(job_id = %job.id, "training job claimed");
                        tokio::spawn(Arc::clone(&self).run_job(job, admission));
                    }
                    Ok(None) => break,
                    Err(error) => {
                        tracing::error!(%error, "claiming a training job failed");
                        break;
                    }
                }
            }
            tokio::select! {
                () = self.jobs_wakeup.notified() => {}
                () = tokio::time::sleep(Duration::from_millis(self.config().job_poll_ms)) => {}
            }
        }
    }

    async fn run_job(self: Arc<Self>, mut job: JobRow, admission: super::limits::Admission) {
        let started = Instant::now();
        let heartbeat = tokio::spawn(Arc::clone(&self).keep_lease(job.id.clone()));
        let result = self.train_job(&mut job, admission).await;
        heartbeat.abort();
        let elapsed = started.elapsed().as_secs_f64();
        match result {
            Ok(version) => {
                metrics::histogram!("gaitkeeper_training_seconds").record(elapsed);
                metrics::counter!("gaitkeeper_training_jobs_total", "state" => "succeeded")
                    .increment(1);
                tracing::info!(job_id = %job.id, version, elapsed_s = elapsed, "training succeeded");
                return;
            }
            Err(TrainOutcome::LeaseLost) => {
                tracing::warn!(job_id = %job.id, "training discarded: another replica took the job over");
                return;
            }
            Err(TrainOutcome::Service(ServiceError::NotFound { .. })) => {
                job.state = JobState::Cancelled.as_str().into();
                tracing::info!(job_id = %job.id, "training cancelled: the subject was erased");
            }
            Err(TrainOutcome::Service(error)) => {
                job.state = JobState::Failed.as_str().into();
                job.error = Some(match &error {
                    ServiceError::Internal(_) => "internal error".into(),
                    other => other.to_string(),
                });
                tracing::warn!(job_id = %job.id, %error, "training failed");
            }
        }
        metrics::counter!("gaitkeeper_training_jobs_total", "state" => job.state.clone())
            .increment(1);
        job.updated_at = now_ms();
        if let Err(error) = self.store().update_job(&job, &self.replica_id).await {
            tracing::error!(job_id = %job.id, %error, "job state could not be stored");
        }
    }

    /// Renews this replica's lease on a job every third of the lease until aborted.
    async fn keep_lease(self: Arc<Self>, job_id: String) {
        let lease_ms = self.config().job_lease_ms;
        loop {
            tokio::time::sleep(Duration::from_millis((lease_ms / 3).max(50) as u64)).await;
            match self
                .store()
                .renew_lease(&job_id, &self.replica_id, now_ms() + lease_ms)
                .await
            {
                Ok(true) => {}
                Ok(false) => return,
                Err(error) => tracing::warn!(%job_id, %error, "lease renewal failed"),
            }
        }
    }

    async fn train_job(
        &self,
        job: &mut JobRow,
        admission: super::limits::Admission,
    ) -> Result<i64, TrainOutcome> {
        let blobs = self
            .store()
            .sample_blobs(&job.subject_id)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", &job.subject_id))?;
        if blobs.is_empty() {
            return Err(ServiceError::not_found("subject", &job.subject_id).into());
        }
        job.progress = 0.1;
        job.updated_at = now_ms();
        if !self
            .store()
            .update_job(job, &self.replica_id)
            .await
            .map_err(ServiceError::from)?
        {
            return Err(TrainOutcome::LeaseLost);
        }
        let limits = self.config().walks.clone();
        // A subject enrolled from BVH walks (stored without an ASF) is modelled on segment
        // directions, as `gaitkeeper train` does, so walks of any rig are scored against it.
        let bvh_only = blobs.iter().all(|blob| blob.skeleton_asf.is_empty());
        let config = TrainConfig {
            features: if bvh_only {
                FeatureKind::Segments
            } else {
                self.config().train.features
            },
            ..self.config().train.clone()
        };
        let trained_with = config.clone();
        let subject_id = job.subject_id.clone();
        let sample_ids: Vec<String> = blobs.iter().map(|b| b.id.clone()).collect();
        // Training reports into an atomic; a task writes it to the store a few times a second.
        let done = Arc::new(AtomicU64::new(0.1f64.to_bits()));
        let reporter = tokio::spawn(report_progress(
            self.store().clone(),
            job.id.clone(),
            self.replica_id.clone(),
            Arc::clone(&done),
        ));
        let reported = Arc::clone(&done);
        let max_frames = self.config().max_training_frames;
        let trained = admission
            .run(move || -> Result<_, ServiceError> {
                let mut walks_read = Vec::with_capacity(blobs.len());
                let mut frames = 0usize;
                for blob in &blobs {
                    let mut budget = walks::Budget::new(&limits);
                    // A BVH sample carries its rig (and is stored without an ASF).
                    let asf = Some(blob.skeleton_asf.as_slice()).filter(|asf| !asf.is_empty());
                    let walk = walks::read_any_walk(asf, &blob.amc, &limits, &mut budget)?;
                    frames += walk.motion.frames();
                    if frames > max_frames {
                        return Err(ServiceError::invalid(
                            "samples",
                            format!(
                                "the samples hold more than {max_frames} frames; delete some \
                                 before training"
                            ),
                        ));
                    }
                    walks_read.push((blob.id.clone(), walk));
                }
                let training: Vec<TrainingWalk<'_>> = walks_read
                    .iter()
                    .map(|(name, walk)| TrainingWalk {
                        name,
                        skeleton: &walk.skeleton,
                        motion: &walk.motion,
                    })
                    .collect();
                let progress =
                    |p: f64| reported.store((0.1 + 0.85 * p).to_bits(), Ordering::Relaxed);
                let invalid =
                    |e: crate::model::ModelError| ServiceError::invalid("samples", e.to_string());
                let mut model =
                    train_subject_with_progress(&subject_id, &training, &config, &progress)
                        .map_err(invalid)?;
                // A subject enrolled from BVH keeps the rig, so that their generated walks use it.
                if bvh_only {
                    model.rig = Some(walks_read[0].1.skeleton.clone());
                }
                check_enrollment(&mut model, &training, shipped_background()).map_err(invalid)?;
                crate::recognition::calibrate(&mut model);
                model.validate().map_err(invalid)?;
                Ok(model)
            })
            .await;
        reporter.abort();
        let trained = trained??;
        let _writes = self.registry_writes.lock().await;
        let pipeline = pipeline_id(&trained_with, trained.cross_rig.is_some());
        let row = ModelRow {
            subject_id: job.subject_id.clone(),
            version: 0,
            created_at: now_ms(),
            pipeline: pipeline.clone(),
            sample_ids: serde_json::to_string(&sample_ids).unwrap_or_default(),
            model_json: serde_json::to_string(&trained)
                .map_err(|e| ServiceError::Internal(e.to_string()))?,
            compact: self.compact_bytes(&trained),
            fit_report_json: serde_json::to_string(&trained.fit_report)
                .map_err(|e| ServiceError::Internal(e.to_string()))?,
        };
        let version = match self
            .store()
            .commit_job_model(&row, &job.id, &self.replica_id, now_ms())
            .await
        {
            Err(StoreError::NotFound) => {
                return Err(ServiceError::not_found("subject", &job.subject_id).into());
            }
            Err(StoreError::LeaseLost) => return Err(TrainOutcome::LeaseLost),
            other => other.map_err(ServiceError::from)?,
        };
        self.register(&job.subject_id, version, pipeline, trained);
        Ok(version)
    }

    /// One job.
    pub async fn job(&self, who: &Principal, id: &str) -> Result<JobRow, ServiceError> {
        who.require(Scope::Read)?;
        self.store()
            .job(id)
            .await
            .map_err(|e| ServiceError::from_store(e, "job", id))
    }
}

/// Writes a running job's progress from `done` (f64 bits) every [`PROGRESS_EVERY`] until aborted.
async fn report_progress(
    store: crate::store::Store,
    job_id: String,
    owner: String,
    done: Arc<AtomicU64>,
) {
    let mut written = 0.0;
    loop {
        tokio::time::sleep(PROGRESS_EVERY).await;
        let progress = f64::from_bits(done.load(Ordering::Relaxed));
        if progress >= written + 0.01 {
            match store
                .set_job_progress(&job_id, &owner, progress, now_ms())
                .await
            {
                Ok(_) => written = progress,
                Err(error) => tracing::warn!(%job_id, %error, "job progress not stored"),
            }
        }
    }
}
