//! The in-memory registry: how to score the active model of every subject, as an immutable
//! snapshot that readers clone in O(1) and writers replace by a persistent update
//! ([`Gallery`]): a change to one subject copies the path to it, not the gallery. Diagonal and
//! spherical models are held in their compact single-precision form (about 2 kB each); other
//! models in full.

use super::snapshot::{Keyed, Snapshot};
use crate::model::SubjectModel;
use crate::recognition::{CompactModel, Layouts};
use std::sync::{Arc, Mutex, RwLock};

/// How a registered model scores a probe.
#[derive(Debug)]
pub enum Scoring {
    /// Screened in `f32`; the full model is read from the store (or the cache) when needed.
    Compact(CompactModel),
    /// Scored exactly every time (no compact form).
    Exact(Arc<SubjectModel>),
}

/// One subject's active model.
#[derive(Debug)]
pub struct RegisteredModel {
    /// Subject id.
    pub subject_id: Box<str>,
    /// Active version.
    pub version: i64,
    /// Pipeline identifier, one copy shared by the entries of a pipeline.
    pub pipeline: Arc<str>,
    /// How it scores.
    pub scoring: Scoring,
}

/// What a registry entry is made from: subject id, active version, pipeline, full model.
pub type ActiveModel = (String, i64, String, Arc<SubjectModel>);

impl RegisteredModel {
    /// The entry of a full model: compact when it has a compact form.
    pub fn from_model(
        subject_id: String,
        version: i64,
        pipeline: String,
        model: Arc<SubjectModel>,
        layouts: &Layouts,
    ) -> RegisteredModel {
        let mut entries =
            RegisteredModel::from_models(vec![(subject_id, version, pipeline, model)], layouts);
        entries.swap_remove(0)
    }

    /// The entries of many full models, their own compact forms built first and the cross-rig
    /// forms after, so that the forms every probe screens lie side by side in memory.
    pub fn from_models(models: Vec<ActiveModel>, layouts: &Layouts) -> Vec<RegisteredModel> {
        let mut pipelines = Pipelines::default();
        let mut compact: Vec<Option<CompactModel>> = models
            .iter()
            .map(|(_, _, _, model)| CompactModel::from_model(model, layouts.intern(&model.layout)))
            .collect();
        for (compact, (_, _, _, model)) in compact.iter_mut().zip(&models) {
            if let Some(compact) = compact {
                compact.attach_cross_rig(model, layouts);
            }
        }
        models
            .into_iter()
            .zip(compact)
            .map(
                |((subject_id, version, pipeline, model), compact)| RegisteredModel {
                    subject_id: subject_id.into(),
                    version,
                    pipeline: pipelines.share(pipeline),
                    scoring: match compact {
                        Some(compact) => Scoring::Compact(compact),
                        None => Scoring::Exact(model),
                    },
                },
            )
            .collect()
    }
}

/// One copy of each pipeline identifier for the entries built together: a gallery has one or two
/// pipelines, and each entry's own copy was a heap allocation.
#[derive(Debug, Default)]
pub(super) struct Pipelines {
    last: Option<Arc<str>>,
}

impl Pipelines {
    /// The shared copy of `pipeline`: the last one handed out when equal, else a new one.
    pub(super) fn share(&mut self, pipeline: String) -> Arc<str> {
        match &self.last {
            Some(last) if **last == *pipeline => Arc::clone(last),
            _ => Arc::clone(self.last.insert(pipeline.into())),
        }
    }
}

impl Keyed for RegisteredModel {
    fn key(&self) -> &str {
        &self.subject_id
    }
}

/// A snapshot of the registry: every subject's active model, sorted by subject id.
pub type Gallery = Snapshot<RegisteredModel>;

/// Active models by subject, kept in step with the store. Readers take the current snapshot
/// (one reference count, under a read lock held for no longer); a writer builds the next
/// snapshot from the current one, copying only the path to the subject it changes.
#[derive(Debug, Default)]
pub struct Registry {
    snapshot: RwLock<Gallery>,
    /// Serialises writers, so no change is built on a snapshot another writer is replacing.
    writer: Mutex<()>,
    layouts: Arc<Layouts>,
}

impl Registry {
    /// The feature layouts the entries share.
    pub fn layouts(&self) -> &Arc<Layouts> {
        &self.layouts
    }

    /// The current snapshot.
    pub fn snapshot(&self) -> Gallery {
        self.snapshot
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// Replaces everything (one entry per subject; of repeats, the last is kept).
    pub fn replace(&self, mut models: Vec<Arc<RegisteredModel>>) {
        let _writer = self.writer.lock().unwrap_or_else(|e| e.into_inner());
        models.reverse();
        models.sort_by(|a, b| a.subject_id.cmp(&b.subject_id));
        models.dedup_by(|a, b| a.subject_id == b.subject_id);
        self.set(Gallery::from_sorted(models));
    }

    /// Adds or replaces one subject's model.
    pub fn upsert(&self, model: RegisteredModel) {
        self.upsert_all(vec![model]);
    }

    /// Adds or replaces several subjects' models, published as one change.
    pub fn upsert_all(&self, models: Vec<RegisteredModel>) {
        let _writer = self.writer.lock().unwrap_or_else(|e| e.into_inner());
        let mut next = self.snapshot();
        for model in models {
            next = next.with(Arc::new(model));
        }
        self.set(next);
    }

    /// Removes a subject; whether it was there.
    pub fn remove(&self, subject_id: &str) -> bool {
        let _writer = self.writer.lock().unwrap_or_else(|e| e.into_inner());
        match self.snapshot().without(subject_id) {
            Some(next) => {
                self.set(next);
                true
            }
            None => false,
        }
    }

    /// One subject's active model.
    pub fn get(&self, subject_id: &str) -> Option<Arc<RegisteredModel>> {
        self.snapshot().get(subject_id).cloned()
    }

    /// Number of subjects with an active model.
    pub fn len(&self) -> usize {
        self.snapshot().len()
    }

    /// Whether no subject has a model.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn set(&self, next: Gallery) {
        let len = next.len();
        // The old snapshot is dropped after the lock is released (freeing is not done under it).
        let _previous = std::mem::replace(
            &mut *self.snapshot.write().unwrap_or_else(|e| e.into_inner()),
            next,
        );
        metrics::gauge!("gaitkeeper_registry_models").set(len as f64);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_built_together_share_one_copy_of_each_pipeline_in_a_row() {
        let mut pipelines = Pipelines::default();
        let first = pipelines.share("angles+segments".into());
        let again = pipelines.share("angles+segments".into());
        let other = pipelines.share("angles".into());
        let back = pipelines.share("angles+segments".into());
        assert!(Arc::ptr_eq(&first, &again));
        assert_eq!((&*other, &*back), ("angles", "angles+segments"));
        assert!(!Arc::ptr_eq(&first, &back));
    }

    #[test]
    fn a_compact_entry_header_stays_small() {
        // A million of them are resident: each 8 bytes here is 8 MB there.
        assert!(std::mem::size_of::<CompactModel>() <= 64);
        assert!(std::mem::size_of::<RegisteredModel>() <= 104);
    }
}
