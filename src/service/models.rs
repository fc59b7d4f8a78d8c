//! The service's models: the registry loaded at start-up from the stored compact forms, models
//! registered as they are trained, imported or activated, and full models fetched when needed.

use super::registry::Pipelines;
use super::{RegisteredModel, Scoring, Service, ServiceError};
use crate::model::SubjectModel;
use crate::recognition::{CompactModel, Layouts};
use crate::store::ScoringRow;
use std::sync::Arc;

/// Rows turned into registry entries per blocking task at start-up.
const LOAD_BATCH: usize = 2048;

/// A compact form to store for an existing model version: subject, version, bytes.
type Backfill = (String, i64, Vec<u8>);

/// Registry entries decoded from one batch of rows, and the compact forms to store. Each entry
/// goes into its `Arc` where it is decoded, so the load never holds every entry twice.
type Decoded = (Vec<Arc<RegisteredModel>>, Vec<Backfill>);

/// Adds a decoded batch to the registry entries and the compact forms to store.
fn absorb(
    done: Result<Decoded, tokio::task::JoinError>,
    models: &mut Vec<Arc<RegisteredModel>>,
    backfill: &mut Vec<Backfill>,
) -> Result<(), ServiceError> {
    let (entries, more) =
        done.map_err(|e| ServiceError::Internal(format!("registry load: {e}")))?;
    models.extend(entries);
    backfill.extend(more);
    Ok(())
}

/// Registry entries from stored rows, and the compact forms to store for rows that had none.
fn registry_entries(rows: Vec<ScoringRow>, layouts: &Layouts) -> Decoded {
    let mut entries = Vec::with_capacity(rows.len());
    let mut backfill = Vec::new();
    let mut pipelines = Pipelines::default();
    // Decoded together, so that the forms every probe screens lie side by side in memory.
    let mut decoded = CompactModel::from_bytes_batch(
        rows.iter().filter_map(|row| row.compact.as_deref()),
        layouts,
    )
    .into_iter();
    for row in rows {
        if row.compact.is_some() {
            let Some(decoded) = decoded.next() else {
                continue;
            };
            match decoded {
                Ok(compact) => entries.push(Arc::new(RegisteredModel {
                    subject_id: row.subject_id.into(),
                    version: row.version,
                    pipeline: pipelines.share(row.pipeline),
                    scoring: Scoring::Compact(compact),
                })),
                Err(error) => tracing::error!(
                    version = row.version, %error,
                    "stored compact model cannot be read; the subject is not in the registry"
                ),
            }
            continue;
        }
        let Some(stored) = row.model else {
            continue;
        };
        match stored
            .into_text()
            .map_err(|e| e.to_string())
            .and_then(|json| SubjectModel::from_json(&json).map_err(|e| e.to_string()))
        {
            Ok(mut model) => {
                model.rename(&row.subject_id);
                let entry = RegisteredModel::from_model(
                    row.subject_id,
                    row.version,
                    row.pipeline,
                    Arc::new(model),
                    layouts,
                );
                if let Scoring::Compact(compact) = &entry.scoring {
                    backfill.push((
                        entry.subject_id.to_string(),
                        entry.version,
                        compact.to_bytes(),
                    ));
                }
                entries.push(Arc::new(entry));
            }
            Err(error) => tracing::error!(
                version = row.version, %error,
                "stored model cannot be read; the subject is not in the registry"
            ),
        }
    }
    (entries, backfill)
}

impl Service {
    pub(super) async fn load_registry(&self) -> Result<(), ServiceError> {
        use futures_util::StreamExt;
        // Changes announced while loading are applied after it, not under it.
        let _writes = self.registry_writes.lock().await;
        let started = std::time::Instant::now();
        // Read before the entries: a change committed after it is compared by the next
        // reconciliation.
        let generation = self.store.scoring_generation().await?;
        let mut models = Vec::new();
        let mut backfill = Vec::new();
        {
            let mut rows = std::pin::pin!(self.store.active_scoring().chunks(LOAD_BATCH));
            // One batch is decoded on a blocking thread while the next is read.
            let mut decoding: Option<tokio::task::JoinHandle<Decoded>> = None;
            while let Some(batch) = rows.next().await {
                let batch = batch.into_iter().collect::<Result<Vec<_>, _>>()?;
                let layouts = Arc::clone(self.registry.layouts());
                let next = tokio::task::spawn_blocking(move || registry_entries(batch, &layouts));
                if let Some(done) = decoding.replace(next) {
                    absorb(done.await, &mut models, &mut backfill)?;
                }
            }
            if let Some(done) = decoding {
                absorb(done.await, &mut models, &mut backfill)?;
            }
        }
        // After the scan, which holds the store's connection (SQLite has one).
        for (subject_id, version, compact) in backfill {
            self.store
                .set_compact(&subject_id, version, &compact)
                .await?;
        }
        let read_s = started.elapsed().as_secs_f64();
        self.registry.replace(models);
        self.set_in_step_with(generation);
        // What the rows left freed between the entries they became: 12 MB of resident memory at
        // 100,000 subjects.
        super::heap::release_free_memory();
        tracing::info!(
            models = self.registry.len(),
            read_and_decode_seconds = read_s,
            seconds = started.elapsed().as_secs_f64(),
            "registry loaded"
        );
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
        model.rename(subject_id);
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
        CompactModel::of_model(model, self.registry.layouts()).map(|compact| compact.to_bytes())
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
                    model.rename(&subject_id);
                    Arc::new(model)
                })
            })
            .await?
            .map_err(|e| {
                // A version stored by an older build that today's checks refuse.
                ServiceError::NotReady(format!(
                    "model version {} of this subject cannot be used: {e}",
                    entry.version
                ))
            })?;
        self.models
            .insert(&entry.subject_id, entry.version, Arc::clone(&model));
        Ok(model)
    }
}
