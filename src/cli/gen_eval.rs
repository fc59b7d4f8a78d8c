//! `gaitkeeper gen-eval`: real walks vs the paper's generator vs ours, per subject, on every
//! generation metric, with identity preservation by two recognisers; Markdown, JSON and SVG out.

use super::gen_eval_viewer;
use anyhow::{Context, Result};
use clap::Args;
use gaitkeeper::features::extract_features;
use gaitkeeper::generation::metrics::{
    Reference, ViewerComparison, WalkFrames, WalkMetrics, evaluate, nearest_neighbour_accuracy,
    position_windows, walk_poses,
};
use gaitkeeper::generation::{
    FigureRow, GaitStyle, GenerateOptions, GenerationInput, Legs, Method, generate,
    stick_figures_svg,
};
use gaitkeeper::mocap::{
    Kinematics, Motion, MotionLayout, ReadOptions, Skeleton, read_amc_file, read_asf_file,
};
use gaitkeeper::model::{SubjectModel, TrainConfig, TrainingWalk, train_subject};
use gaitkeeper::recognition::dtw_distance;
use nalgebra::{DMatrix, Vector3};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `gen-eval`.
#[derive(Debug, Args)]
pub struct GenEvalArgs {
    /// The CMU data directory (with `index.tsv` and `subjects/`).
    #[arg(long, default_value = "data/cmu")]
    data: PathBuf,
    /// Subjects to evaluate.
    #[arg(long, value_delimiter = ',', default_value = "07,16,35,39")]
    subjects: Vec<String>,
    /// Training walks per subject (the first ones in the index).
    #[arg(long, default_value_t = 3)]
    train: usize,
    /// Cycles per generated walk.
    #[arg(long, default_value_t = 4)]
    cycles: usize,
    /// Seeds of our generator (one walk each).
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// Scale of our generator's per-cycle variety.
    #[arg(long, default_value_t = 1.0)]
    variety: f64,
    /// Switch off our generator's footskate cleanup (ablation).
    #[arg(long)]
    no_cleanup: bool,
    /// Generate without the capture's frame-to-frame jitter (`generate --smooth`).
    #[arg(long)]
    smooth: bool,
    /// Skip the identity measures (HMM and DTW), which take most of the time.
    #[arg(long)]
    skip_identity: bool,
    /// Output directory for report.md, report.json and one SVG per subject.
    #[arg(long)]
    out: PathBuf,
}

struct Subject {
    id: String,
    skeleton: Skeleton,
    walks: Vec<(String, Motion)>,
    model: SubjectModel,
    style: GaitStyle,
}

/// Key figures of one row (real, paper or ours), averaged over its walks.
#[derive(Debug, Clone, Default, Serialize)]
struct Row {
    walks: usize,
    skate_fraction: f64,
    slide_cm_per_m: f64,
    support_share: f64,
    double_support_share: f64,
    alternation: f64,
    penetration_mean_cm: f64,
    floating_mean_cm: f64,
    floating_share: f64,
    asf_violation_share: f64,
    asf_max_excess_deg: f64,
    real_range_violation_share: f64,
    real_range_max_excess_deg: f64,
    log10_mean_squared_jerk: f64,
    jerk_spike_ratio: f64,
    seam_pose_ratio: Option<f64>,
    seam_velocity_ratio: Option<f64>,
    heading_change_per_loop_deg: Option<f64>,
    mean_abs_gait_z: Option<f64>,
    gait_z: Option<[f64; 7]>,
    frechet: Option<f64>,
    diversity_deg: f64,
    hmm_identity: Option<f64>,
    dtw_identity: Option<f64>,
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n > 0 { s / n as f64 } else { f64::NAN }
}

fn mean_opt(values: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let v: Vec<f64> = values.flatten().collect();
    (!v.is_empty()).then(|| mean(v.into_iter()))
}

fn row(metrics: &[WalkMetrics]) -> Row {
    let m = metrics;
    let gait_z = {
        let zs: Vec<[f64; 7]> = m.iter().filter_map(|w| w.parameter_z).collect();
        (!zs.is_empty()).then(|| std::array::from_fn(|k| mean(zs.iter().map(|z| z[k]))))
    };
    Row {
        walks: m.len(),
        skate_fraction: mean(m.iter().map(|w| w.contact.skate_fraction)),
        slide_cm_per_m: mean(m.iter().map(|w| w.contact.slide_cm_per_m)),
        support_share: mean(m.iter().map(|w| w.contact.support_share)),
        double_support_share: mean(m.iter().map(|w| w.contact.double_support_share)),
        alternation: mean(m.iter().map(|w| w.contact.alternation)),
        penetration_mean_cm: 100.0 * mean(m.iter().map(|w| w.contact.penetration_mean_m)),
        floating_mean_cm: 100.0 * mean(m.iter().map(|w| w.contact.floating_mean_m)),
        floating_share: mean(m.iter().map(|w| w.contact.floating_share)),
        asf_violation_share: mean(m.iter().map(|w| w.limits.asf.share)),
        asf_max_excess_deg: m
            .iter()
            .map(|w| w.limits.asf.max_excess_deg)
            .fold(0.0, f64::max),
        real_range_violation_share: mean(m.iter().map(|w| w.limits.real_range.share)),
        real_range_max_excess_deg: m
            .iter()
            .map(|w| w.limits.real_range.max_excess_deg)
            .fold(0.0, f64::max),
        log10_mean_squared_jerk: mean(
            m.iter()
                .map(|w| w.jerk.mean_squared_deg2_s6.max(1e-12).log10()),
        ),
        jerk_spike_ratio: mean(m.iter().map(|w| w.jerk.spike_ratio)),
        seam_pose_ratio: mean_opt(m.iter().map(|w| w.seam.as_ref().map(|s| s.pose_jump_ratio))),
        seam_velocity_ratio: mean_opt(
            m.iter()
                .map(|w| w.seam.as_ref().map(|s| s.velocity_jump_ratio)),
        ),
        heading_change_per_loop_deg: mean_opt(
            m.iter()
                .map(|w| w.seam.as_ref().map(|s| s.heading_change_deg)),
        ),
        mean_abs_gait_z: gait_z.map(|z: [f64; 7]| mean(z.iter().map(|v| v.abs()))),
        gait_z,
        frechet: mean_opt(m.iter().map(|w| w.frechet)),
        diversity_deg: mean(m.iter().map(|w| w.diversity_deg)),
        hmm_identity: None,
        dtw_identity: None,
    }
}

fn trials(data: &std::path::Path, subject: &str) -> Result<Vec<String>> {
    let text = std::fs::read_to_string(data.join("index.tsv")).context("reading index.tsv")?;
    let mut out: Vec<String> = text
        .lines()
        .skip(1)
        .filter_map(|line| {
            let cols: Vec<&str> = line.split('\t').collect();
            (cols.len() > 1 && cols[0] == subject).then(|| cols[1].to_string())
        })
        .collect();
    out.sort();
    Ok(out)
}

fn load(args: &GenEvalArgs, id: &str) -> Result<Subject> {
    let dir = args.data.join("subjects").join(id);
    let options = ReadOptions::default();
    let skeleton = read_asf_file(&dir.join(format!("{id}.asf")), &options)?;
    let mut walks = Vec::new();
    for trial in trials(&args.data, id)? {
        let path = dir.join(format!("{id}_{trial}.amc.gz"));
        walks.push((
            format!("{id}_{trial}"),
            read_amc_file(&path, &skeleton, &options)?,
        ));
    }
    anyhow::ensure!(
        walks.len() > args.train,
        "subject {id} has only {} walks",
        walks.len()
    );
    let training: Vec<TrainingWalk<'_>> = walks[..args.train]
        .iter()
        .map(|(name, motion)| TrainingWalk {
            name,
            skeleton: &skeleton,
            motion,
        })
        .collect();
    // Exactly what `train` gives users: the model and the style it carries.
    let model = train_subject(id, &training, &TrainConfig::default())?;
    let style = model.style.clone().ok_or_else(|| {
        anyhow::anyhow!(
            "subject {id}: the trained model has no generation style ({})",
            model.style_error.as_deref().unwrap_or("no reason given")
        )
    })?;
    Ok(Subject {
        id: id.to_string(),
        skeleton,
        walks,
        model,
        style,
    })
}

fn to_motion(skeleton: &Skeleton, frames: &WalkFrames) -> Result<Motion> {
    let layout = MotionLayout::for_skeleton(skeleton);
    let values: Vec<f64> = frames.frames.iter().flatten().copied().collect();
    Motion::from_values(layout, gaitkeeper::mocap::AngleUnit::Degrees, 1, values)
        .context("frames do not fit the layout")
}

/// Runs `gen-eval`.
pub fn run(args: &GenEvalArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let subjects = args
        .subjects
        .iter()
        .map(|id| load(args, id))
        .collect::<Result<Vec<_>>>()?;
    // DTW gallery: every real walk of every subject, joint angles.
    let gallery: Vec<(usize, DMatrix<f64>)> = subjects
        .iter()
        .enumerate()
        .flat_map(|(i, s)| s.walks.iter().map(move |(_, m)| (i, m)))
        .map(|(i, m)| Ok((i, extract_features(m, &subjects[i].model.layout)?)))
        .collect::<Result<_>>()?;
    let mut report = Vec::new();
    let mut acceptance = Vec::new();
    let mut markdown = String::from("# Generation evaluation\n\n");
    let _ = writeln!(
        markdown,
        "Per subject: model trained with `gaitkeeper::model::train_subject` (the defaults of `train`, so the HMM and the generation style are exactly what `train` + `generate` give) on the first {} walks; the reference \
         (ground, joint ranges, cycles, PCA) is built from all of the subject's real walks, each levelled first. Real = every \
         real walk; paper = the paper's generator, {} cycles; ours = the default generator, {} cycles, \
         seeds 0..{}. Identity = share of generated walks that the recogniser assigns to the right subject \
         (HMM: highest per-frame log-likelihood over the {} subject models; DTW: 1-NN over all real walks).\n",
        args.train,
        args.cycles,
        args.cycles,
        args.seeds,
        subjects.len()
    );
    for (index, subject) in subjects.iter().enumerate() {
        let real: Vec<WalkFrames> = subject
            .walks
            .iter()
            .map(|(_, m)| WalkFrames::from_motion(&subject.skeleton, m))
            .collect();
        let reference = Reference::from_real(&subject.skeleton, &real)?;
        let real_metrics = real
            .iter()
            .map(|w| evaluate(&reference, &subject.skeleton, w, false))
            .collect::<Result<Vec<_>, _>>()?;
        let input = GenerationInput {
            hmm: &subject.model.hmm,
            normalisation: &subject.model.normalisation,
            layout: &subject.model.layout,
            style: &subject.style,
            skeleton: &subject.skeleton,
        };
        let mut generated = Vec::new();
        let paper = generate(input, &GenerateOptions::new(args.cycles, 0, Method::Paper))?;
        let rate = paper.frame_rate_hz;
        generated.push((
            Method::Paper,
            WalkFrames {
                frames: paper.collect(),
                frame_rate_hz: rate,
                level_floor: false,
            },
        ));
        for seed in 0..args.seeds {
            let options = GenerateOptions {
                variety: args.variety,
                footskate_cleanup: !args.no_cleanup,
                smooth: args.smooth,
                ..GenerateOptions::new(args.cycles, seed, Method::Default)
            };
            let walk = generate(input, &options)?;
            let rate = walk.frame_rate_hz;
            generated.push((
                Method::Default,
                WalkFrames {
                    frames: walk.collect(),
                    frame_rate_hz: rate,
                    level_floor: false,
                },
            ));
        }
        let mut rows = vec![("real", row(&real_metrics))];
        let mut ours_metrics = Vec::new();
        for method in [Method::Paper, Method::Default] {
            let walks: Vec<&WalkFrames> = generated
                .iter()
                .filter(|(m, _)| *m == method)
                .map(|(_, w)| w)
                .collect();
            let metrics = walks
                .iter()
                .map(|w| evaluate(&reference, &subject.skeleton, w, true))
                .collect::<Result<Vec<_>, _>>()?;
            let mut r = row(&metrics);
            if method == Method::Default {
                ours_metrics.clone_from(&metrics);
            }
            let mut hmm_hits = 0;
            let mut dtw_hits = 0;
            for w in walks.iter().filter(|_| !args.skip_identity) {
                let motion = to_motion(&subject.skeleton, w)?;
                let x = extract_features(&motion, &subject.model.layout)?;
                let scores: Vec<f64> = subjects
                    .iter()
                    .map(|s| {
                        s.model
                            .score_features(&x)
                            .map(|m| m.log_likelihood_per_frame)
                            .unwrap_or(f64::NEG_INFINITY)
                    })
                    .collect();
                let best = (0..scores.len()).max_by(|&a, &b| scores[a].total_cmp(&scores[b]));
                hmm_hits += usize::from(best == Some(index));
                let nearest = gallery
                    .iter()
                    .map(|(owner, g)| (*owner, dtw_distance(&x, g, None)))
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                dtw_hits += usize::from(nearest.map(|n| n.0) == Some(index));
            }
            if !args.skip_identity {
                r.hmm_identity = Some(hmm_hits as f64 / walks.len() as f64);
                r.dtw_identity = Some(dtw_hits as f64 / walks.len() as f64);
            }
            rows.push((
                if method == Method::Paper {
                    "paper"
                } else {
                    "ours"
                },
                r,
            ));
        }
        write_subject_markdown(&mut markdown, subject, &reference, &rows);
        let kinematics = Kinematics::new(
            &subject.skeleton,
            &MotionLayout::for_skeleton(&subject.skeleton),
        );
        let legs = Legs::find(&subject.skeleton)?;
        let windows = |walks: &mut dyn Iterator<Item = &WalkFrames>| -> Vec<Vec<Vec<f64>>> {
            walks
                .map(|w| position_windows(&walk_poses(&kinematics, &legs, w), w.frame_rate_hz))
                .collect()
        };
        let ours: Vec<&WalkFrames> = generated
            .iter()
            .filter(|(m, _)| *m == Method::Default)
            .map(|(_, w)| w)
            .collect();
        let two_sample = nearest_neighbour_accuracy(
            &windows(&mut real.iter()),
            &windows(&mut ours.iter().copied()),
        );
        let viewer =
            ViewerComparison::new(&subject.skeleton, &real_metrics, &ours_metrics, two_sample);
        gen_eval_viewer::write_markdown(&mut markdown, &subject.id, &viewer);
        acceptance.push(gen_eval_viewer::acceptance_row(&subject.id, &viewer));
        let svg = picture(subject, &reference, &generated)?;
        std::fs::write(args.out.join(format!("subject_{}.svg", subject.id)), svg)?;
        if let (Some(real_walk), Some(our_walk)) = (real.last(), ours.first()) {
            std::fs::write(
                args.out.join(format!("speed_{}.svg", subject.id)),
                gen_eval_viewer::speed_profiles_svg(
                    &subject.skeleton,
                    &subject.id,
                    real_walk,
                    our_walk,
                    3.0,
                ),
            )?;
        }
        report.push(serde_json::json!({
            "subject": subject.id,
            "training_walks": subject.walks[..args.train].iter().map(|(n, _)| n.clone()).collect::<Vec<_>>(),
            "real_walks": subject.walks.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>(),
            "reference": {
                "ground_m": reference.ground_m,
                "median_step_deg": reference.median_step_deg,
                "cycles": reference.cycles,
                "split_half_frechet": reference.split_half_frechet,
                "diversity_deg": reference.diversity_deg,
                "parameters": reference.parameters,
            },
            "viewer": viewer,
            "acceptance": viewer.checks(),
            "rows": rows.iter().map(|(name, r)| (name.to_string(), serde_json::to_value(r).unwrap_or_default())).collect::<serde_json::Map<_, _>>(),
        }));
        eprintln!("gen-eval: subject {} done", subject.id);
    }
    let _ = writeln!(
        markdown,
        "## Acceptance (ours, seeds 0..{}; ✗ = bound not met)\n\n{}\n{}\n",
        args.seeds,
        gen_eval_viewer::ACCEPTANCE_HEADER,
        acceptance.join("\n")
    );
    std::fs::write(args.out.join("report.md"), &markdown)?;
    std::fs::write(
        args.out.join("report.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    print!("{markdown}");
    Ok(())
}

fn fmt(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "–".into()
    }
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |v| fmt(v, digits))
}

type RowFormat = Box<dyn Fn(&Row) -> String>;

fn write_subject_markdown(
    md: &mut String,
    subject: &Subject,
    reference: &Reference,
    rows: &[(&str, Row)],
) {
    let _ = writeln!(
        md,
        "## Subject {}\n\nReference: ground {:.3} m, floors levelled (rise per walk {} cm/m), median \
         frame-to-frame change {:.2}°, {} real cycles, split-half Fréchet {}, real diversity {:.2}°. \
         Trained on {}.\n",
        subject.id,
        reference.ground_m,
        reference
            .floor_rise
            .iter()
            .map(|r| format!("{:.1}", 100.0 * r))
            .collect::<Vec<_>>()
            .join(", "),
        reference.median_step_deg,
        reference.cycles,
        fmt_opt(reference.split_half_frechet, 1),
        reference.diversity_deg,
        subject.model.training.walks.join(", ")
    );
    let lines: Vec<(&str, RowFormat)> = vec![
        ("walks", Box::new(|r: &Row| r.walks.to_string())),
        (
            "foot-skate fraction",
            Box::new(|r: &Row| fmt(r.skate_fraction, 3)),
        ),
        (
            "slide during contact (cm/m)",
            Box::new(|r: &Row| fmt(r.slide_cm_per_m, 2)),
        ),
        (
            "frames with a foot down",
            Box::new(|r: &Row| fmt(r.support_share, 3)),
        ),
        (
            "double support share",
            Box::new(|r: &Row| fmt(r.double_support_share, 3)),
        ),
        (
            "left/right alternation",
            Box::new(|r: &Row| fmt(r.alternation, 2)),
        ),
        (
            "penetration mean (cm)",
            Box::new(|r: &Row| fmt(r.penetration_mean_cm, 2)),
        ),
        (
            "floating mean (cm)",
            Box::new(|r: &Row| fmt(r.floating_mean_cm, 2)),
        ),
        (
            "frames floating",
            Box::new(|r: &Row| fmt(r.floating_share, 3)),
        ),
        (
            "ASF limit violations (share / max °)",
            Box::new(|r: &Row| {
                format!(
                    "{} / {}",
                    fmt(r.asf_violation_share, 4),
                    fmt(r.asf_max_excess_deg, 1)
                )
            }),
        ),
        (
            "outside real range (share / max °)",
            Box::new(|r: &Row| {
                format!(
                    "{} / {}",
                    fmt(r.real_range_violation_share, 4),
                    fmt(r.real_range_max_excess_deg, 1)
                )
            }),
        ),
        (
            "log10 mean squared jerk",
            Box::new(|r: &Row| fmt(r.log10_mean_squared_jerk, 2)),
        ),
        (
            "jerk spike ratio (p99/median)",
            Box::new(|r: &Row| fmt(r.jerk_spike_ratio, 1)),
        ),
        (
            "loop seam pose / velocity (x median step)",
            Box::new(|r: &Row| {
                format!(
                    "{} / {}",
                    fmt_opt(r.seam_pose_ratio, 2),
                    fmt_opt(r.seam_velocity_ratio, 2)
                )
            }),
        ),
        (
            "heading change per loop (°)",
            Box::new(|r: &Row| fmt_opt(r.heading_change_per_loop_deg, 1)),
        ),
        (
            "gait z: duration, cadence, stride, speed, hip, knee, ankle",
            Box::new(|r: &Row| {
                r.gait_z.map_or("–".into(), |z| {
                    z.iter().map(|v| fmt(*v, 1)).collect::<Vec<_>>().join(", ")
                })
            }),
        ),
        (
            "mean abs gait z",
            Box::new(|r: &Row| fmt_opt(r.mean_abs_gait_z, 2)),
        ),
        (
            "Fréchet to real cycles (PCA)",
            Box::new(|r: &Row| fmt_opt(r.frechet, 1)),
        ),
        (
            "diversity of cycles (°)",
            Box::new(|r: &Row| fmt(r.diversity_deg, 2)),
        ),
        (
            "identity kept: HMM / DTW",
            Box::new(|r: &Row| {
                format!(
                    "{} / {}",
                    fmt_opt(r.hmm_identity, 2),
                    fmt_opt(r.dtw_identity, 2)
                )
            }),
        ),
    ];
    let _ = writeln!(
        md,
        "| metric | {} |",
        rows.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(" | ")
    );
    let _ = writeln!(md, "|---|{}", "---|".repeat(rows.len()));
    for (name, f) in &lines {
        let _ = writeln!(
            md,
            "| {name} | {} |",
            rows.iter()
                .map(|(_, r)| f(r))
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
    md.push('\n');
    let (real, ours) = (&rows[0].1, &rows[rows.len() - 1].1);
    let aims = [
        (
            "skating ≤ 1.5x real",
            ours.skate_fraction <= 1.5 * real.skate_fraction.max(1e-9),
        ),
        (
            "slide ≤ 1.5x real",
            ours.slide_cm_per_m <= 1.5 * real.slide_cm_per_m.max(1e-9),
        ),
        (
            "seam ≤ 2x median step",
            ours.seam_pose_ratio.is_some_and(|s| s <= 2.0)
                && ours.seam_velocity_ratio.is_some_and(|s| s <= 2.0),
        ),
        (
            "identity kept by both",
            ours.hmm_identity == Some(1.0) && ours.dtw_identity == Some(1.0),
        ),
        (
            "limit violations ≤ real",
            ours.asf_violation_share <= real.asf_violation_share + 1e-12
                && ours.real_range_violation_share <= real.real_range_violation_share + 1e-12,
        ),
    ];
    let _ = writeln!(
        md,
        "Aims for ours: {}\n\n![subject {}](subject_{}.svg)\n",
        aims.iter()
            .map(|(n, ok)| format!("{n}: {}", if *ok { "met" } else { "**not met**" }))
            .collect::<Vec<_>>()
            .join("; "),
        subject.id,
        subject.id
    );
}

fn picture(
    subject: &Subject,
    reference: &Reference,
    generated: &[(Method, WalkFrames)],
) -> Result<String> {
    let layout = MotionLayout::for_skeleton(&subject.skeleton);
    let kinematics = Kinematics::new(&subject.skeleton, &layout);
    let phases = 6;
    let sample = |frames: &[Vec<f64>], start: usize, length: usize| -> Vec<Vec<Vector3<f64>>> {
        (0..phases)
            .filter_map(|k| frames.get(start + k * length / phases))
            .map(|f| {
                kinematics
                    .pose(f, gaitkeeper::mocap::AngleUnit::Degrees)
                    .positions
            })
            .collect()
    };
    let cycle = subject.style.median_cycle_frames().max(phases);
    let real =
        WalkFrames::from_motion(&subject.skeleton, &subject.walks[subject.walks.len() - 1].1);
    let mut rows = vec![FigureRow {
        label: "real".into(),
        poses: sample(&real.frames, 0, cycle),
    }];
    for (label, method) in [("paper", Method::Paper), ("ours", Method::Default)] {
        if let Some((_, w)) = generated.iter().find(|(m, _)| *m == method) {
            rows.push(FigureRow {
                label: label.into(),
                poses: sample(&w.frames, 0, cycle),
            });
        }
    }
    let first = kinematics
        .pose(&real.frames[0], gaitkeeper::mocap::AngleUnit::Degrees)
        .positions[0];
    let last = kinematics
        .pose(
            &real.frames[real.frames.len() - 1],
            gaitkeeper::mocap::AngleUnit::Degrees,
        )
        .positions[0];
    let mut forward = last - first;
    forward.y = 0.0;
    let forward = if forward.norm() > 1e-6 {
        forward.normalize()
    } else {
        Vector3::z()
    };
    let _ = reference;
    // Each row faces its own direction of travel only approximately; the real walk's is used.
    Ok(stick_figures_svg(
        &rows,
        &kinematics.parents(),
        forward,
        &format!(
            "Subject {}: one cycle at {} phases (side view)",
            subject.id, phases
        ),
    ))
}
