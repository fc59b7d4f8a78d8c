//! The registry under change: one subject's change in a gallery of 100,000 copies only the path
//! to it (the other entries and the tree's other nodes are shared with the previous snapshot),
//! and readers that take snapshots while writers change the registry always see a whole,
//! sorted snapshot.

#[path = "common/mod.rs"]
mod common;

use gaitkeeper::model::{SubjectModel, TrainConfig};
use gaitkeeper::service::{RegisteredModel, Registry, Scoring};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

fn model() -> Arc<SubjectModel> {
    let config = TrainConfig {
        restarts: 1,
        max_iter: 10,
        ..TrainConfig::default()
    };
    Arc::new(common::train("07", &["01", "02"], &config))
}

fn entry(model: &Arc<SubjectModel>, index: usize, version: i64) -> RegisteredModel {
    RegisteredModel {
        subject_id: format!("s{index:07}").into(),
        version,
        pipeline: "test".into(),
        scoring: Scoring::Exact(Arc::clone(model)),
    }
}

#[test]
fn one_change_in_a_large_registry_copies_only_its_path() {
    let model = model();
    let registry = Registry::default();
    let size = 100_000;
    registry.replace(
        (0..size)
            .map(|i| Arc::new(entry(&model, i * 2, 1)))
            .collect(),
    );
    let before = registry.snapshot();
    let depth = before.depth();
    let (_, nodes) = before.nodes_not_shared_with(&Default::default());
    registry.upsert(entry(&model, 777 * 2, 2));
    let after = registry.snapshot();
    let (copied, _) = after.nodes_not_shared_with(&before);
    assert!(
        copied <= depth + 2,
        "an upsert copied {copied} of {nodes} nodes (depth {depth})"
    );
    assert!(nodes > 1000, "{nodes} nodes: the gallery is not one block");
    // Every other entry is the same allocation in both snapshots.
    let shared = before
        .iter()
        .zip(after.iter())
        .filter(|(a, b)| Arc::ptr_eq(a, b))
        .count();
    assert_eq!(shared, size - 1);
    assert_eq!(after.get("s0001554").map(|m| m.version), Some(2));
    assert_eq!(
        before.get("s0001554").map(|m| m.version),
        Some(1),
        "old snapshot unchanged"
    );

    assert!(registry.remove("s0000010"));
    assert!(!registry.remove("s0000011"));
    let (copied, _) = registry.snapshot().nodes_not_shared_with(&after);
    assert!(copied <= depth + 2, "a removal copied {copied} nodes");
    assert_eq!(registry.len(), size - 1);
}

#[test]
fn readers_see_whole_sorted_snapshots_while_writers_change_them() {
    let model = model();
    let registry = Arc::new(Registry::default());
    registry.replace((0..5000).map(|i| Arc::new(entry(&model, i, 1))).collect());
    let stop = Arc::new(AtomicBool::new(false));
    let readers: Vec<_> = (0..2)
        .map(|_| {
            let registry = Arc::clone(&registry);
            let stop = Arc::clone(&stop);
            std::thread::spawn(move || {
                let mut seen = 0;
                while !stop.load(Ordering::Relaxed) {
                    let snapshot = registry.snapshot();
                    let ids: Vec<&str> = snapshot.iter().map(|m| &*m.subject_id).collect();
                    assert_eq!(ids.len(), snapshot.len(), "length and contents agree");
                    assert!(ids.windows(2).all(|w| w[0] < w[1]), "sorted, no repeats");
                    // Writers only add subjects after the first 5000 (and drop some of those).
                    assert!(snapshot.len() >= 5000);
                    seen += 1;
                }
                seen
            })
        })
        .collect();
    let writers: Vec<_> = (0..2)
        .map(|w| {
            let registry = Arc::clone(&registry);
            let model = Arc::clone(&model);
            std::thread::spawn(move || {
                for round in 0..2000 {
                    let index = 5000 + w * 10_000 + round;
                    registry.upsert_all(vec![entry(&model, index, 1), entry(&model, round, 3)]);
                    if round % 2 == 0 {
                        assert!(registry.remove(&format!("s{index:07}")));
                    }
                }
            })
        })
        .collect();
    for writer in writers {
        writer.join().expect("writer");
    }
    stop.store(true, Ordering::Relaxed);
    for reader in readers {
        assert!(reader.join().expect("reader") > 0);
    }
    let snapshot = registry.snapshot();
    assert_eq!(snapshot.len(), 5000 + 2 * 1000, "every write applied once");
    assert!(snapshot.iter().take(2000).all(|m| m.version == 3));
    assert!(
        snapshot
            .iter()
            .skip(2000)
            .take(3000)
            .all(|m| m.version == 1)
    );
}
