//! The cross-format protocol: people enrolled from walks in one format (AMC on its ASF, or BVH on
//! its own rig) and identified from walks in the other, with the decision the CLI and service
//! make (default normalisation, threshold and quality gate).
//!
//! Direction "AMC → BVH": every enrolled subject of the manifest is trained on its AMC training
//! walks; the probes are the BVH of the test walks and of the never-enrolled people that have a
//! BVH. Direction "BVH → AMC": the subjects whose training walks all have a BVH are trained from
//! those BVH, the rest from AMC; the probes are the AMC of the same walks.

use super::manifest::{Corpus, Manifest};
use super::rates::Proportion;
use crate::mocap::{Motion, ReadOptions, Skeleton, read_bvh_file};
use crate::model::{SubjectModel, TrainConfig, TrainingWalk, train_subject};
use crate::recognition::{IdentifyOptions, gallery_rate_hz, identify, probe_at_rate};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// One BVH walk and the rig it carries.
#[derive(Debug, Clone)]
pub struct BvhWalk {
    /// Whose walk it is.
    pub subject: String,
    /// The rig.
    pub skeleton: Skeleton,
    /// The walk (its added T-pose frame dropped).
    pub motion: Motion,
}

/// Reads the BVH walks `index.tsv` of `dir` lists (columns `subject`, `trial`, `file`), by walk
/// name (`07_01`), keeping the walks of the given people only.
pub fn load_bvh_walks(dir: &Path, people: &[String]) -> Result<BTreeMap<String, BvhWalk>, String> {
    let index = dir.join("index.tsv");
    let text = std::fs::read_to_string(&index).map_err(|e| format!("{}: {e}", index.display()))?;
    let mut walks = BTreeMap::new();
    for (number, line) in text.lines().enumerate().skip(1) {
        let cols: Vec<&str> = line.split('\t').collect();
        let [subject, trial, file, ..] = cols[..] else {
            if line.trim().is_empty() {
                continue;
            }
            return Err(format!(
                "{}: line {}: too few columns",
                index.display(),
                number + 1
            ));
        };
        if !people.iter().any(|p| p == subject) {
            continue;
        }
        let plain = dir.join(file);
        let gzip = dir.join(format!("{file}.gz"));
        let path = if plain.exists() { plain } else { gzip };
        let capture = read_bvh_file(&path, &ReadOptions::default()).map_err(|e| e.to_string())?;
        walks.insert(
            format!("{subject}_{trial}"),
            BvhWalk {
                subject: subject.to_string(),
                skeleton: capture.skeleton,
                motion: capture.motion,
            },
        );
    }
    Ok(walks)
}

/// How one configuration fared in one direction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossFormatResult {
    /// Configuration name.
    pub name: String,
    /// `AMC → BVH` or `BVH → AMC`.
    pub direction: String,
    /// Subjects enrolled from the other format than their probes.
    pub crossed: Vec<String>,
    /// Their cross-format probes ranked first for them.
    pub rank1: Proportion,
    /// Their cross-format probes matched to them at the default threshold.
    pub genuine_accepted: Proportion,
    /// Probes of never-enrolled people answered `unknown`.
    pub impostors_unknown: Proportion,
    /// Per probe: name, truth (`None`: never enrolled), top candidate, decision.
    pub probes: Vec<CrossFormatProbe>,
}

/// One probe's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossFormatProbe {
    /// Walk name.
    pub probe: String,
    /// The enrolled subject it belongs to.
    pub truth: Option<String>,
    /// The best-ranked candidate, if any model could score it.
    pub top: Option<String>,
    /// The matched subject (`None`: unknown).
    pub matched: Option<String>,
}

/// Runs both directions for one configuration.
pub fn cross_format(
    manifest: &Manifest,
    corpus: &Corpus,
    bvh: &BTreeMap<String, BvhWalk>,
    name: &str,
    config: &TrainConfig,
) -> Result<Vec<CrossFormatResult>, String> {
    let crossed: Vec<String> = manifest
        .enrolled
        .iter()
        .filter(|s| s.walks().iter().all(|w| bvh.contains_key(w)))
        .map(|s| s.subject.clone())
        .collect();
    let impostors: Vec<String> = manifest
        .impostors
        .iter()
        .flat_map(|i| i.walks.clone())
        .filter(|w| bvh.contains_key(w) && corpus.walks.contains_key(w))
        .collect();
    let mut results = Vec::new();
    for from_bvh in [false, true] {
        let models = manifest
            .enrolled
            .par_iter()
            .map(|subject| {
                if from_bvh && crossed.contains(&subject.subject) {
                    let walks: Vec<TrainingWalk<'_>> = subject
                        .train
                        .iter()
                        .map(|w| TrainingWalk {
                            name: w,
                            skeleton: &bvh[w].skeleton,
                            motion: &bvh[w].motion,
                        })
                        .collect();
                    train_subject(&subject.subject, &walks, config)
                        .map_err(|e| format!("{}: {e}", subject.subject))
                } else {
                    corpus.train(&subject.subject, &subject.train, config)
                }
            })
            .collect::<Result<Vec<SubjectModel>, String>>()?;
        let refs: Vec<&SubjectModel> = models.iter().collect();
        let mut probes: Vec<(String, Option<String>)> = manifest
            .enrolled
            .iter()
            .filter(|s| crossed.contains(&s.subject))
            .flat_map(|s| s.test.iter().map(|w| (w.clone(), Some(s.subject.clone()))))
            .collect();
        probes.extend(impostors.iter().map(|w| (w.clone(), None)));
        let options = IdentifyOptions::default();
        let mut outcomes = Vec::with_capacity(probes.len());
        for (probe, truth) in probes {
            let (skeleton, motion) = if from_bvh {
                let walk = &corpus.walks[&probe];
                (&corpus.skeletons[&walk.subject], &walk.motion)
            } else {
                (&bvh[&probe].skeleton, &bvh[&probe].motion)
            };
            let motion =
                probe_at_rate(motion, gallery_rate_hz(&refs)).map_err(|e| e.to_string())?;
            let outcome = match identify(&refs, skeleton, &motion, &options) {
                Ok(result) => CrossFormatProbe {
                    probe,
                    truth,
                    top: result.candidates.first().map(|c| c.subject.clone()),
                    matched: result.subject,
                },
                Err(_) => CrossFormatProbe {
                    probe,
                    truth,
                    top: None,
                    matched: None,
                },
            };
            outcomes.push(outcome);
        }
        let genuine: Vec<&CrossFormatProbe> =
            outcomes.iter().filter(|p| p.truth.is_some()).collect();
        let never: Vec<&CrossFormatProbe> = outcomes.iter().filter(|p| p.truth.is_none()).collect();
        results.push(CrossFormatResult {
            name: name.to_string(),
            direction: if from_bvh {
                "BVH → AMC"
            } else {
                "AMC → BVH"
            }
            .into(),
            crossed: crossed.clone(),
            rank1: Proportion::new(
                genuine.iter().filter(|p| p.top == p.truth).count(),
                genuine.len(),
            ),
            genuine_accepted: Proportion::new(
                genuine.iter().filter(|p| p.matched == p.truth).count(),
                genuine.len(),
            ),
            impostors_unknown: Proportion::new(
                never.iter().filter(|p| p.matched.is_none()).count(),
                never.len(),
            ),
            probes: outcomes,
        });
    }
    Ok(results)
}

/// The results as a markdown table.
pub fn cross_format_markdown(results: &[CrossFormatResult]) -> String {
    let mut out = String::from(
        "| configuration | direction | rank-1 | genuine accepted | never-enrolled unknown |\n\
         |---|---|---|---|---|\n",
    );
    let cell = |p: &Proportion| format!("{}/{} ({:.0}%)", p.successes, p.trials, 100.0 * p.rate);
    for r in results {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} |\n",
            r.name,
            r.direction,
            cell(&r.rank1),
            cell(&r.genuine_accepted),
            cell(&r.impostors_unknown)
        ));
    }
    out
}
