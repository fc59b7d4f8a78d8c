//! `gaitkeeper identify`: who is this walk? Ranks a directory of models and decides match or unknown.

use super::input::ReadArgs;
use super::score::{load_model, subject_id};
use anyhow::{Context, Result, ensure};
use clap::Args;
use gaitkeeper::model::SubjectModel;
use gaitkeeper::recognition::{
    IdentifyOptions, QualityOptions, ScoreNormalisation, calibrate, gallery_rate_hz, identify,
    probe_at_rate,
};
use std::path::{Path, PathBuf};

/// Arguments of `identify`.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// Directory of model files written by `train` (every `*.json`), one per subject.
    #[arg(long)]
    models: PathBuf,
    /// The walk's ASF skeleton (for an AMC walk; a BVH walk carries its own).
    #[arg(long)]
    asf: Option<PathBuf>,
    /// The walk (AMC or BVH, plain or gzip).
    walk: PathBuf,
    /// Candidates to list.
    #[arg(long, default_value_t = 5)]
    top: usize,
    /// Decision threshold on the normalised score (default: the normalisation's own; for the
    /// default `ubm`, nats per frame per channel the model fits better than the background).
    #[arg(long, allow_negative_numbers = true)]
    threshold: Option<f64>,
    /// Score normalisation: ubm (ratio against the shipped background model), z_norm (against
    /// the shipped impostor cohort), reference (against the model's own training fit only),
    /// t_norm (against the other models' scores), zt_norm.
    #[arg(long, default_value_t = ScoreNormalisation::default())]
    normalisation: ScoreNormalisation,
    /// Slowest root speed (m/s) that counts as walking; 0 for treadmill captures.
    #[arg(long, default_value_t = QualityOptions::default().min_speed_m_s)]
    min_speed: f64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    read: ReadArgs,
}

/// Loads every `*.json` model of a directory, with its subject id; a model written before cohort
/// statistics existed gets them computed on load.
pub fn load_gallery(dir: &Path) -> Result<Vec<SubjectModel>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}", dir.display()))?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|path| path.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    ensure!(
        !paths.is_empty(),
        "{}: no model files (*.json)",
        dir.display()
    );
    paths
        .iter()
        .map(|path| {
            let mut model = load_model(path)?;
            model.rename(&subject_id(&model, path));
            if model.cohort.is_none() {
                calibrate(&mut model);
            }
            Ok(model)
        })
        .collect()
}

/// Runs `identify`.
pub fn run(args: &IdentifyArgs) -> Result<()> {
    let gallery = load_gallery(&args.models)?;
    let asf = args.read.maybe_skeleton(args.asf.as_deref())?;
    let (skeleton, motion, _) = args.read.walk(&args.walk, asf.as_ref())?;
    let options = IdentifyOptions {
        top_k: args.top,
        threshold: args
            .threshold
            .unwrap_or(args.normalisation.default_threshold()),
        normalisation: args.normalisation,
        quality: QualityOptions {
            min_speed_m_s: args.min_speed,
            ..QualityOptions::default()
        },
    };
    let refs: Vec<&SubjectModel> = gallery.iter().collect();
    // The models count frames at their training rate: a probe of another rate is resampled.
    let motion = probe_at_rate(&motion, gallery_rate_hz(&refs))?;
    let result = identify(&refs, &skeleton, &motion, &options)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&result)?);
        return Ok(());
    }
    match &result.subject {
        Some(subject) => println!("match: {subject}"),
        None => println!("unknown ({:?})", result.reason),
    }
    for issue in &result.quality.issues {
        println!("  quality: {issue}");
    }
    println!(
        "  threshold {:.2} ({})",
        result.threshold, args.normalisation
    );
    for c in &result.candidates {
        println!(
            "  {:<16} score {:>8.2}   {:>10.2} nats/frame",
            c.subject, c.score, c.log_likelihood_per_frame
        );
    }
    Ok(())
}
