//! The evaluation manifest: which walks train, which test, which are impostors, and where they are.

use crate::mocap::{Motion, ReadOptions, Skeleton, read_amc_file, read_asf_file};
use crate::model::{SubjectModel, TrainConfig, TrainingWalk, train_subject};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// An enrolled subject of the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnrolledSubject {
    /// Subject id (the CMU subject number).
    pub subject: String,
    /// Walks of the main split's training side.
    pub train: Vec<String>,
    /// Walks of the main split's test side.
    pub test: Vec<String>,
}

impl EnrolledSubject {
    /// Every walk of the subject, training first.
    pub fn walks(&self) -> Vec<String> {
        self.train.iter().chain(&self.test).cloned().collect()
    }
}

/// A never-enrolled person whose walks are non-mated probes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Impostor {
    /// Subject id.
    pub subject: String,
    /// Walk names.
    pub walks: Vec<String>,
}

/// A committed description of an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Short name.
    pub name: String,
    /// What it is.
    pub description: String,
    /// Capture rate of every walk.
    pub frame_rate_hz: f64,
    /// Walks per subject on the training side of cross-validation splits.
    pub train_walks: usize,
    /// Enrolled subjects with the main split.
    pub enrolled: Vec<EnrolledSubject>,
    /// Never-enrolled people.
    pub impostors: Vec<Impostor>,
}

/// One loaded walk.
#[derive(Debug, Clone)]
pub struct Walk {
    /// Walk name, e.g. `07_04`.
    pub name: String,
    /// Whose walk it is.
    pub subject: String,
    /// The walk.
    pub motion: Motion,
}

/// Every walk of a manifest, loaded, with each subject's skeleton.
#[derive(Debug, Clone)]
pub struct Corpus {
    /// Skeletons by subject.
    pub skeletons: BTreeMap<String, Skeleton>,
    /// Walks by name.
    pub walks: BTreeMap<String, Walk>,
}

impl Corpus {
    /// Trains `subject`'s model on the named walks of the corpus.
    pub fn train(
        &self,
        subject: &str,
        names: &[String],
        config: &TrainConfig,
    ) -> Result<SubjectModel, String> {
        let skeleton = &self.skeletons[subject];
        let walks: Vec<TrainingWalk<'_>> = names
            .iter()
            .map(|name| TrainingWalk {
                name,
                skeleton,
                motion: &self.walks[name].motion,
            })
            .collect();
        train_subject(subject, &walks, config).map_err(|e| format!("{subject}: {e}"))
    }
}

impl Manifest {
    /// Reads a manifest file.
    pub fn read(path: &Path) -> Result<Manifest, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let manifest: Manifest =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        manifest
            .check()
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(manifest)
    }

    fn check(&self) -> Result<(), String> {
        if self.enrolled.len() < 2 {
            return Err("at least two enrolled subjects are needed".into());
        }
        for subject in &self.enrolled {
            if subject.train.is_empty() || subject.test.is_empty() {
                return Err(format!(
                    "subject {} needs training and test walks",
                    subject.subject
                ));
            }
            if subject.walks().len() < self.train_walks + 1 {
                return Err(format!(
                    "subject {} has fewer than train_walks + 1 walks",
                    subject.subject
                ));
            }
        }
        if self.train_walks == 0 {
            return Err("train_walks must be at least 1".into());
        }
        Ok(())
    }

    /// Enrolled subject ids in manifest order.
    pub fn subjects(&self) -> Vec<String> {
        self.enrolled.iter().map(|s| s.subject.clone()).collect()
    }

    /// Loads every walk from `data`: `subjects/SS/SS.asf` and `subjects/SS/NAME.amc` (or `.amc.gz`).
    pub fn load(&self, data: &Path) -> Result<Corpus, String> {
        let mut corpus = Corpus {
            skeletons: BTreeMap::new(),
            walks: BTreeMap::new(),
        };
        let people = self
            .enrolled
            .iter()
            .map(|s| (s.subject.clone(), s.walks()))
            .chain(
                self.impostors
                    .iter()
                    .map(|i| (i.subject.clone(), i.walks.clone())),
            );
        let options = ReadOptions::default();
        for (subject, walks) in people {
            let folder = data.join("subjects").join(&subject);
            let skeleton = read_asf_file(&folder.join(format!("{subject}.asf")), &options)
                .map_err(|e| e.to_string())?;
            for name in walks {
                let path = existing(&folder, &name)?;
                let mut motion =
                    read_amc_file(&path, &skeleton, &options).map_err(|e| e.to_string())?;
                motion.frame_rate_hz = self.frame_rate_hz;
                corpus.walks.insert(
                    name.clone(),
                    Walk {
                        name,
                        subject: subject.clone(),
                        motion,
                    },
                );
            }
            corpus.skeletons.insert(subject, skeleton);
        }
        Ok(corpus)
    }
}

fn existing(folder: &Path, name: &str) -> Result<PathBuf, String> {
    ["amc", "amc.gz", "AMC"]
        .iter()
        .map(|ext| folder.join(format!("{name}.{ext}")))
        .find(|path| path.exists())
        .ok_or_else(|| format!("{}: no {name}.amc or {name}.amc.gz", folder.display()))
}

/// The `index`-th of the `k`-subsets of `0..n` in lexicographic order (wrapping around).
pub fn combination(n: usize, k: usize, index: usize) -> Vec<usize> {
    let all = combinations(n, k);
    all[index % all.len().max(1)].clone()
}

/// Every `k`-subset of `0..n` in lexicographic order.
pub fn combinations(n: usize, k: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut current = Vec::with_capacity(k);
    fn extend(
        start: usize,
        n: usize,
        k: usize,
        current: &mut Vec<usize>,
        out: &mut Vec<Vec<usize>>,
    ) {
        if current.len() == k {
            out.push(current.clone());
            return;
        }
        for i in start..n {
            current.push(i);
            extend(i + 1, n, k, current, out);
            current.pop();
        }
    }
    if k <= n {
        extend(0, n, k, &mut current, &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirty_five_ways_to_choose_three_of_seven() {
        let all = combinations(7, 3);
        assert_eq!(all.len(), 35);
        assert_eq!(all[0], vec![0, 1, 2]);
        assert_eq!(all[34], vec![4, 5, 6]);
        assert_eq!(combination(7, 3, 35), vec![0, 1, 2]);
    }
}
