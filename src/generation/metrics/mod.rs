//! Generation metrics (see `shared/docs/evaluation.md`): a walk is compared with the same subject's
//! real walks through a [`Reference`] built from the real walks only (ground height, joint ranges,
//! frame-to-frame change, gait cycles, the PCA of phase-normalised cycles).

mod contact;
mod cycles;
mod distribution;
mod limits;
mod motion;
mod smoothness;
mod two_sample;
mod viewer;

pub use contact::{
    CONTACT_HEIGHT_M, ContactMetrics, Contacts, SKATE_SPEED_M_S, contact_metrics, contacts,
    horizontal_speed,
};
pub use cycles::{
    GaitParameters, PHASE_SAMPLES, RomChannels, cycle_ranges, parameters, phase_features,
};
pub use distribution::{Pca, diversity, frechet_distance};
pub use limits::{LimitMetrics, Violations, asf_limits, quantile, violations};
pub use motion::{
    AngularSpeed, JointSpeed, MotionMetrics, ROM_SMOOTHING_S, RootSpeed, WATCHED_JOINTS,
    joint_speed, motion_metrics, rom_spread, watched_joints,
};
pub use smoothness::{JerkMetrics, SeamMetrics, jerk, median_step, seam};
pub use two_sample::{
    POSE_SPACING_S, WINDOW_POSES, WINDOW_STRIDE_S, nearest_neighbour_accuracy, position_windows,
};
pub use viewer::{
    Check, Paired, ROM_BOUND_SD, RomOutlier, SKATE_BOUND, SPEED_BOUND, Spread, TWO_SAMPLE_AIM,
    ViewerComparison,
};

use super::body::{Legs, channel};
use super::error::GenerationError;
use super::floor::FloorTilt;
use crate::mocap::{AngleUnit, Dof, Kinematics, Motion, MotionLayout, Pose, Segment, Skeleton};
use nalgebra::{DVector, Vector3};
use serde::{Deserialize, Serialize};

/// Shortest cycle counted, in frames (shorter ones are contact flicker).
const MIN_CYCLE_FRAMES: usize = 40;
/// Shortest contact run that starts a cycle, in seconds (a swing foot skimming the ground is shorter).
const MIN_STANCE_S: f64 = 0.25;
/// Principal components of the cycle features.
const PCA_COMPONENTS: usize = 5;

/// A walk as frames in its skeleton's canonical layout ([`MotionLayout::for_skeleton`]), degrees.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkFrames {
    /// Frame rows.
    pub frames: Vec<Vec<f64>>,
    /// Frames per second.
    pub frame_rate_hz: f64,
    /// Whether the floor is fitted from the feet and levelled before measuring ([`FloorTilt`]):
    /// captures are, generated walks stand on the flat ground they were generated for.
    pub level_floor: bool,
}

impl WalkFrames {
    /// Re-lays a captured motion's frames into the canonical layout, rotations in degrees; its
    /// floor is levelled when measured.
    pub fn from_motion(skeleton: &Skeleton, motion: &Motion) -> WalkFrames {
        let target = MotionLayout::for_skeleton(skeleton);
        let mut map = Vec::with_capacity(target.width());
        for segment in &target.segments {
            for &dof in &segment.dofs {
                map.push((
                    motion.layout.channel(segment.segment, dof),
                    dof.is_rotation(),
                ));
            }
        }
        let frames = motion
            .iter_frames()
            .map(|frame| {
                map.iter()
                    .map(|(source, rotation)| {
                        let v = source.and_then(|i| frame.get(i).copied()).unwrap_or(0.0);
                        match (motion.angle_unit, rotation) {
                            (AngleUnit::Radians, true) => v.to_degrees(),
                            _ => v,
                        }
                    })
                    .collect()
            })
            .collect();
        WalkFrames {
            frames,
            frame_rate_hz: motion.frame_rate_hz,
            level_floor: true,
        }
    }
}

/// The channels of every bone rotation dof (the 56 joint angles for CMU), canonical layout.
pub fn angle_channels(skeleton: &Skeleton) -> Vec<usize> {
    let layout = MotionLayout::for_skeleton(skeleton);
    layout
        .segments
        .iter()
        .filter(|s| s.segment != Segment::Root)
        .flat_map(|s| {
            s.dofs
                .iter()
                .enumerate()
                .filter(|(_, d)| d.is_rotation())
                .map(move |(k, _)| s.offset + k)
        })
        .collect()
}

/// Mean and standard deviation of each gait parameter over real cycles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterStats {
    /// Means in [`GaitParameters::NAMES`] order.
    pub mean: [f64; 7],
    /// Standard deviations (never below a small floor).
    pub sd: [f64; 7],
}

/// What generated walks are compared against, built from one subject's real walks only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// Ground height: 5th percentile of toe-tip height over the real walks, levelled (m).
    pub ground_m: f64,
    /// Rise of each real walk's floor that was levelled away (m per m of travel; [`FloorTilt`]).
    #[serde(default)]
    pub floor_rise: Vec<f64>,
    /// `(channel, p0.5, p99.5)` of every joint angle over the real walks (degrees).
    pub real_range: Vec<(usize, f64, f64)>,
    /// Median frame-to-frame change of the joint angles in the real walks (degrees).
    pub median_step_deg: f64,
    /// Gait parameter statistics of the real cycles.
    pub parameters: ParameterStats,
    /// Real cycles found.
    pub cycles: usize,
    /// PCA of the real cycles' phase-normalised features.
    pub pca: Option<Pca>,
    /// Projected real cycles.
    pub projected: Vec<DVector<f64>>,
    /// Fréchet distance between two halves of the real walks (even vs odd walks).
    pub split_half_frechet: Option<f64>,
    /// Diversity of the real cycles (degrees).
    pub diversity_deg: f64,
}

/// Every metric of one walk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WalkMetrics {
    /// Frames.
    pub frames: usize,
    /// Foot contact measures.
    pub contact: ContactMetrics,
    /// Joint-limit violations.
    pub limits: LimitMetrics,
    /// Smoothness.
    pub jerk: JerkMetrics,
    /// The wrap of a looping clip (absent for clips that do not loop).
    pub seam: Option<SeamMetrics>,
    /// Cycles found between left contacts.
    pub cycles: usize,
    /// Mean gait parameters of those cycles.
    pub parameters: Option<GaitParameters>,
    /// Their z-scores against the real cycles, in [`GaitParameters::NAMES`] order.
    pub parameter_z: Option<[f64; 7]>,
    /// Fréchet distance of this walk's cycles to the real cycles (PCA space).
    pub frechet: Option<f64>,
    /// Diversity of this walk's cycles (degrees).
    pub diversity_deg: f64,
    /// Joint and root speeds, per-frame steps, angular speeds and per-cycle ranges of motion.
    pub motion: MotionMetrics,
}

struct Analysed {
    positions: Vec<Vec<Vector3<f64>>>,
    headings: Vec<f64>,

    cycles: Vec<(usize, usize)>,
}

/// The pose of every frame of `walk` (its canonical layout, degrees), levelled when the walk asks
/// for it ([`WalkFrames::level_floor`]).
pub fn walk_poses(kinematics: &Kinematics, legs: &Legs, walk: &WalkFrames) -> Vec<Pose> {
    levelled_poses(kinematics, legs, walk).0
}

/// [`walk_poses`] and the floor that was levelled ([`FloorTilt::LEVEL`] if none was).
fn levelled_poses(
    kinematics: &Kinematics,
    legs: &Legs,
    walk: &WalkFrames,
) -> (Vec<Pose>, FloorTilt) {
    let mut poses: Vec<Pose> = walk
        .frames
        .iter()
        .map(|frame| kinematics.pose(frame, AngleUnit::Degrees))
        .collect();
    if !walk.level_floor {
        return (poses, FloorTilt::LEVEL);
    }
    let tilt = FloorTilt::level_walk(&mut poses, legs);
    (poses, tilt)
}

/// Joint positions of every frame ([`walk_poses`]), the root's unwrapped heading (degrees) and the
/// floor that was levelled.
fn positions(
    kinematics: &Kinematics,
    legs: &Legs,
    walk: &WalkFrames,
) -> (Vec<Vec<Vector3<f64>>>, Vec<f64>, FloorTilt) {
    let (poses, tilt) = levelled_poses(kinematics, legs, walk);
    let mut headings: Vec<f64> = Vec::with_capacity(poses.len());
    for pose in &poses {
        let r = pose.rotations[0];
        let raw = r[(0, 2)].atan2(r[(2, 2)]).to_degrees();
        let heading = match headings.last() {
            Some(&previous) => crate::mocap::bvh::unwrap_towards(raw, previous, 360.0),
            None => raw,
        };
        headings.push(heading);
    }
    (
        poses.into_iter().map(|p| p.positions).collect(),
        headings,
        tilt,
    )
}

/// The contacts against `ground_m` and the gait cycles of a walk's joint positions.
fn analyse(
    positions: Vec<Vec<Vector3<f64>>>,
    headings: Vec<f64>,
    legs: &Legs,
    frame_rate_hz: f64,
    ground_m: f64,
) -> Analysed {
    let min_stance_frames = (MIN_STANCE_S * frame_rate_hz).round().max(1.0) as usize;
    let contacts = contacts(&positions, legs, ground_m);
    let cycles = cycle_ranges(&contacts, MIN_CYCLE_FRAMES, min_stance_frames);
    Analysed {
        positions,
        headings,
        cycles,
    }
}

fn rom_channels(skeleton: &Skeleton, legs: &Legs) -> RomChannels {
    let layout = MotionLayout::for_skeleton(skeleton);
    let side = |leg: super::body::Leg| {
        [
            channel(&layout, leg.femur, Dof::Rx),
            channel(&layout, leg.tibia, Dof::Rx),
            channel(&layout, leg.foot, Dof::Rx),
        ]
    };
    RomChannels {
        legs: [side(legs.left), side(legs.right)],
    }
}

impl Reference {
    /// Builds the reference from a subject's real walks.
    pub fn from_real(
        skeleton: &Skeleton,
        walks: &[WalkFrames],
    ) -> Result<Reference, GenerationError> {
        if walks.is_empty() {
            return Err(GenerationError::NotEnoughData("no real walks".into()));
        }
        let legs = Legs::find(skeleton)?;
        let layout = MotionLayout::for_skeleton(skeleton);
        let kinematics = Kinematics::new(skeleton, &layout);
        let placed: Vec<_> = walks
            .iter()
            .map(|walk| positions(&kinematics, &legs, walk))
            .collect();
        let mut toes = Vec::new();
        for (walk_positions, _, _) in &placed {
            for p in walk_positions {
                toes.push(p[legs.left.toe_joint].y);
                toes.push(p[legs.right.toe_joint].y);
            }
        }
        let ground_m = quantile(&toes, 0.05);
        let floor_rise = placed.iter().map(|(_, _, tilt)| tilt.rise()).collect();
        let angles = angle_channels(skeleton);
        let real_range = angles
            .iter()
            .map(|&c| {
                let values: Vec<f64> = walks
                    .iter()
                    .flat_map(|w| w.frames.iter().map(move |f| f[c]))
                    .collect();
                (c, quantile(&values, 0.005), quantile(&values, 0.995))
            })
            .collect();
        let steps: Vec<f64> = walks
            .iter()
            .flat_map(|w| median_step(&w.frames, &angles))
            .collect();
        let median_step_deg = quantile(&steps, 0.5);
        let rom = rom_channels(skeleton, &legs);
        let mut params = Vec::new();
        let mut features = Vec::new();
        let mut owner = Vec::new();
        for (index, (walk, (positions, headings, _))) in walks.iter().zip(placed).enumerate() {
            let a = analyse(positions, headings, &legs, walk.frame_rate_hz, ground_m);
            for &range in &a.cycles {
                params.push(
                    parameters(
                        &walk.frames,
                        &a.positions,
                        &legs,
                        &rom,
                        range,
                        walk.frame_rate_hz,
                    )
                    .to_array(),
                );
                features.push(phase_features(&walk.frames, &angles, range));
                owner.push(index);
            }
        }
        if params.is_empty() {
            return Err(GenerationError::NotEnoughData(
                "no complete gait cycle in the real walks".into(),
            ));
        }
        let mut mean = [0.0; 7];
        let mut sd = [0.0; 7];
        for k in 0..7 {
            let values: Vec<f64> = params.iter().map(|p| p[k]).collect();
            let m = values.iter().sum::<f64>() / values.len() as f64;
            let v = values.iter().map(|x| (x - m).powi(2)).sum::<f64>()
                / (values.len().max(2) - 1) as f64;
            mean[k] = m;
            sd[k] = v.sqrt().max(1e-6 * m.abs().max(1.0));
        }
        let pca = Pca::fit(&features, PCA_COMPONENTS);
        let projected = pca
            .as_ref()
            .map(|p| p.project(&features))
            .unwrap_or_default();
        let split = |parity: usize| -> Vec<DVector<f64>> {
            projected
                .iter()
                .zip(&owner)
                .filter(|(_, o)| *o % 2 == parity)
                .map(|(p, _)| p.clone())
                .collect()
        };
        let split_half_frechet = frechet_distance(&split(0), &split(1));
        Ok(Reference {
            ground_m,
            floor_rise,
            real_range,
            median_step_deg,
            parameters: ParameterStats { mean, sd },
            cycles: params.len(),
            pca,
            projected,
            split_half_frechet,
            diversity_deg: diversity(&features),
        })
    }
}

/// Measures `walk` against `reference`; `looping` adds the seam of the wrap from last to first frame.
pub fn evaluate(
    reference: &Reference,
    skeleton: &Skeleton,
    walk: &WalkFrames,
    looping: bool,
) -> Result<WalkMetrics, GenerationError> {
    let legs = Legs::find(skeleton)?;
    let layout = MotionLayout::for_skeleton(skeleton);
    let kinematics = Kinematics::new(skeleton, &layout);
    let angles = angle_channels(skeleton);
    let (positions, headings, _) = positions(&kinematics, &legs, walk);
    let a = analyse(
        positions,
        headings,
        &legs,
        walk.frame_rate_hz,
        reference.ground_m,
    );
    let contact = contact_metrics(&a.positions, &legs, reference.ground_m, walk.frame_rate_hz);
    let limits = LimitMetrics {
        asf: violations(&walk.frames, &asf_limits(skeleton, &layout)),
        real_range: violations(&walk.frames, &reference.real_range),
    };
    let n = walk.frames.len();
    let seam = (looping && n >= 3).then(|| {
        let per_frame = (a.headings[n - 1] - a.headings[0]) / (n - 1) as f64;
        seam(
            &walk.frames,
            &angles,
            reference.median_step_deg,
            (a.positions[0][0].y, a.positions[n - 1][0].y),
            a.headings[n - 1] - a.headings[0] + per_frame,
        )
    });
    let rom = rom_channels(skeleton, &legs);
    let mut params = Vec::new();
    let mut features = Vec::new();
    for &range in &a.cycles {
        params.push(parameters(
            &walk.frames,
            &a.positions,
            &legs,
            &rom,
            range,
            walk.frame_rate_hz,
        ));
        features.push(phase_features(&walk.frames, &angles, range));
    }
    let mean_params = (!params.is_empty()).then(|| {
        let mut sum = [0.0; 7];
        for p in &params {
            for (s, v) in sum.iter_mut().zip(p.to_array()) {
                *s += v;
            }
        }
        let m = sum.map(|s| s / params.len() as f64);
        GaitParameters {
            duration_s: m[0],
            cadence_steps_per_min: m[1],
            stride_m: m[2],
            speed_m_s: m[3],
            hip_rom_deg: m[4],
            knee_rom_deg: m[5],
            ankle_rom_deg: m[6],
        }
    });
    let parameter_z = mean_params.map(|p| {
        let values = p.to_array();
        let stats = &reference.parameters;
        std::array::from_fn(|k| (values[k] - stats.mean[k]) / stats.sd[k])
    });
    let frechet = reference
        .pca
        .as_ref()
        .and_then(|pca| frechet_distance(&reference.projected, &pca.project(&features)));
    Ok(WalkMetrics {
        frames: n,
        contact,
        limits,
        jerk: jerk(&walk.frames, &angles, walk.frame_rate_hz),
        seam,
        cycles: params.len(),
        parameters: mean_params,
        parameter_z,
        frechet,
        diversity_deg: diversity(&features),
        motion: motion_metrics(
            skeleton,
            &a.positions,
            &walk.frames,
            &angles,
            &a.cycles,
            walk.frame_rate_hz,
        ),
    })
}
