//! The registry's snapshot: a persistent B+ tree of registered models sorted by subject id.
//!
//! A change to one subject copies only the nodes on the path to it (at most [`MAX_NODE`]
//! pointers per level, three or four levels for a million subjects); every other node is shared
//! with the previous snapshot, so readers keep their snapshot while writers build the next one
//! and no change costs time in the size of the gallery. Leaves are slices of entries: iterating
//! a snapshot walks them in subject order.

use std::sync::Arc;

/// What a snapshot is sorted by.
pub trait Keyed {
    /// The sort key (a subject id).
    fn key(&self) -> &str;
}

/// Most entries in a leaf, and most children of a branch.
const MAX_NODE: usize = 64;
/// Fewest entries or children a node keeps after a removal (else it joins a neighbour).
const MIN_NODE: usize = MAX_NODE / 4;
/// How full a snapshot built in one go fills its nodes.
const BUILD_NODE: usize = MAX_NODE * 3 / 4;

/// A child of a branch, with the first entry under it (its smallest subject id).
#[derive(Debug)]
struct Child<T> {
    first: Arc<T>,
    node: Arc<Node<T>>,
}

#[derive(Debug)]
enum Node<T> {
    Leaf(Vec<Arc<T>>),
    Branch(Vec<Child<T>>),
}

// Cloning copies pointers only, whatever `T` is.
impl<T> Clone for Child<T> {
    fn clone(&self) -> Self {
        Child {
            first: Arc::clone(&self.first),
            node: Arc::clone(&self.node),
        }
    }
}

impl<T> Clone for Node<T> {
    fn clone(&self) -> Self {
        match self {
            Node::Leaf(entries) => Node::Leaf(entries.clone()),
            Node::Branch(children) => Node::Branch(children.clone()),
        }
    }
}

impl<T> Node<T> {
    fn len(&self) -> usize {
        match self {
            Node::Leaf(entries) => entries.len(),
            Node::Branch(children) => children.len(),
        }
    }

    fn first(&self) -> &Arc<T> {
        match self {
            Node::Leaf(entries) => &entries[0],
            Node::Branch(children) => &children[0].first,
        }
    }

    fn child(node: Node<T>) -> Child<T> {
        Child {
            first: Arc::clone(node.first()),
            node: Arc::new(node),
        }
    }

    /// This node, or two halves of it when it grew past [`MAX_NODE`].
    fn split(self) -> Vec<Child<T>> {
        if self.len() <= MAX_NODE {
            return vec![Node::child(self)];
        }
        match self {
            Node::Leaf(mut entries) => {
                let right = entries.split_off(entries.len() / 2);
                vec![
                    Node::child(Node::Leaf(entries)),
                    Node::child(Node::Leaf(right)),
                ]
            }
            Node::Branch(mut children) => {
                let right = children.split_off(children.len() / 2);
                vec![
                    Node::child(Node::Branch(children)),
                    Node::child(Node::Branch(right)),
                ]
            }
        }
    }

    /// Two neighbours (of the same kind and depth) as one node, split again if too big.
    fn join(left: &Node<T>, right: &Node<T>) -> Vec<Child<T>> {
        let joined = match (left, right) {
            (Node::Leaf(a), Node::Leaf(b)) => Node::Leaf(a.iter().chain(b).cloned().collect()),
            (Node::Branch(a), Node::Branch(b)) => {
                Node::Branch(a.iter().chain(b).cloned().collect())
            }
            // Every leaf is at the same depth, so neighbours are of one kind.
            _ => unreachable!("neighbours of different depths"),
        };
        joined.split()
    }
}

/// The child of `children` under which `subject_id` lies (or would be inserted).
fn child_index<T: Keyed>(children: &[Child<T>], subject_id: &str) -> usize {
    children
        .partition_point(|c| c.first.key() <= subject_id)
        .saturating_sub(1)
}

fn leaf_index<T: Keyed>(entries: &[Arc<T>], subject_id: &str) -> Result<usize, usize> {
    entries.binary_search_by(|m| m.key().cmp(subject_id))
}

/// `node` with `model` added or replacing its subject's entry; whether it replaced one.
fn upsert<T: Keyed>(node: &Node<T>, model: Arc<T>) -> (Vec<Child<T>>, bool) {
    match node {
        Node::Leaf(entries) => {
            let mut entries = entries.clone();
            let replaced = match leaf_index(&entries, model.key()) {
                Ok(at) => {
                    entries[at] = model;
                    true
                }
                Err(at) => {
                    entries.insert(at, model);
                    false
                }
            };
            (Node::Leaf(entries).split(), replaced)
        }
        Node::Branch(children) => {
            let at = child_index(children, model.key());
            let (replacement, replaced) = upsert(&children[at].node, model);
            let mut children = children.clone();
            children.splice(at..=at, replacement);
            (Node::Branch(children).split(), replaced)
        }
    }
}

/// `node` without `subject_id`'s entry (`None` when it was not there); an emptied node is
/// returned empty for the parent to drop.
fn remove<T: Keyed>(node: &Node<T>, subject_id: &str) -> Option<Node<T>> {
    match node {
        Node::Leaf(entries) => {
            let at = leaf_index(entries, subject_id).ok()?;
            let mut entries = entries.clone();
            entries.remove(at);
            Some(Node::Leaf(entries))
        }
        Node::Branch(children) => {
            let at = child_index(children, subject_id);
            let smaller = remove(&children[at].node, subject_id)?;
            let mut children = children.clone();
            if smaller.len() == 0 {
                children.remove(at);
            } else if smaller.len() >= MIN_NODE || children.len() == 1 {
                children[at] = Node::child(smaller);
            } else {
                // Too small: joined with a neighbour, so nodes stay at least a quarter full.
                let (left, right, from) = if at > 0 {
                    (&*children[at - 1].node, &smaller, at - 1)
                } else {
                    (&smaller, &*children[at + 1].node, at)
                };
                let joined = Node::join(left, right);
                children.splice(from..=from + 1, joined);
            }
            Some(Node::Branch(children))
        }
    }
}

/// An immutable, sorted snapshot of the registry; cloning it costs one reference count.
#[derive(Debug)]
pub struct Snapshot<T> {
    root: Option<Arc<Node<T>>>,
    len: usize,
}

impl<T> Clone for Snapshot<T> {
    fn clone(&self) -> Self {
        Snapshot {
            root: self.root.clone(),
            len: self.len,
        }
    }
}

impl<T> Default for Snapshot<T> {
    fn default() -> Self {
        Snapshot { root: None, len: 0 }
    }
}

impl<T: Keyed> Snapshot<T> {
    /// A snapshot of `models`, which must be sorted by subject id without repeats.
    pub(super) fn from_sorted(models: Vec<Arc<T>>) -> Snapshot<T> {
        let len = models.len();
        if models.is_empty() {
            return Snapshot::default();
        }
        let mut level: Vec<Node<T>> = models
            .chunks(BUILD_NODE)
            .map(|chunk| Node::Leaf(chunk.to_vec()))
            .collect();
        while level.len() > 1 {
            let count = level.len();
            let mut children = level.into_iter().map(Node::child).peekable();
            level = Vec::with_capacity(count / BUILD_NODE + 1);
            // Each branch collects its own children: splitting them off one vector left every
            // branch holding that vector's capacity (68 MiB resident at a million subjects).
            while children.peek().is_some() {
                level.push(Node::Branch(children.by_ref().take(BUILD_NODE).collect()));
            }
        }
        Snapshot {
            root: level.pop().map(Arc::new),
            len,
        }
    }

    /// This snapshot with `model` added, or replacing its subject's entry.
    pub(super) fn with(&self, model: Arc<T>) -> Snapshot<T> {
        let Some(root) = &self.root else {
            return Snapshot {
                root: Some(Arc::new(Node::Leaf(vec![model]))),
                len: 1,
            };
        };
        let (mut top, replaced) = upsert(root, model);
        let root = if top.len() == 1 {
            top.remove(0).node
        } else {
            Arc::new(Node::Branch(top))
        };
        Snapshot {
            root: Some(root),
            len: self.len + usize::from(!replaced),
        }
    }

    /// This snapshot without `subject_id`, or `None` when it holds no such subject.
    pub(super) fn without(&self, subject_id: &str) -> Option<Snapshot<T>> {
        let mut root = remove(self.root.as_deref()?, subject_id)?;
        // A root with one child gives way to it; an empty one to nothing.
        while let Node::Branch(children) = &root
            && children.len() == 1
        {
            root = (*children[0].node).clone();
        }
        Some(Snapshot {
            root: (root.len() > 0).then(|| Arc::new(root)),
            len: self.len - 1,
        })
    }

    /// Number of subjects.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it holds no subject.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// One subject's entry.
    pub fn get(&self, subject_id: &str) -> Option<&Arc<T>> {
        let mut node = self.root.as_deref()?;
        loop {
            match node {
                Node::Branch(children) => node = &children[child_index(children, subject_id)].node,
                Node::Leaf(entries) => {
                    return leaf_index(entries, subject_id).ok().map(|at| &entries[at]);
                }
            }
        }
    }

    /// The entry with the smallest subject id.
    pub fn first(&self) -> Option<&Arc<T>> {
        self.root.as_deref().map(Node::first)
    }

    /// The entries in runs of consecutive subjects (the tree's leaves), in subject order.
    pub fn chunks(&self) -> Vec<&[Arc<T>]> {
        let mut chunks = Vec::with_capacity(self.len / MIN_NODE + 1);
        let mut stack: Vec<&Node<T>> = self.root.as_deref().into_iter().collect();
        while let Some(node) = stack.pop() {
            match node {
                Node::Leaf(entries) => chunks.push(entries.as_slice()),
                Node::Branch(children) => stack.extend(children.iter().rev().map(|c| &*c.node)),
            }
        }
        chunks
    }

    /// Every entry, in subject order.
    pub fn iter(&self) -> impl Iterator<Item = &Arc<T>> {
        self.chunks().into_iter().flatten()
    }

    /// How many of this snapshot's nodes `other` does not share, and how many nodes this one
    /// has: what a change from `other` to this snapshot copied.
    pub fn nodes_not_shared_with(&self, other: &Snapshot<T>) -> (usize, usize) {
        fn walk<'a, T>(node: &'a Arc<Node<T>>, out: &mut Vec<&'a Arc<Node<T>>>) {
            out.push(node);
            if let Node::Branch(children) = &**node {
                for child in children {
                    walk(&child.node, out);
                }
            }
        }
        let (mut mine, mut theirs) = (Vec::new(), Vec::new());
        if let Some(root) = &self.root {
            walk(root, &mut mine);
        }
        if let Some(root) = &other.root {
            walk(root, &mut theirs);
        }
        let shared: std::collections::HashSet<*const Node<T>> =
            theirs.iter().map(|n| Arc::as_ptr(n)).collect();
        let copied = mine
            .iter()
            .filter(|n| !shared.contains(&Arc::as_ptr(n)))
            .count();
        (copied, mine.len())
    }

    /// Depth of the tree (1 for a single leaf, 0 when empty).
    pub fn depth(&self) -> usize {
        let mut depth = 0;
        let mut node = self.root.as_deref();
        while let Some(n) = node {
            depth += 1;
            node = match n {
                Node::Branch(children) => Some(&*children[0].node),
                Node::Leaf(_) => None,
            };
        }
        depth
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use std::collections::BTreeMap;

    #[derive(Debug, PartialEq)]
    struct Entry {
        id: String,
        value: u64,
    }

    impl Keyed for Entry {
        fn key(&self) -> &str {
            &self.id
        }
    }

    fn entry(id: usize, value: u64) -> Arc<Entry> {
        Arc::new(Entry {
            id: format!("s{id:07}"),
            value,
        })
    }

    fn contents(snapshot: &Snapshot<Entry>) -> Vec<(String, u64)> {
        snapshot.iter().map(|e| (e.id.clone(), e.value)).collect()
    }

    /// Every leaf at one depth, every node within its bounds, keys sorted, separators right.
    fn check_shape(snapshot: &Snapshot<Entry>) {
        fn walk(node: &Node<Entry>, depth: usize, is_root: bool, leaves: &mut Vec<usize>) {
            assert!(
                node.len() <= MAX_NODE,
                "node of {} > {MAX_NODE}",
                node.len()
            );
            assert!(is_root || node.len() > 0);
            let capacity = match node {
                Node::Leaf(entries) => entries.capacity(),
                Node::Branch(children) => children.capacity(),
            };
            assert!(capacity <= 2 * MAX_NODE, "node holding room for {capacity}");
            match node {
                Node::Leaf(_) => leaves.push(depth),
                Node::Branch(children) => {
                    assert!(is_root || !children.is_empty());
                    for child in children {
                        assert!(
                            Arc::ptr_eq(&child.first, child.node.first()),
                            "stale separator"
                        );
                        walk(&child.node, depth + 1, false, leaves);
                    }
                }
            }
        }
        let mut leaves = Vec::new();
        if let Some(root) = &snapshot.root {
            walk(root, 1, true, &mut leaves);
        }
        assert!(
            leaves.windows(2).all(|w| w[0] == w[1]),
            "leaves at depths {leaves:?}"
        );
        let keys: Vec<_> = snapshot.iter().map(|e| e.id.clone()).collect();
        assert!(keys.windows(2).all(|w| w[0] < w[1]), "not sorted");
        assert_eq!(keys.len(), snapshot.len());
    }

    #[test]
    fn one_upsert_into_a_large_snapshot_copies_only_its_path() {
        let size = 200_000;
        let base = Snapshot::from_sorted((0..size).map(|i| entry(i * 2, 0)).collect());
        check_shape(&base);
        let (_, nodes) = base.nodes_not_shared_with(&Snapshot::default());
        let depth = base.depth();
        assert!(depth >= 3, "depth {depth}");
        for (label, next) in [
            ("replace", base.with(entry(1000 * 2, 7))),
            ("insert", base.with(entry(1000 * 2 + 1, 7))),
            (
                "insert first",
                base.with(Arc::new(Entry {
                    id: "a".into(),
                    value: 1,
                })),
            ),
            ("insert last", base.with(entry(size * 2 + 1, 7))),
            (
                "remove",
                base.without(&format!("s{:07}", 5000 * 2)).expect("there"),
            ),
        ] {
            let (copied, total) = next.nodes_not_shared_with(&base);
            // The path from the root to the leaf, plus a split node and a new root at most.
            assert!(
                copied <= depth + 2,
                "{label}: {copied} of {total} nodes copied"
            );
            assert!(
                total + 10 >= nodes,
                "{label}: {total} nodes, before {nodes}"
            );
            check_shape(&next);
        }
        // The untouched entries are the same allocations, and the old snapshot is unchanged.
        let next = base.with(entry(1000 * 2, 7));
        assert_eq!(next.get("s0002000").map(|e| e.value), Some(7));
        assert_eq!(base.get("s0002000").map(|e| e.value), Some(0));
        assert!(Arc::ptr_eq(
            base.get("s0300000").expect("there"),
            next.get("s0300000").expect("there")
        ));
        assert_eq!(next.len(), size);
    }

    #[test]
    fn random_changes_match_an_ordered_map() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for start in [0usize, 1, 63, 64, 65, 5000] {
            let mut reference: BTreeMap<String, u64> = BTreeMap::new();
            let initial: Vec<_> = (0..start).map(|i| entry(i * 3, i as u64)).collect();
            for e in &initial {
                reference.insert(e.id.clone(), e.value);
            }
            let mut snapshot = Snapshot::from_sorted(initial);
            check_shape(&snapshot);
            for step in 0..4000u64 {
                let id = rng.random_range(0..start.max(50) * 3);
                let key = format!("s{id:07}");
                if rng.random_range(0..3) == 0 {
                    let was = reference.remove(&key).is_some();
                    match snapshot.without(&key) {
                        Some(next) => {
                            assert!(was, "removed {key} that was not there");
                            snapshot = next;
                        }
                        None => assert!(!was, "{key} not removed"),
                    }
                } else {
                    reference.insert(key.clone(), step);
                    snapshot = snapshot.with(Arc::new(Entry {
                        id: key,
                        value: step,
                    }));
                }
                if step % 500 == 0 {
                    check_shape(&snapshot);
                }
            }
            check_shape(&snapshot);
            let expected: Vec<_> = reference.into_iter().collect();
            assert_eq!(contents(&snapshot), expected, "start {start}");
            for (key, value) in &expected {
                assert_eq!(snapshot.get(key).map(|e| e.value), Some(*value));
            }
            assert!(snapshot.get("zzz").is_none() && snapshot.get("").is_none());
        }
    }

    #[test]
    fn emptied_and_rebuilt() {
        let mut snapshot = Snapshot::from_sorted((0..500).map(|i| entry(i, 0)).collect());
        for i in 0..500 {
            snapshot = snapshot.without(&format!("s{i:07}")).expect("there");
            check_shape(&snapshot);
        }
        assert!(snapshot.is_empty() && snapshot.first().is_none() && snapshot.depth() == 0);
        assert!(snapshot.without("s0000001").is_none());
        snapshot = snapshot.with(entry(9, 1));
        assert_eq!(contents(&snapshot), vec![("s0000009".to_string(), 1)]);
    }
}
