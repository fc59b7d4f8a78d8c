//! `gaitkeeper inspect`: a summary of one motion, as text or one JSON object.

use super::input::ReadArgs;
use anyhow::Result;
use clap::Args;
use gaitkeeper::features::{FeatureLayout, extract_features};
use gaitkeeper::mocap::Kinematics;
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The subject's ASF skeleton (plain or gzip), for an AMC motion.
    #[arg(long)]
    asf: Option<PathBuf>,
    /// The motion: AMC, or BVH with its own skeleton (plain or gzip).
    motion: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    read: ReadArgs,
}

#[derive(Debug, Serialize)]
struct Summary {
    file: String,
    skeleton: Option<String>,
    frames: usize,
    first_frame: u64,
    last_frame: u64,
    frame_rate_hz: f64,
    duration_s: f64,
    angle_unit: String,
    /// Segments with values on every frame (the root and every bone with dofs).
    bones: usize,
    bone_names: Vec<String>,
    /// Values per frame, root channels included.
    channels: usize,
    /// Feature dimensions: joint-angle dofs without the root.
    dofs: usize,
    root_height_m: Range,
    root_travel_m: f64,
    warnings: Vec<String>,
}

#[derive(Debug, Serialize)]
struct Range {
    min: f64,
    mean: f64,
    max: f64,
}

/// Runs `inspect`.
pub fn run(args: &InspectArgs) -> Result<()> {
    let asf = args.read.maybe_skeleton(args.asf.as_deref())?;
    let (skeleton, motion, _) = args.read.walk(&args.motion, asf.as_ref())?;
    let layout = FeatureLayout::joint_angles(&skeleton);
    let features = extract_features(&motion, &layout)?;
    let kinematics = Kinematics::new(&skeleton, &motion.layout);
    let roots: Vec<_> = motion
        .iter_frames()
        .map(|frame| kinematics.pose(frame, motion.angle_unit).positions[0])
        .collect();
    let heights: Vec<f64> = roots.iter().map(|p| p.y).collect();
    let travel = roots
        .windows(2)
        .map(|pair| ((pair[1].x - pair[0].x).powi(2) + (pair[1].z - pair[0].z).powi(2)).sqrt())
        .sum();
    let summary = Summary {
        file: args.motion.display().to_string(),
        skeleton: skeleton.name.clone(),
        frames: motion.frames(),
        first_frame: motion.first_frame,
        last_frame: motion.last_frame(),
        frame_rate_hz: motion.frame_rate_hz,
        duration_s: motion.duration_s(),
        angle_unit: format!("{:?}", motion.angle_unit).to_lowercase(),
        bones: motion.layout.segments.len(),
        bone_names: motion
            .layout
            .segments
            .iter()
            .map(|s| s.name.clone())
            .collect(),
        channels: motion.layout.width(),
        dofs: features.ncols(),
        root_height_m: Range {
            min: heights.iter().copied().fold(f64::INFINITY, f64::min),
            mean: heights.iter().sum::<f64>() / heights.len() as f64,
            max: heights.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        },
        root_travel_m: travel,
        warnings: motion
            .warnings
            .iter()
            .map(|w| format!("line {}: {}", w.line, w.message))
            .collect(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_text(&summary);
    }
    Ok(())
}

fn print_text(s: &Summary) {
    println!("{}", s.file);
    println!(
        "  frames      {} ({}..={}) at {} Hz, {:.2} s",
        s.frames, s.first_frame, s.last_frame, s.frame_rate_hz, s.duration_s
    );
    println!(
        "  channels    {} values per frame over {} bones; {} joint-angle dofs",
        s.channels, s.bones, s.dofs
    );
    println!(
        "  root        height {:.3}..{:.3} m (mean {:.3}), travels {:.2} m",
        s.root_height_m.min, s.root_height_m.max, s.root_height_m.mean, s.root_travel_m
    );
    for warning in &s.warnings {
        println!("  warning     {warning}");
    }
}
