//! Keeping this replica's registry in step with the database when other replicas change it.
//!
//! On PostgreSQL every store transaction that changes a subject's active model (training,
//! activation, import, erasure) sends `NOTIFY gaitkeeper_subjects, '<subject id>'`, delivered on
//! commit. Each replica listens, re-reads that subject's active model and applies it (or drops
//! it), typically within milliseconds. Behind that, and after a lost listener connection, a full
//! comparison of `(subject, active version)` with the registry catches anything missed.

use super::error::ServiceError;
use super::{RegisteredModel, Scoring, Service};
use crate::model::SubjectModel;
use crate::recognition::CompactModel;
use crate::store::{Backend, SUBJECT_CHANNEL};
use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;
use tokio::task::JoinHandle;

impl Service {
    /// Starts following changes; returns the background tasks. The listener is connected before
    /// this returns, so a registry loaded afterwards misses nothing.
    pub(super) async fn follow_changes(
        self: &Arc<Self>,
    ) -> Result<Vec<JoinHandle<()>>, ServiceError> {
        let mut tasks = Vec::new();
        if self.store().backend() == Backend::Postgres {
            let mut listener = sqlx::postgres::PgListener::connect(&self.config().database_url)
                .await
                .map_err(|e| ServiceError::Internal(format!("cannot listen for changes: {e}")))?;
            listener
                .listen(SUBJECT_CHANNEL)
                .await
                .map_err(|e| ServiceError::Internal(format!("cannot listen for changes: {e}")))?;
            let service = Arc::clone(self);
            tasks.push(tokio::spawn(async move {
                loop {
                    match listener.try_recv().await {
                        Ok(Some(notification)) => {
                            let subject_id = notification.payload().to_string();
                            if let Err(error) = service.refresh_subject(&subject_id).await {
                                tracing::error!(%error, "registry refresh failed");
                            }
                        }
                        // The connection was lost (and is re-made on the next call):
                        // notifications may have been missed.
                        Ok(None) => {
                            tracing::warn!(
                                "change listener reconnecting; reconciling the registry"
                            );
                            if let Err(error) = service.reconcile_registry().await {
                                tracing::error!(%error, "registry reconciliation failed");
                            }
                        }
                        Err(error) => {
                            tracing::error!(%error, "change listener failed; retrying");
                            tokio::time::sleep(Duration::from_secs(1)).await;
                        }
                    }
                }
            }));
        }
        let service = Arc::clone(self);
        tasks.push(tokio::spawn(async move {
            let period = Duration::from_millis(service.config().reconcile_ms.max(100));
            loop {
                tokio::time::sleep(period).await;
                if let Err(error) = service.reconcile_if_changed().await {
                    tracing::error!(%error, "registry reconciliation failed");
                }
            }
        }));
        Ok(tasks)
    }

    /// Re-reads one subject's active model from the database and applies it to the registry.
    pub async fn refresh_subject(&self, subject_id: &str) -> Result<(), ServiceError> {
        let _writes = self.registry_writes.lock().await;
        match self.store().active_model(subject_id).await? {
            None => {
                if self.unregister(subject_id) {
                    tracing::info!("a subject left the registry (changed elsewhere)");
                }
            }
            Some(row) => {
                if self.registry().get(subject_id).map(|m| m.version) == Some(row.version) {
                    return Ok(());
                }
                tracing::info!(version = row.version, "registry entry refreshed");
                let compact = row
                    .compact
                    .as_deref()
                    .and_then(|b| CompactModel::from_bytes(b, self.registry().layouts()).ok());
                if let Some(compact) = compact {
                    self.registry().upsert(RegisteredModel {
                        subject_id: row.subject_id.into(),
                        version: row.version,
                        pipeline: row.pipeline.into(),
                        scoring: Scoring::Compact(compact),
                    });
                } else {
                    let json = row.model_json;
                    let model = tokio::task::spawn_blocking(move || SubjectModel::from_json(&json))
                        .await
                        .map_err(|e| ServiceError::Internal(e.to_string()))?
                        .map_err(|e| {
                            ServiceError::Internal(format!("stored model unreadable: {e}"))
                        })?;
                    self.register(&row.subject_id, row.version, row.pipeline, model);
                }
            }
        }
        Ok(())
    }

    /// [Reconciles](Service::reconcile_registry) unless the store tells that no active model
    /// changed since the registry was last in step with it (a SQLite file, where reading every
    /// subject's version holds its only connection: 2-3 s at a million subjects, during which
    /// identify waited).
    pub async fn reconcile_if_changed(&self) -> Result<(), ServiceError> {
        let generation = self.store().scoring_generation().await?;
        if generation.is_some() && *self.in_step_with() == generation {
            return Ok(());
        }
        self.reconcile_registry().await?;
        self.set_in_step_with(generation);
        Ok(())
    }

    fn in_step_with(&self) -> std::sync::MutexGuard<'_, Option<(i64, String)>> {
        self.in_step_with.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Records that the registry holds every change up to `generation` (read before the
    /// registry's own read of the store).
    pub(super) fn set_in_step_with(&self, generation: Option<(i64, String)>) {
        *self.in_step_with() = generation;
    }

    /// Compares every `(subject, active version)` in the database with the registry and refreshes
    /// the subjects that differ; returns how many did.
    pub async fn reconcile_registry(&self) -> Result<usize, ServiceError> {
        let stored: HashMap<String, i64> =
            self.store().active_versions().await?.into_iter().collect();
        let snapshot = self.registry().snapshot();
        let mut stale: Vec<String> = snapshot
            .iter()
            .filter(|m| stored.get(&*m.subject_id) != Some(&m.version))
            .map(|m| m.subject_id.to_string())
            .collect();
        let cached: HashMap<&str, i64> = snapshot
            .iter()
            .map(|m| (&*m.subject_id, m.version))
            .collect();
        stale.extend(
            stored
                .iter()
                .filter(|(id, version)| cached.get(id.as_str()) != Some(version))
                .map(|(id, _)| id.clone()),
        );
        stale.sort();
        stale.dedup();
        for subject_id in &stale {
            self.refresh_subject(subject_id).await?;
        }
        Ok(stale.len())
    }
}
