//! The in-memory registry: how to score the active model of every subject, as an immutable
//! snapshot that readers clone in O(1) and writers replace. Diagonal and spherical models are
//! held in their compact single-precision form (about 2 kB each); other models in full.

use crate::model::SubjectModel;
use crate::recognition::{CompactModel, Layouts};
use std::sync::{Arc, RwLock};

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
    pub subject_id: String,
    /// Active version.
    pub version: i64,
    /// Pipeline identifier.
    pub pipeline: String,
    /// How it scores.
    pub scoring: Scoring,
}

impl RegisteredModel {
    /// The entry of a full model: compact when it has a compact form.
    pub fn from_model(
        subject_id: String,
        version: i64,
        pipeline: String,
        model: Arc<SubjectModel>,
        layouts: &Layouts,
    ) -> RegisteredModel {
        let scoring = match CompactModel::from_model(&model, layouts.intern(&model.layout)) {
            Some(compact) => Scoring::Compact(compact),
            None => Scoring::Exact(model),
        };
        RegisteredModel {
            subject_id,
            version,
            pipeline,
            scoring,
        }
    }
}

/// Snapshot of the registry, sorted by subject id.
pub type Gallery = Arc<Vec<Arc<RegisteredModel>>>;

/// Active models by subject, kept in step with the store.
#[derive(Debug, Default)]
pub struct Registry {
    snapshot: RwLock<Gallery>,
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

    /// Replaces everything.
    pub fn replace(&self, mut models: Vec<Arc<RegisteredModel>>) {
        models.sort_by(|a, b| a.subject_id.cmp(&b.subject_id));
        self.set(models);
        self.record();
    }

    /// Adds or replaces one subject's model.
    pub fn upsert(&self, model: RegisteredModel) {
        let mut models: Vec<Arc<RegisteredModel>> = self.snapshot().iter().cloned().collect();
        match models.binary_search_by(|m| m.subject_id.as_str().cmp(&model.subject_id)) {
            Ok(index) => models[index] = Arc::new(model),
            Err(index) => models.insert(index, Arc::new(model)),
        }
        self.set(models);
        self.record();
    }

    /// Removes a subject; whether it was there.
    pub fn remove(&self, subject_id: &str) -> bool {
        let mut models: Vec<Arc<RegisteredModel>> = self.snapshot().iter().cloned().collect();
        let before = models.len();
        models.retain(|m| m.subject_id != subject_id);
        let removed = models.len() != before;
        self.set(models);
        self.record();
        removed
    }

    /// One subject's active model.
    pub fn get(&self, subject_id: &str) -> Option<Arc<RegisteredModel>> {
        let snapshot = self.snapshot();
        snapshot
            .binary_search_by(|m| m.subject_id.as_str().cmp(subject_id))
            .ok()
            .map(|index| snapshot[index].clone())
    }

    /// Number of subjects with an active model.
    pub fn len(&self) -> usize {
        self.snapshot().len()
    }

    /// Whether no subject has a model.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn set(&self, models: Vec<Arc<RegisteredModel>>) {
        *self.snapshot.write().unwrap_or_else(|e| e.into_inner()) = Arc::new(models);
    }

    fn record(&self) {
        metrics::gauge!("gaitkeeper_registry_models").set(self.len() as f64);
    }
}
