//! `gaitkeeper score`: log-likelihoods of one walk (or feature matrix) under one or more models.

use super::features_csv::read_sequences;
use super::input::ReadArgs;
use anyhow::{Context, Result};
use clap::Args;
use gaitkeeper::model::SubjectModel;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Arguments of `score`.
#[derive(Debug, Args)]
pub struct ScoreArgs {
    /// Model files written by `train`, then (without `--features`) the walk to score (AMC or BVH,
    /// plain or gzip): `score A.json B.json --asf S.asf WALK.amc`, `score A.json WALK.bvh`.
    #[arg(required = true, value_name = "MODEL.json... WALK.amc")]
    inputs: Vec<PathBuf>,
    /// The walk's ASF skeleton (for an AMC walk; a BVH walk carries its own).
    #[arg(long)]
    asf: Option<PathBuf>,
    /// A plain feature matrix instead of a walk (CSV, one frame per row, no header).
    #[arg(long)]
    features: Option<PathBuf>,
    /// Frames per sequence in `--features`.
    #[arg(long, value_delimiter = ',', requires = "features")]
    lengths: Vec<usize>,
    /// Print a JSON list.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    read: ReadArgs,
}

#[derive(Debug, Serialize)]
struct Row {
    model: String,
    subject: String,
    sequence: usize,
    frames: usize,
    log_likelihood: f64,
    log_likelihood_per_frame: f64,
}

/// Reads a model file.
pub fn load_model(path: &Path) -> Result<SubjectModel> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    SubjectModel::from_json(&text).with_context(|| format!("{}", path.display()))
}

/// A model's subject id: the one given to `train --subject`, else the file name without extension.
pub fn subject_id(model: &SubjectModel, path: &Path) -> String {
    if model.subject.is_empty() {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    } else {
        model.subject.clone()
    }
}

/// Runs `score`.
pub fn run(args: &ScoreArgs) -> Result<()> {
    let (model_paths, walk) = match (&args.features, args.inputs.split_last()) {
        (None, Some((walk, models))) if !models.is_empty() => (models, Some(walk)),
        (None, _) => anyhow::bail!("give one or more models, then the walk to score"),
        (Some(_), _) => (args.inputs.as_slice(), None),
    };
    let models = model_paths
        .iter()
        .map(|path| load_model(path))
        .collect::<Result<Vec<_>>>()?;
    let mut rows = Vec::new();
    if let Some(path) = &args.features {
        let sequences = read_sequences(path, &args.lengths)?;
        for (model, model_path) in models.iter().zip(model_paths) {
            for (index, sequence) in sequences.iter().enumerate() {
                let score = model
                    .score_features(sequence)
                    .with_context(|| format!("{}", model_path.display()))?;
                rows.push(row(model, model_path, index, score));
            }
        }
    } else {
        let walk = walk.context("give the walk to score")?;
        let skeleton = args.read.maybe_skeleton(args.asf.as_deref())?;
        let (walk_skeleton, motion, _) = args.read.walk(walk, skeleton.as_ref())?;
        for (model, model_path) in models.iter().zip(model_paths) {
            // Each model in its own layout: segment directions come from the walk's skeleton.
            let score = model
                .walk_features(&walk_skeleton, &motion)
                .and_then(|raw| model.score_features(&raw))
                .with_context(|| format!("{}", model_path.display()))?;
            rows.push(row(model, model_path, 0, score));
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        for r in &rows {
            println!(
                "{:<24} {:>14.2} nats  {:>10.3} nats/frame  ({} frames)",
                r.subject, r.log_likelihood, r.log_likelihood_per_frame, r.frames
            );
        }
    }
    Ok(())
}

fn row(
    model: &SubjectModel,
    path: &Path,
    sequence: usize,
    score: gaitkeeper::model::ModelScore,
) -> Row {
    Row {
        model: path.display().to_string(),
        subject: subject_id(model, path),
        sequence,
        frames: score.frames,
        log_likelihood: score.log_likelihood,
        log_likelihood_per_frame: score.log_likelihood_per_frame,
    }
}
