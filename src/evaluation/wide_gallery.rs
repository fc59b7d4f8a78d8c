//! The widest gallery the shipped data allows: every person with enough walks enrolled (and 09
//! from its one mixed capture, a broad model on purpose), everyone else never enrolled, every
//! score normalisation side by side, a leave-one-subject-out open set, and Doddington's zoo
//! (per-model wolf rates, per-person lamb rates).
//!
//! Nothing a probe's person contributed reaches its scores: each model's Z-norm statistics and
//! the background model are computed, per probe, from the shipped cohort without the probe's
//! person (and without the model's own person, as at training).

use super::identification::{OpenSet, ProbeScores};
use super::manifest::{Corpus, Manifest};
use super::verification::Verification;
use crate::model::{CohortStats, SubjectModel, TrainConfig, train_from_features};
use crate::recognition::{
    Cohort, RawScore, ScoreNormalisation, cohort_scores, normalise, stats_of, ubm_ratio,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Hidden states of the evaluation's background models (as the shipped one).
const UBM_STATES: usize = 8;

/// One normalisation's results on the wide gallery, at its default threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WideResult {
    /// The normalisation.
    pub normalisation: ScoreNormalisation,
    /// Its threshold.
    pub threshold: f64,
    /// Unseen walks of enrolled people ranked first / scored.
    pub rank1: (usize, usize),
    /// Unseen walks of enrolled people matched to their person / scored.
    pub genuine_accepted: (usize, usize),
    /// Walks of never-enrolled people answered `unknown` / scored.
    pub never_enrolled_unknown: (usize, usize),
    /// Leave-one-out: walks of the left-out person answered `unknown` / scored.
    pub left_out_unknown: (usize, usize),
    /// Leave-one-out: walks of a left-out person matched to each model (false alarms).
    pub left_out_matched_to: BTreeMap<String, usize>,
    /// Verification over every model and walk: EER, FNMR at FMR 1 %, with the counts.
    pub verification: VerificationSummary,
    /// Lowest genuine and highest impostor score (the margin the threshold sits in).
    pub genuine_min: f64,
    /// Highest impostor score.
    pub impostor_max: f64,
    /// Leave-one-out open set: DIR at FAR 1 % with the counts.
    pub dir_at_far_1pct: f64,
    /// Mated and non-mated probes of the leave-one-out open set.
    pub open_set_counts: (usize, usize),
    /// Per model: impostor walks it accepts / impostor walks (the wolf rate).
    pub wolves: BTreeMap<String, (usize, usize)>,
    /// Per person: comparisons of its walks with other people's models accepted / comparisons
    /// (the lamb rate).
    pub lambs: BTreeMap<String, (usize, usize)>,
}

/// EER and FNMR at FMR 1 % with the comparisons behind them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerificationSummary {
    /// Genuine comparisons (a model and an unseen walk of its person).
    pub genuine: usize,
    /// Impostor comparisons (a model and any walk of another person).
    pub impostor: usize,
    /// Equal error rate.
    pub eer: f64,
    /// FNMR at the lowest threshold with FMR at most 1 %.
    pub fnmr_at_fmr_1pct: f64,
}

/// The wide-gallery evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WideGallery {
    /// Enrolled people and their training walks.
    pub enrolled: Vec<(String, Vec<String>)>,
    /// Never-enrolled people.
    pub never_enrolled: Vec<String>,
    /// One result per normalisation, the default first.
    pub results: Vec<WideResult>,
}

/// Reads a wide-gallery manifest: as an evaluation manifest, except that an enrolled person may
/// have no test walks (enrolled from its only capture).
pub fn read_wide_manifest(path: &std::path::Path) -> Result<Manifest, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let manifest: Manifest =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if manifest.enrolled.len() < 2 {
        return Err(format!("{}: at least two enrolled people", path.display()));
    }
    if let Some(s) = manifest.enrolled.iter().find(|s| s.train.is_empty()) {
        return Err(format!(
            "{}: {} has no training walks",
            path.display(),
            s.subject
        ));
    }
    Ok(manifest)
}

/// Scores of one probe under every model, with statistics free of the probe's person.
struct ProbeRow {
    name: String,
    person: String,
    /// Whether the walk trained its person's model.
    training: bool,
    raw: Vec<RawScore>,
    stats: Vec<Option<CohortStats>>,
}

/// Runs the wide-gallery protocol on `corpus` (loaded from `manifest`) with `cohort` as the
/// impostor cohort (the shipped one in the report).
pub fn wide_gallery(
    manifest: &Manifest,
    corpus: &Corpus,
    cohort: &Cohort,
    config: &TrainConfig,
) -> Result<WideGallery, String> {
    let enrolled: Vec<(String, Vec<String>)> = manifest
        .enrolled
        .iter()
        .map(|s| (s.subject.clone(), s.train.clone()))
        .collect();
    let models = enrolled
        .par_iter()
        .map(|(subject, names)| corpus.train(subject, names, config))
        .collect::<Result<Vec<SubjectModel>, String>>()?;
    let people: Vec<String> = corpus.skeletons.keys().cloned().collect();
    let ubms = people
        .par_iter()
        .map(|person| {
            let rest = cohort.without(&[person.as_str()]);
            let names = rest.walks.iter().map(|w| w.name.clone()).collect();
            let raw: Vec<_> = rest.walks.iter().map(|w| w.raw.clone()).collect();
            let ubm_config = TrainConfig {
                n_states: UBM_STATES,
                ..config.clone()
            };
            train_from_features("ubm", rest.layout.clone(), names, &raw, &ubm_config)
                .map(|ubm| (person.clone(), ubm))
                .map_err(|e| format!("background model without {person}: {e}"))
        })
        .collect::<Result<BTreeMap<String, SubjectModel>, String>>()?;
    let model_cohort: Vec<Vec<(&str, f64)>> = models
        .iter()
        .map(|m| cohort_scores(m, cohort).unwrap_or_default())
        .collect();
    let rows = corpus
        .walks
        .par_iter()
        .map(|(name, walk)| {
            let ubm = &ubms[&walk.subject];
            let ubm_frames = ubm
                .raw_features(&walk.motion)
                .and_then(|raw| ubm.frame_log_likelihoods(&raw))
                .map_err(|e| format!("{name}: {e}"))?;
            let mut raw = Vec::with_capacity(models.len());
            let mut stats = Vec::with_capacity(models.len());
            for (model, scores) in models.iter().zip(&model_cohort) {
                let features = model
                    .raw_features(&walk.motion)
                    .map_err(|e| e.to_string())?;
                let frames = model
                    .frame_log_likelihoods(&features)
                    .map_err(|e| format!("{name}: {e}"))?;
                let ubm = if ubm.layout == model.layout {
                    ubm_ratio(&frames, &ubm_frames, model.layout.len())
                } else {
                    None
                };
                raw.push(RawScore {
                    reference: model.normalised_score(frames),
                    ubm_ratio: ubm,
                });
                let kept: Vec<f64> = scores
                    .iter()
                    .filter(|(person, _)| *person != walk.subject)
                    .map(|(_, s)| *s)
                    .collect();
                stats.push(stats_of(&kept));
            }
            Ok(ProbeRow {
                name: name.clone(),
                person: walk.subject.clone(),
                training: enrolled.iter().any(|(_, t)| t.contains(name)),
                raw,
                stats,
            })
        })
        .collect::<Result<Vec<ProbeRow>, String>>()?;
    let subjects: Vec<String> = enrolled.iter().map(|(s, _)| s.clone()).collect();
    let results = ScoreNormalisation::ALL
        .iter()
        .map(|&n| evaluate_normalisation(n, &subjects, &rows))
        .collect();
    Ok(WideGallery {
        never_enrolled: people
            .iter()
            .filter(|p| !subjects.contains(p))
            .cloned()
            .collect(),
        enrolled,
        results,
    })
}

/// Normalised scores of one probe under the gallery members `members` (indices into subjects).
fn scores(row: &ProbeRow, members: &[usize], n: ScoreNormalisation) -> Vec<f64> {
    let raw: Vec<RawScore> = members.iter().map(|&i| row.raw[i]).collect();
    let stats: Vec<Option<&CohortStats>> = members.iter().map(|&i| row.stats[i].as_ref()).collect();
    normalise(&raw, &stats, n)
}

fn evaluate_normalisation(
    n: ScoreNormalisation,
    subjects: &[String],
    rows: &[ProbeRow],
) -> WideResult {
    let threshold = n.default_threshold();
    let everyone: Vec<usize> = (0..subjects.len()).collect();
    let top = |scores: &[f64], members: &[usize]| {
        let best =
            (0..scores.len()).max_by(|&a, &b| scores[a].total_cmp(&scores[b]).then(b.cmp(&a)));
        best.map(|b| (members[b], scores[b]))
    };
    let (mut rank1, mut accepted, mut mated) = (0, 0, 0);
    let (mut unknown, mut never) = (0, 0);
    let (mut genuine, mut impostor) = (Vec::new(), Vec::new());
    let mut wolves: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    let mut lambs: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for row in rows {
        let full = scores(row, &everyone, n);
        let own = subjects.iter().position(|s| *s == row.person);
        if let Some(own) = own {
            if !row.training {
                mated += 1;
                genuine.push(full[own]);
                if let Some((best, score)) = top(&full, &everyone) {
                    rank1 += usize::from(best == own);
                    accepted += usize::from(best == own && score >= threshold);
                }
            }
        } else {
            never += 1;
            unknown += usize::from(top(&full, &everyone).is_none_or(|(_, s)| s < threshold));
        }
        for (i, subject) in subjects.iter().enumerate() {
            if Some(i) == own {
                continue;
            }
            impostor.push(full[i]);
            let hit = usize::from(full[i] >= threshold);
            let wolf = wolves.entry(subject.clone()).or_default();
            wolf.0 += hit;
            wolf.1 += 1;
            let lamb = lambs.entry(row.person.clone()).or_default();
            lamb.0 += hit;
            lamb.1 += 1;
        }
    }
    let verification = Verification::from_scores(&genuine, &impostor);
    let genuine_min = genuine.iter().copied().fold(f64::INFINITY, f64::min);
    let impostor_max = impostor.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut left_out_unknown = (0, 0);
    let mut left_out_matched_to: BTreeMap<String, usize> = BTreeMap::new();
    let mut open_set = Vec::new();
    for (left, left_subject) in subjects.iter().enumerate() {
        let members: Vec<usize> = (0..subjects.len()).filter(|&i| i != left).collect();
        for row in rows {
            if row.training && row.person != *left_subject {
                continue;
            }
            let scored = scores(row, &members, n);
            if row.person == *left_subject {
                left_out_unknown.1 += 1;
                match top(&scored, &members) {
                    Some((best, score)) if score >= threshold => {
                        *left_out_matched_to
                            .entry(subjects[best].clone())
                            .or_default() += 1;
                    }
                    _ => left_out_unknown.0 += 1,
                }
            }
            open_set.push(ProbeScores {
                probe: format!("{} without {left_subject}", row.name),
                truth: Some(row.person.clone()),
                scores: members
                    .iter()
                    .zip(&scored)
                    .map(|(&i, &s)| (subjects[i].clone(), s))
                    .collect(),
            });
        }
    }
    let open = OpenSet::from_probes(&open_set);
    WideResult {
        normalisation: n,
        threshold,
        rank1: (rank1, mated),
        genuine_accepted: (accepted, mated),
        never_enrolled_unknown: (unknown, never),
        left_out_unknown,
        left_out_matched_to,
        verification: VerificationSummary {
            genuine: verification.genuine,
            impostor: verification.impostor,
            eer: verification.eer,
            fnmr_at_fmr_1pct: verification.fnmr_at_fmr_1pct,
        },
        genuine_min,
        impostor_max,
        dir_at_far_1pct: open.dir_at_far(0.01),
        open_set_counts: (open.mated, open.non_mated),
        wolves,
        lambs,
    }
}

/// The wide-gallery tables in Markdown: normalisations side by side, then the zoo of `zoo_of`.
pub fn wide_gallery_markdown(wide: &WideGallery, zoo_of: ScoreNormalisation) -> String {
    let pair = |(a, b): (usize, usize)| format!("{a}/{b}");
    let mut out = String::new();
    out.push_str(
        "| normalisation | threshold | rank-1 | genuine accepted | never-enrolled unknown | \
         left-out unknown | left-out matched to | EER | FNMR @ FMR 1% | DIR @ FAR 1% | \
         lowest genuine | highest impostor |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in &wide.results {
        let matched: Vec<String> = r
            .left_out_matched_to
            .iter()
            .map(|(s, c)| format!("{s}: {c}"))
            .collect();
        out.push_str(&format!(
            "| {} | {:.2} | {} | {} | {} | {} | {} | {:.1}% | {:.1}% | {:.1}% | {:.2} | {:.2} |\n",
            r.normalisation,
            r.threshold,
            pair(r.rank1),
            pair(r.genuine_accepted),
            pair(r.never_enrolled_unknown),
            pair(r.left_out_unknown),
            if matched.is_empty() {
                "none".to_string()
            } else {
                matched.join(", ")
            },
            100.0 * r.verification.eer,
            100.0 * r.verification.fnmr_at_fmr_1pct,
            100.0 * r.dir_at_far_1pct,
            r.genuine_min,
            r.impostor_max,
        ));
    }
    if let Some(r) = wide.results.iter().find(|r| r.normalisation == zoo_of) {
        out.push_str(&format!(
            "\nVerification counts: {} genuine, {} impostor comparisons; leave-one-out open set: \
             {} mated, {} non-mated probes.\n\nDoddington's zoo under {} (threshold {:.2}): \
             impostor walks each model accepts (wolf rate), and other people's models accepting \
             each person's walks (lamb rate).\n\n| model | wolf rate |\n|---|---|\n",
            r.verification.genuine,
            r.verification.impostor,
            r.open_set_counts.0,
            r.open_set_counts.1,
            r.normalisation,
            r.threshold
        ));
        for (model, (hit, total)) in &r.wolves {
            out.push_str(&format!("| {model} | {hit}/{total} |\n"));
        }
        out.push_str("\n| person | lamb rate |\n|---|---|\n");
        for (person, (hit, total)) in &r.lambs {
            out.push_str(&format!("| {person} | {hit}/{total} |\n"));
        }
    }
    out
}
