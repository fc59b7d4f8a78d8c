//! Full models kept in memory for verify, generate and the exact re-scoring of an identify
//! shortlist: the most recently used ones, up to a capacity; the rest are read from the store
//! when needed. The registry itself only holds compact scoring copies.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Least-recently-used models `M` by `(subject, version)`.
#[derive(Debug)]
pub struct ModelCache<M> {
    capacity: usize,
    entries: Mutex<Entries<M>>,
}

#[derive(Debug)]
struct Entries<M> {
    clock: u64,
    by_key: HashMap<(String, i64), (Arc<M>, u64)>,
}

impl<M> ModelCache<M> {
    /// A cache of at most `capacity` models (0 keeps none).
    pub fn new(capacity: usize) -> ModelCache<M> {
        ModelCache {
            capacity,
            entries: Mutex::new(Entries {
                clock: 0,
                by_key: HashMap::new(),
            }),
        }
    }

    fn entries(&self) -> std::sync::MutexGuard<'_, Entries<M>> {
        self.entries.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A cached model, marked as just used.
    pub fn get(&self, subject_id: &str, version: i64) -> Option<Arc<M>> {
        let mut entries = self.entries();
        entries.clock += 1;
        let now = entries.clock;
        let entry = entries.by_key.get_mut(&(subject_id.to_string(), version))?;
        entry.1 = now;
        Some(Arc::clone(&entry.0))
    }

    /// Adds a model, evicting the least recently used one when full.
    pub fn insert(&self, subject_id: &str, version: i64, model: Arc<M>) {
        if self.capacity == 0 {
            return;
        }
        let mut entries = self.entries();
        entries.clock += 1;
        let now = entries.clock;
        if entries.by_key.len() >= self.capacity
            && !entries
                .by_key
                .contains_key(&(subject_id.to_string(), version))
            && let Some(oldest) = entries
                .by_key
                .iter()
                .min_by_key(|(_, (_, used))| *used)
                .map(|(key, _)| key.clone())
        {
            entries.by_key.remove(&oldest);
        }
        entries
            .by_key
            .insert((subject_id.to_string(), version), (model, now));
    }

    /// Drops every version of a subject; how many were cached.
    pub fn remove_subject(&self, subject_id: &str) -> usize {
        let mut entries = self.entries();
        let before = entries.by_key.len();
        entries.by_key.retain(|(id, _), _| id != subject_id);
        before - entries.by_key.len()
    }

    /// Models cached.
    pub fn len(&self) -> usize {
        self.entries().by_key.len()
    }

    /// Whether nothing is cached.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evicts_the_least_recently_used_and_forgets_erased_subjects() {
        let cache = ModelCache::new(2);
        cache.insert("a", 1, Arc::new(1));
        cache.insert("b", 1, Arc::new(2));
        assert_eq!(cache.get("a", 1).as_deref(), Some(&1));
        cache.insert("c", 1, Arc::new(3));
        assert!(cache.get("b", 1).is_none(), "b was the least recently used");
        assert!(cache.get("a", 1).is_some() && cache.get("c", 1).is_some());
        cache.insert("a", 2, Arc::new(4));
        assert_eq!(cache.len(), 2);
        assert_eq!(cache.remove_subject("a"), 1, "a1 was evicted, a2 removed");
        assert!(cache.get("a", 1).is_none() && cache.get("a", 2).is_none());
        let none: ModelCache<u8> = ModelCache::new(0);
        none.insert("a", 1, Arc::new(1));
        assert!(none.is_empty());
    }
}
