//! The evaluation protocols: the paper's table, our configurations, cross-validation, open set, and
//! baselines, all on the walks a manifest names.

use super::identification::{ClosedSet, Confusion, OpenSet, ProbeScores, closed_set, confusion};
use super::manifest::{Corpus, Manifest, combination, combinations};
use super::rates::{McNemar, Proportion};
use super::split::{Method, RankBy, Split, SplitScores, run_split};
use super::verification::Verification;
use crate::hmm::{CovarianceKind, InitMethod};
use crate::model::TrainConfig;
use crate::recognition::REFERENCE_THRESHOLD;
use serde::{Deserialize, Serialize};

/// A named recogniser.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Configuration {
    /// Short name used in tables.
    pub name: String,
    /// What it is.
    pub method: Method,
}

fn hmm(name: &str, config: TrainConfig) -> Configuration {
    Configuration {
        name: name.into(),
        method: Method::Hmm {
            config,
            rank_by: RankBy::NormalisedScore,
        },
    }
}

fn paper_hmm(name: &str, config: TrainConfig) -> Configuration {
    Configuration {
        name: name.into(),
        method: Method::Hmm {
            config,
            rank_by: RankBy::LogLikelihood,
        },
    }
}

/// Latent dimensions of the paper's PPCA setting (the paper does not state it).
pub const PAPER_PPCA_LATENT_DIMS: usize = 4;

/// The paper's two settings: spherical and PPCA covariance with its K-means initialiser.
pub fn paper_configurations() -> Vec<Configuration> {
    vec![
        hmm(
            "paper spherical",
            TrainConfig::paper(CovarianceKind::Spherical),
        ),
        hmm(
            "paper PPCA",
            TrainConfig::paper(CovarianceKind::Ppca {
                latent_dims: PAPER_PPCA_LATENT_DIMS,
            }),
        ),
    ]
}

/// Our default and its variations, one change at a time.
pub fn our_configurations() -> Vec<Configuration> {
    // These protocols score AMC walks of the enrolled skeleton layout only: the cross-rig model
    // kept beside a default model would never be used (the joint-angle model is fitted the same
    // without it), so it is not trained.
    let base = TrainConfig {
        cross_rig: false,
        ..TrainConfig::default()
    };
    let with = |change: &dyn Fn(&mut TrainConfig)| {
        let mut config = base.clone();
        change(&mut config);
        config
    };
    vec![
        hmm("default (diag, 4 states)", base.clone()),
        paper_hmm("default, ranked by likelihood", base.clone()),
        hmm(
            "spherical",
            with(&|c| c.covariance = CovarianceKind::Spherical),
        ),
        hmm("full", with(&|c| c.covariance = CovarianceKind::Full)),
        hmm(
            "PPCA q=4",
            with(&|c| c.covariance = CovarianceKind::Ppca { latent_dims: 4 }),
        ),
        hmm(
            "PPCA q=8",
            with(&|c| c.covariance = CovarianceKind::Ppca { latent_dims: 8 }),
        ),
        hmm("2 states", with(&|c| c.n_states = 2)),
        hmm("6 states", with(&|c| c.n_states = 6)),
        hmm("8 states", with(&|c| c.n_states = 8)),
        hmm("paper initialiser", with(&|c| c.init = InitMethod::Paper)),
        hmm(
            "global scaling",
            with(&|c| c.scaling = crate::features::Scaling::Global),
        ),
        hmm("PCA 10 components", with(&|c| c.pca_components = Some(10))),
        hmm("PCA 20 components", with(&|c| c.pca_components = Some(20))),
        hmm("joint weighting", with(&|c| c.joint_weighting = true)),
        hmm("segment directions", segment_configuration()),
    ]
}

/// Our default on the rig-independent segment layout.
pub fn segment_configuration() -> TrainConfig {
    TrainConfig {
        features: crate::features::FeatureKind::Segments,
        ..TrainConfig::default()
    }
}

/// The DTW 1-NN baseline.
pub fn dtw_baseline() -> Configuration {
    Configuration {
        name: "DTW 1-NN".into(),
        method: Method::Dtw { band: 0.1 },
    }
}

/// Results of one configuration on the main split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MainSplitResult {
    /// Configuration name.
    pub name: String,
    /// Rank-1 on the training walks (the paper's "Tester").
    pub training: Proportion,
    /// Rank-1 on the unseen walks (the paper's "Identifier").
    pub unseen: Proportion,
    /// Ranks of the unseen walks.
    pub unseen_closed_set: ClosedSet,
    /// Unseen walks accepted as their own subject at the default threshold (HMMs only).
    pub genuine_accepted: Option<Proportion>,
    /// Never-enrolled walks refused at the default threshold (HMMs only).
    pub impostors_rejected: Option<Proportion>,
    /// Per unseen probe: whether rank 1 was right (for McNemar tests).
    pub unseen_correct: Vec<bool>,
    /// Confusion of every probe at the default threshold (HMMs) or rank 1 (DTW).
    pub confusion: Confusion,
    /// Training time per subject, ms.
    pub train_ms_per_subject: f64,
    /// Scoring time per probe against the gallery, ms.
    pub score_ms_per_probe: f64,
}

/// Cross-validation of one configuration over every way to choose the training walks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossValidation {
    /// Configuration name.
    pub name: String,
    /// Splits run.
    pub splits: usize,
    /// Unseen rank-1 rate of each split.
    pub rates: Vec<f64>,
    /// Mean of `rates`.
    pub mean: f64,
    /// Standard deviation of `rates`.
    pub std: f64,
    /// Lowest split rate.
    pub min: f64,
    /// Highest split rate.
    pub max: f64,
    /// All probes of all splits pooled, with a Wilson interval.
    pub pooled: Proportion,
    /// Per probe of all splits: rank 1 right.
    pub correct: Vec<bool>,
}

/// Open-set results over leave-one-subject-out rotations plus the never-enrolled walks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpenSetResult {
    /// Configuration name.
    pub name: String,
    /// Verification from every (probe, model) pair: genuine = own model.
    pub verification: Verification,
    /// Detection and identification against false alarms.
    pub open_set: OpenSet,
    /// DIR at FAR = 0, 1%, 5%, 10%.
    pub dir_at_far: Vec<(f64, f64)>,
    /// Mated probes accepted as the right subject at the default threshold.
    pub mated_matched: Proportion,
    /// Non-mated probes answered `unknown` at the default threshold.
    pub non_mated_unknown: Proportion,
}

/// A paired comparison of two configurations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// First configuration.
    pub first: String,
    /// Second configuration.
    pub second: String,
    /// Which probes: `main split` or `cross-validation`.
    pub probes: String,
    /// The test.
    pub mcnemar: McNemar,
}

/// Everything `evaluate` measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// The manifest used.
    pub manifest: Manifest,
    /// Decision threshold applied.
    pub threshold: f64,
    /// Paper settings, then ours, then the DTW baseline on the main split.
    pub main_split: Vec<MainSplitResult>,
    /// Chance rank-1 rate.
    pub chance: f64,
    /// Cross-validation.
    pub cross_validation: Vec<CrossValidation>,
    /// Open set with our default.
    pub open_set: Option<OpenSetResult>,
    /// McNemar tests of our default against the others.
    pub comparisons: Vec<Comparison>,
    /// Rank-1 of short, low-rate and damaged probes with our default.
    #[serde(default)]
    pub probe_conditions: Option<super::probe_conditions::ProbeConditions>,
}

/// What to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct EvalOptions {
    /// Run every configuration variation (otherwise only the default, the paper's and DTW).
    pub all_configurations: bool,
    /// Most cross-validation splits (0 = skip; `usize::MAX` = all).
    pub max_splits: usize,
    /// Run the open-set rotations.
    pub open_set: bool,
    /// Run the probe-conditions protocol (windows, frame rates, frozen joints).
    pub probe_conditions: bool,
}

/// Progress callback: `(what, done, total)`.
pub type Progress<'a> = &'a (dyn Fn(&str, usize, usize) + Sync);

/// Runs the protocols the options ask for.
pub fn evaluate(
    manifest: &Manifest,
    corpus: &Corpus,
    options: &EvalOptions,
    progress: Progress<'_>,
) -> Result<Report, String> {
    let subjects = manifest.subjects();
    let mut configurations = paper_configurations();
    let ours = our_configurations();
    if options.all_configurations {
        configurations.extend(ours.iter().cloned());
    } else {
        configurations.push(ours[0].clone());
    }
    configurations.push(dtw_baseline());
    let default_name = ours[0].name.clone();

    let main = main_split(manifest);
    let mut main_split_results = Vec::new();
    for (index, configuration) in configurations.iter().enumerate() {
        progress(
            &format!("main split: {}", configuration.name),
            index,
            configurations.len(),
        );
        let scores = run_split(corpus, &main, &configuration.method, &|| {})?;
        main_split_results.push(summarise_main(manifest, configuration, &scores, &subjects));
    }

    let cv_configurations: Vec<&Configuration> = configurations.iter().collect();
    let splits = cross_validation_splits(manifest, options.max_splits);
    let mut cross_validation = Vec::new();
    for configuration in &cv_configurations {
        let mut rates = Vec::new();
        let mut correct = Vec::new();
        for (index, split) in splits.iter().enumerate() {
            progress(
                &format!("cross-validation: {}", configuration.name),
                index,
                splits.len(),
            );
            let scores = run_split(corpus, split, &configuration.method, &|| {})?;
            let right: Vec<bool> = scores.ranking.iter().map(|p| p.rank() == Some(1)).collect();
            rates.push(right.iter().filter(|&&r| r).count() as f64 / right.len().max(1) as f64);
            correct.extend(right);
        }
        if !rates.is_empty() {
            cross_validation.push(summarise_cv(&configuration.name, rates, correct));
        }
    }

    let open_set = if options.open_set {
        Some(open_set(manifest, corpus, &ours[0], progress)?)
    } else {
        None
    };
    let probe_conditions = match (&ours[0].method, options.probe_conditions) {
        (Method::Hmm { config, .. }, true) => {
            progress("probe conditions", 0, 1);
            Some(super::probe_conditions::probe_conditions(
                manifest, corpus, config,
            )?)
        }
        _ => None,
    };

    let mut comparisons = Vec::new();
    if let Some(ours) = main_split_results.iter().find(|r| r.name == default_name) {
        for other in main_split_results.iter().filter(|r| r.name != default_name) {
            comparisons.push(Comparison {
                first: ours.name.clone(),
                second: other.name.clone(),
                probes: "main split".into(),
                mcnemar: McNemar::test(&ours.unseen_correct, &other.unseen_correct),
            });
        }
    }
    if let Some(ours) = cross_validation.iter().find(|r| r.name == default_name) {
        for other in cross_validation.iter().filter(|r| r.name != default_name) {
            comparisons.push(Comparison {
                first: ours.name.clone(),
                second: other.name.clone(),
                probes: "cross-validation".into(),
                mcnemar: McNemar::test(&ours.correct, &other.correct),
            });
        }
    }
    progress("done", 1, 1);
    Ok(Report {
        manifest: manifest.clone(),
        threshold: REFERENCE_THRESHOLD,
        main_split: main_split_results,
        chance: 1.0 / subjects.len() as f64,
        cross_validation,
        open_set,
        comparisons,
        probe_conditions,
    })
}

/// The manifest's split: training walks as gallery; training, test and impostor walks as probes.
pub fn main_split(manifest: &Manifest) -> Split {
    let mut probes: Vec<String> = manifest
        .enrolled
        .iter()
        .flat_map(|s| s.train.clone())
        .collect();
    probes.extend(manifest.enrolled.iter().flat_map(|s| s.test.clone()));
    probes.extend(manifest.impostors.iter().flat_map(|i| i.walks.clone()));
    Split {
        gallery: manifest
            .enrolled
            .iter()
            .map(|s| (s.subject.clone(), s.train.clone()))
            .collect(),
        probes,
    }
}

/// Split `i` trains every subject on its `i`-th choice of `train_walks` walks and tests the rest.
pub fn cross_validation_splits(manifest: &Manifest, max_splits: usize) -> Vec<Split> {
    let count = manifest
        .enrolled
        .iter()
        .map(|s| combinations(s.walks().len(), manifest.train_walks).len())
        .max()
        .unwrap_or(0)
        .min(max_splits);
    (0..count)
        .map(|index| {
            let mut gallery = Vec::new();
            let mut probes = Vec::new();
            for subject in &manifest.enrolled {
                let walks = subject.walks();
                let chosen = combination(walks.len(), manifest.train_walks, index);
                gallery.push((
                    subject.subject.clone(),
                    chosen.iter().map(|&i| walks[i].clone()).collect(),
                ));
                probes.extend(
                    (0..walks.len())
                        .filter(|i| !chosen.contains(i))
                        .map(|i| walks[i].clone()),
                );
            }
            Split { gallery, probes }
        })
        .collect()
}

fn summarise_main(
    manifest: &Manifest,
    configuration: &Configuration,
    scores: &SplitScores,
    subjects: &[String],
) -> MainSplitResult {
    let is = |names: Vec<String>| move |p: &&ProbeScores| names.contains(&p.probe);
    let train_names: Vec<String> = manifest
        .enrolled
        .iter()
        .flat_map(|s| s.train.clone())
        .collect();
    let test_names: Vec<String> = manifest
        .enrolled
        .iter()
        .flat_map(|s| s.test.clone())
        .collect();
    let pick = |table: &[ProbeScores], names: &[String]| -> Vec<ProbeScores> {
        table.iter().filter(is(names.to_vec())).cloned().collect()
    };
    let training = pick(&scores.ranking, &train_names);
    let unseen = pick(&scores.ranking, &test_names);
    let rank1 = |probes: &[ProbeScores]| {
        Proportion::new(
            probes.iter().filter(|p| p.rank() == Some(1)).count(),
            probes.len(),
        )
    };
    let is_hmm = matches!(configuration.method, Method::Hmm { .. });
    let decided = |probe: &ProbeScores| -> Option<String> {
        let ranked = scores.ranking.iter().find(|r| r.probe == probe.probe)?;
        let (top, _) = ranked.top()?;
        let score = probe.scores.iter().find(|(s, _)| s == top)?.1;
        (score >= REFERENCE_THRESHOLD).then(|| top.to_string())
    };
    let unseen_decisions = pick(&scores.decision, &test_names);
    let impostor_names: Vec<String> = manifest
        .impostors
        .iter()
        .flat_map(|i| i.walks.clone())
        .collect();
    let impostor_decisions = pick(&scores.decision, &impostor_names);
    let genuine_accepted = is_hmm.then(|| {
        Proportion::new(
            unseen_decisions
                .iter()
                .filter(|p| decided(p) == p.truth)
                .count(),
            unseen_decisions.len(),
        )
    });
    let impostors_rejected = is_hmm.then(|| {
        Proportion::new(
            impostor_decisions
                .iter()
                .filter(|p| decided(p).is_none())
                .count(),
            impostor_decisions.len(),
        )
    });
    let confusion_table: Vec<ProbeScores> = scores
        .ranking
        .iter()
        .filter(|p| !train_names.contains(&p.probe))
        .map(|ranked| {
            let mut probe = ranked.clone();
            if is_hmm
                && let Some(decision) = scores.decision.iter().find(|d| d.probe == ranked.probe)
                && decided(decision).is_none()
            {
                probe
                    .scores
                    .iter_mut()
                    .for_each(|(_, s)| *s = f64::NEG_INFINITY);
            }
            probe
        })
        .collect();
    MainSplitResult {
        name: configuration.name.clone(),
        training: rank1(&training),
        unseen: rank1(&unseen),
        unseen_closed_set: closed_set(&unseen),
        genuine_accepted,
        impostors_rejected,
        unseen_correct: unseen.iter().map(|p| p.rank() == Some(1)).collect(),
        confusion: confusion(&confusion_table, subjects, Some(f64::MIN)),
        train_ms_per_subject: scores.train_ms_per_subject,
        score_ms_per_probe: scores.score_ms_per_probe,
    }
}

fn summarise_cv(name: &str, rates: Vec<f64>, correct: Vec<bool>) -> CrossValidation {
    let n = rates.len() as f64;
    let mean = rates.iter().sum::<f64>() / n;
    let std = (rates.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    CrossValidation {
        name: name.into(),
        splits: rates.len(),
        mean,
        std,
        min: rates.iter().copied().fold(f64::INFINITY, f64::min),
        max: rates.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        pooled: Proportion::new(correct.iter().filter(|&&c| c).count(), correct.len()),
        rates,
        correct,
    }
}

/// Leave each enrolled subject out of the gallery in turn; its walks and the never-enrolled walks
/// are non-mated probes, the other subjects' unseen walks are mated probes.
fn open_set(
    manifest: &Manifest,
    corpus: &Corpus,
    configuration: &Configuration,
    progress: Progress<'_>,
) -> Result<OpenSetResult, String> {
    let mut genuine = Vec::new();
    let mut impostor = Vec::new();
    let mut decisions: Vec<ProbeScores> = Vec::new();
    let impostor_walks: Vec<String> = manifest
        .impostors
        .iter()
        .flat_map(|i| i.walks.clone())
        .collect();
    for (index, left_out) in manifest.enrolled.iter().enumerate() {
        progress("open set", index, manifest.enrolled.len());
        let others: Vec<_> = manifest
            .enrolled
            .iter()
            .filter(|s| s.subject != left_out.subject)
            .collect();
        let mut probes: Vec<String> = others.iter().flat_map(|s| s.test.clone()).collect();
        probes.extend(left_out.walks());
        probes.extend(impostor_walks.iter().cloned());
        let split = Split {
            gallery: others
                .iter()
                .map(|s| (s.subject.clone(), s.train.clone()))
                .collect(),
            probes,
        };
        let scores = run_split(corpus, &split, &configuration.method, &|| {})?;
        for (ranked, decided) in scores.ranking.iter().zip(&scores.decision) {
            for (subject, score) in &decided.scores {
                if Some(subject) == decided.truth.as_ref() {
                    genuine.push(*score);
                } else {
                    impostor.push(*score);
                }
            }
            let mut probe = decided.clone();
            if let Some((top, _)) = ranked.top() {
                let top = top.to_string();
                probe
                    .scores
                    .iter_mut()
                    .filter(|(s, _)| *s != top)
                    .for_each(|(_, v)| *v = f64::NEG_INFINITY);
            }
            decisions.push(probe);
        }
    }
    let open = OpenSet::from_probes(&decisions);
    let mated: Vec<&ProbeScores> = decisions.iter().filter(|p| p.is_mated()).collect();
    let non_mated: Vec<&ProbeScores> = decisions.iter().filter(|p| !p.is_mated()).collect();
    let accepted = |p: &ProbeScores| p.top().is_some_and(|(_, s)| s >= REFERENCE_THRESHOLD);
    Ok(OpenSetResult {
        name: configuration.name.clone(),
        verification: Verification::from_scores(&genuine, &impostor),
        dir_at_far: [0.0, 0.01, 0.05, 0.1]
            .iter()
            .map(|&f| (f, open.dir_at_far(f)))
            .collect(),
        open_set: open,
        mated_matched: Proportion::new(
            mated
                .iter()
                .filter(|p| p.rank() == Some(1) && accepted(p))
                .count(),
            mated.len(),
        ),
        non_mated_unknown: Proportion::new(
            non_mated.iter().filter(|p| !accepted(p)).count(),
            non_mated.len(),
        ),
    })
}
