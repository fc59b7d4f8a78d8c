//! One train/test split run by one method: train a gallery, score every probe against it.

use super::identification::ProbeScores;
use super::manifest::Corpus;
use crate::features::{FeatureLayout, extract_features};
use crate::model::{SubjectModel, TrainConfig};
use crate::recognition::{ScoreNormalisation, dtw_distance, score_walk};
use nalgebra::DMatrix;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Which HMM score ranks the candidates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RankBy {
    /// Total log-likelihood per frame: the paper's maximum-likelihood rule.
    LogLikelihood,
    /// The normalised median-frame score that identification uses.
    NormalisedScore,
}

/// A recogniser under evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Method {
    /// One HMM per subject, trained with these settings.
    Hmm {
        /// Training settings.
        config: TrainConfig,
        /// Ranking rule.
        rank_by: RankBy,
    },
    /// 1-nearest-neighbour dynamic time warping on the joint angles (band as a fraction of length).
    Dtw {
        /// Sakoe–Chiba band.
        band: f64,
    },
}

/// The walks of one split: training walks per subject, and probes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Split {
    /// `(subject, training walks)` for every enrolled subject.
    pub gallery: Vec<(String, Vec<String>)>,
    /// Probe walk names.
    pub probes: Vec<String>,
}

/// Scores of every probe against every gallery subject, two ways.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplitScores {
    /// Scores used to rank (HMM: as the method's `rank_by` says; DTW: minus the distance).
    pub ranking: Vec<ProbeScores>,
    /// Scores used to decide (HMM: normalised score; DTW: minus the distance).
    pub decision: Vec<ProbeScores>,
    /// Mean training time per subject, in milliseconds.
    pub train_ms_per_subject: f64,
    /// Mean scoring time per probe against the whole gallery, in milliseconds.
    pub score_ms_per_probe: f64,
}

/// Runs one split; `tick` is called once per trained subject and once per scored probe.
pub fn run_split(
    corpus: &Corpus,
    split: &Split,
    method: &Method,
    tick: &(dyn Fn() + Sync),
) -> Result<SplitScores, String> {
    match method {
        Method::Hmm { config, rank_by } => run_hmm(corpus, split, config, *rank_by, tick),
        Method::Dtw { band } => run_dtw(corpus, split, *band, tick),
    }
}

fn run_hmm(
    corpus: &Corpus,
    split: &Split,
    config: &TrainConfig,
    rank_by: RankBy,
    tick: &(dyn Fn() + Sync),
) -> Result<SplitScores, String> {
    let started = Instant::now();
    let models = split
        .gallery
        .par_iter()
        .map(|(subject, names)| {
            let model = corpus.train(subject, names, config);
            tick();
            model
        })
        .collect::<Result<Vec<SubjectModel>, String>>()?;
    let train_ms = started.elapsed().as_secs_f64() * 1e3 / models.len().max(1) as f64;
    let refs: Vec<&SubjectModel> = models.iter().collect();
    let started = Instant::now();
    let mut ranking = Vec::with_capacity(split.probes.len());
    let mut decision = Vec::with_capacity(split.probes.len());
    for name in &split.probes {
        let walk = &corpus.walks[name];
        let skeleton = &corpus.skeletons[&walk.subject];
        let candidates = score_walk(&refs, skeleton, &walk.motion, ScoreNormalisation::Reference)
            .map_err(|e| format!("{name}: {e}"))?;
        let table = |score: fn(&crate::recognition::Candidate) -> f64| ProbeScores {
            probe: name.clone(),
            truth: Some(walk.subject.clone()),
            scores: split
                .gallery
                .iter()
                .map(|(subject, _)| {
                    let candidate = candidates.iter().find(|c| c.subject == *subject);
                    (subject.clone(), candidate.map_or(f64::NEG_INFINITY, score))
                })
                .collect(),
        };
        ranking.push(match rank_by {
            RankBy::LogLikelihood => table(|c| c.log_likelihood_per_frame),
            RankBy::NormalisedScore => table(|c| c.score),
        });
        decision.push(table(|c| c.score));
        tick();
    }
    Ok(SplitScores {
        ranking,
        decision,
        train_ms_per_subject: train_ms,
        score_ms_per_probe: started.elapsed().as_secs_f64() * 1e3
            / split.probes.len().max(1) as f64,
    })
}

fn joint_angles(corpus: &Corpus, name: &str) -> Result<DMatrix<f64>, String> {
    let walk = &corpus.walks[name];
    let layout = FeatureLayout::joint_angles(&corpus.skeletons[&walk.subject]);
    extract_features(&walk.motion, &layout).map_err(|e| format!("{name}: {e}"))
}

fn run_dtw(
    corpus: &Corpus,
    split: &Split,
    band: f64,
    tick: &(dyn Fn() + Sync),
) -> Result<SplitScores, String> {
    let mut templates = Vec::new();
    for (subject, names) in &split.gallery {
        for name in names {
            templates.push((subject.clone(), joint_angles(corpus, name)?));
        }
        tick();
    }
    let started = Instant::now();
    let probes = split
        .probes
        .par_iter()
        .map(|name| {
            let x = joint_angles(corpus, name)?;
            let scores = split
                .gallery
                .iter()
                .map(|(subject, _)| {
                    let best = templates
                        .iter()
                        .filter(|(s, _)| s == subject)
                        .map(|(_, t)| dtw_distance(&x, t, Some(band)))
                        .fold(f64::INFINITY, f64::min);
                    (subject.clone(), -best)
                })
                .collect();
            tick();
            Ok(ProbeScores {
                probe: name.clone(),
                truth: Some(corpus.walks[name].subject.clone()),
                scores,
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok(SplitScores {
        decision: probes.clone(),
        ranking: probes,
        train_ms_per_subject: 0.0,
        score_ms_per_probe: started.elapsed().as_secs_f64() * 1e3
            / split.probes.len().max(1) as f64,
    })
}
