//! `gaitkeeper train`: fit one subject's gait model from walks (or a plain feature matrix).

use super::features_csv::read_sequences;
use super::input::ReadArgs;
use anyhow::{Context, Result, ensure};
use clap::Args;
use gaitkeeper::features::{FeatureKind, FeatureLayout, Scaling};
use gaitkeeper::hmm::{CovarianceKind, InitMethod, Topology};
use gaitkeeper::mocap::WalkFormat;
use gaitkeeper::model::{
    SampleReport, TrainConfig, TrainingWalk, check_enrollment, shipped_background,
    train_from_features, train_subject,
};
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `train`. Defaults are the settings evaluation found best.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// The subject's ASF skeleton (required with AMC walks; a BVH walk carries its own).
    #[arg(long, conflicts_with = "features")]
    asf: Option<PathBuf>,
    /// Training walks (AMC or BVH, plain or gzip; the format is the file name's, else sniffed).
    #[arg(required_unless_present = "features", conflicts_with = "features")]
    walks: Vec<PathBuf>,
    /// A plain feature matrix instead of walks: CSV, one frame per row, no header.
    #[arg(long)]
    features: Option<PathBuf>,
    /// Frames per sequence in `--features`, e.g. `600,600,600` (default: one sequence).
    #[arg(long, value_delimiter = ',', requires = "features")]
    lengths: Vec<usize>,
    /// Where to write the model (JSON).
    #[arg(long)]
    out: PathBuf,
    /// Subject id stored in the model (without it, the model file's name is the id).
    #[arg(long)]
    subject: Option<String>,
    /// Hidden states.
    #[arg(long, default_value_t = 4)]
    states: usize,
    /// Emission covariance: spherical, diag, full or ppca:Q.
    #[arg(long, default_value = "diag")]
    covariance: CovarianceKind,
    /// Transition topology: ergodic, left-right or cyclic.
    #[arg(long, default_value = "cyclic")]
    topology: Topology,
    /// Initialiser: paper (K-means from random frames) or default (k-means++ ordered along the cycle).
    #[arg(long, default_value = "default")]
    init: InitMethod,
    /// EM restarts; the best objective wins.
    #[arg(long, default_value_t = 3)]
    restarts: usize,
    /// Seed of every random step.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// EM iterations per restart.
    #[arg(long, default_value_t = 100)]
    max_iter: usize,
    /// Relative per-frame convergence tolerance.
    #[arg(long, default_value_t = 1e-6)]
    tol: f64,
    /// Feature scaling after centring: none, global or per-channel.
    #[arg(long, default_value = "per-channel")]
    scaling: Scaling,
    /// Reduce the normalised joint angles to this many principal components.
    #[arg(long, value_name = "K")]
    pca: Option<usize>,
    /// Weigh each joint angle by its spread over the training walks (diag or spherical only).
    #[arg(long)]
    joint_weighting: bool,
    /// Feature layout: joint-angles (the skeleton's own dof angles; scores walks of the same
    /// skeleton layout) or segments (directions of the body's segments, the same from any rig:
    /// AMC and BVH walks score against each other). Default: segments when every walk is BVH
    /// (its rig is whichever tool wrote it), else joint-angles.
    #[arg(long, conflicts_with = "features")]
    layout: Option<FeatureKind>,
    /// Keep no model of segment directions beside a joint-angle model (smaller model file; the
    /// model then scores walks of its own skeleton layout only, not BVH or other rigs).
    #[arg(long, conflicts_with = "features")]
    no_cross_rig: bool,
    /// Train on whole walks, turns, stops and other steps included (default: the steady forward
    /// walking of each walk only).
    #[arg(long)]
    whole_walks: bool,
    /// Print the fit report as JSON.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    read: ReadArgs,
}

impl TrainArgs {
    fn config(&self) -> TrainConfig {
        TrainConfig {
            n_states: self.states,
            covariance: self.covariance,
            topology: self.topology,
            init: self.init,
            restarts: self.restarts,
            seed: self.seed,
            max_iter: self.max_iter,
            tol: self.tol,
            scaling: self.scaling,
            pca_components: self.pca,
            joint_weighting: self.joint_weighting,
            steady_walking: !self.whole_walks,
            features: self.layout.unwrap_or_default(),
            cross_rig: !self.no_cross_rig,
            ..TrainConfig::default()
        }
    }
}

/// Runs `train`.
pub fn run(args: &TrainArgs) -> Result<()> {
    // Without `--subject`, the model file's name is the id (`m35.json` → `m35`).
    let subject = args.subject.clone().unwrap_or_else(|| {
        args.out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    let config = args.config();
    let model = if let Some(path) = &args.features {
        let sequences = read_sequences(path, &args.lengths)?;
        let layout = FeatureLayout::columns(sequences[0].ncols());
        let names = (0..sequences.len())
            .map(|i| format!("sequence {i}"))
            .collect();
        train_from_features(&subject, layout, names, &sequences, &config)?
    } else {
        ensure!(!args.walks.is_empty(), "give at least one walk");
        let skeleton = args.read.maybe_skeleton(args.asf.as_deref())?;
        let read = args
            .walks
            .iter()
            .map(|path| args.read.walk(path, skeleton.as_ref()))
            .collect::<Result<Vec<_>>>()?;
        let names: Vec<String> = args.walks.iter().map(|p| walk_name(p)).collect();
        let walks: Vec<TrainingWalk<'_>> = read
            .iter()
            .zip(&names)
            .map(|((skeleton, motion, _), name)| TrainingWalk {
                name,
                skeleton,
                motion,
            })
            .collect();
        let all_bvh = read.iter().all(|(_, _, format)| *format == WalkFormat::Bvh);
        let config = TrainConfig {
            features: args.layout.unwrap_or(if all_bvh {
                FeatureKind::Segments
            } else {
                FeatureKind::JointAngles
            }),
            ..config
        };
        let mut model = train_subject(&subject, &walks, &config)?;
        // A subject enrolled from BVH keeps the rig, so that their generated walks use it.
        if all_bvh {
            model.rig = Some(read[0].0.clone());
        }
        check_enrollment(&mut model, &walks, shipped_background())?;
        gaitkeeper::recognition::calibrate(&mut model);
        model.validate()?;
        model
    };
    let warnings = model
        .enrollment
        .as_ref()
        .map_or(&[][..], |e| e.warnings.as_slice());
    for warning in warnings {
        eprintln!("warning: {}", warning.message);
    }
    std::fs::write(&args.out, model.to_json())
        .with_context(|| format!("writing {}", args.out.display()))?;
    let report = &model.fit_report;
    if args.json {
        let mut value = serde_json::to_value(report)?;
        if let Some(object) = value.as_object_mut() {
            object.insert(
                "subject".into(),
                json!(super::score::subject_id(&model, &args.out)),
            );
            object.insert("model".into(), json!(args.out.display().to_string()));
            if let Some(enrollment) = &model.enrollment {
                object.insert("enrollment".into(), json!(enrollment.samples));
                if !warnings.is_empty() {
                    object.insert("warnings".into(), json!(warnings));
                }
            }
        }
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!(
            "{}: {} frames in {} sequences, {} iterations ({}), log-likelihood {:.1}, {:.0} ms -> {}",
            super::score::subject_id(&model, &args.out),
            report.n_frames,
            report.n_sequences,
            report.iterations,
            if report.converged {
                "converged"
            } else {
                "not converged"
            },
            report.best_objective,
            report.elapsed_ms,
            args.out.display()
        );
        for sample in model.enrollment.iter().flat_map(|e| &e.samples) {
            if !sample.dropped.is_empty() {
                println!("  {}", describe_sample(sample));
            }
        }
    }
    Ok(())
}

/// A walk's name from its path: `07_01.amc.gz` gives `07_01`.
pub fn walk_name(path: &std::path::Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = name.strip_suffix(".gz").unwrap_or(&name);
    name.strip_suffix(".amc")
        .or_else(|| name.strip_suffix(".AMC"))
        .unwrap_or(name)
        .to_string()
}

/// One line on what enrollment kept of a sample, frame ranges end-exclusive: `09_12: kept 518 of
/// 1918 frames (4.3 s: 0..324, 640..834); dropped 6.0 s walking backward, ...`.
fn describe_sample(sample: &SampleReport) -> String {
    let ranges: Vec<String> = sample
        .kept
        .iter()
        .map(|r| format!("{}..{}", r.start, r.end))
        .collect();
    let rate = if sample.kept_s + sample.dropped_s > 0.0 {
        sample.frames as f64 / (sample.kept_s + sample.dropped_s)
    } else {
        gaitkeeper::mocap::CMU_FRAME_RATE_HZ
    };
    format!(
        "{}: kept {} of {} frames ({:.1} s: {}); dropped {}",
        sample.name,
        sample.kept_frames(),
        sample.frames,
        sample.kept_s,
        if ranges.is_empty() {
            "none".into()
        } else {
            ranges.join(", ")
        },
        gaitkeeper::model::dropped_summary(sample, rate)
    )
}
