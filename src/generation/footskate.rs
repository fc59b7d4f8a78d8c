//! Footskate cleanup after Kovar, Schreiner & Gleicher (2002): find footplants, move the root by a
//! smoothed share of the planted feet's slide, hold each planted foot where it landed with leg IK
//! that respects the joint ranges ([`super::leg_ik`]), ramp the correction in and out over
//! neighbouring frames (smoothstep) and smooth it in time so it adds no jerk spike.

use super::body::{Leg, Legs};
use super::error::GenerationError;
use super::joint_range::JointRanges;
use super::leg_ik::LegRig;
use super::metrics::CONTACT_HEIGHT_M;
use super::root::RootWriter;
use crate::mocap::{AngleUnit, Kinematics, MotionLayout, Skeleton};
use nalgebra::Vector3;

/// Frames over which a correction fades in before and out after a plant.
const BLEND_FRAMES: usize = 10;
/// Shortest plant held.
const MIN_PLANT_FRAMES: usize = 3;
/// Share of the planted feet's slide taken up by moving the root.
const ROOT_SHARE: f64 = 0.5;
/// Smoothing of the root shift (frames).
const ROOT_SIGMA: f64 = 6.0;
/// Smoothing of the IK angle corrections (frames).
const CORRECTION_SIGMA: f64 = 2.5;

/// One footplant: frames `start..end` of a leg held at `anchor` (ball of the foot).
struct Plant {
    start: usize,
    end: usize,
    anchor: Vector3<f64>,
}

/// Footplants of `leg`: runs of at least [`MIN_PLANT_FRAMES`] frames with the foot low, anchored
/// at the ball's position in the middle of the run.
fn plants(positions: &[Vec<Vector3<f64>>], leg: Leg, ground_m: f64) -> Vec<Plant> {
    let n = positions.len();
    let low: Vec<bool> = positions
        .iter()
        .map(|p| p[leg.ball_joint].y.min(p[leg.toe_joint].y) - ground_m < CONTACT_HEIGHT_M)
        .collect();
    let mut out = Vec::new();
    let mut t = 0;
    while t < n {
        if !low[t] {
            t += 1;
            continue;
        }
        let start = t;
        while t < n && low[t] {
            t += 1;
        }
        if t - start >= MIN_PLANT_FRAMES {
            out.push(Plant {
                start,
                end: t,
                anchor: positions[(start + t) / 2][leg.ball_joint],
            });
        }
    }
    out
}

/// Smoothstep weight of a frame `b` frames outside a plant (1 at the plant, 0 after the ramp).
fn ramp(b: usize) -> f64 {
    let x = 1.0 - b as f64 / (BLEND_FRAMES + 1) as f64;
    x * x * (3.0 - 2.0 * x)
}

/// Per frame of `leg`: the weight and the offset that would put its ball where it should be (the
/// plant's anchor horizontally, not below the ground), ramped in and out around each plant.
fn targets(
    positions: &[Vec<Vector3<f64>>],
    leg: Leg,
    ground_m: f64,
) -> Vec<Option<(f64, Vector3<f64>)>> {
    let n = positions.len();
    let mut target: Vec<Option<(f64, Vector3<f64>)>> = vec![None; n];
    for plant in plants(positions, leg, ground_m) {
        let offset_at = |f: usize| {
            let ball = positions[f][leg.ball_joint];
            Vector3::new(
                plant.anchor.x - ball.x,
                (ground_m - ball.y).max(0.0),
                plant.anchor.z - ball.z,
            )
        };
        for (f, slot) in target
            .iter_mut()
            .enumerate()
            .take(plant.end)
            .skip(plant.start)
        {
            *slot = Some((1.0, offset_at(f)));
        }
        for b in 1..=BLEND_FRAMES {
            let w = ramp(b);
            if plant.start >= b && target[plant.start - b].is_none() {
                target[plant.start - b] = Some((w, offset_at(plant.start)));
            }
            if plant.end - 1 + b < n && target[plant.end - 1 + b].is_none() {
                target[plant.end - 1 + b] = Some((w, offset_at(plant.end - 1)));
            }
        }
    }
    target
}

/// Gaussian smoothing of a track (edges extended), standard deviation `sigma` frames.
fn smooth(values: &[f64], sigma: f64) -> Vec<f64> {
    let n = values.len();
    let radius = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f64> = (-radius..=radius)
        .map(|i| (-0.5 * (i as f64 / sigma).powi(2)).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    (0..n as isize)
        .map(|t| {
            kernel
                .iter()
                .zip(-radius..=radius)
                .map(|(k, i)| k * values[(t + i).clamp(0, n as isize - 1) as usize])
                .sum::<f64>()
                / total
        })
        .collect()
}

/// Shifts the root horizontally by a smoothed share of the planted feet's slide, so the legs
/// need less IK (Kovar et al.'s root adjustment).
fn adjust_root(
    kinematics: &Kinematics,
    legs: &Legs,
    root: &RootWriter,
    ground_m: f64,
    frames: &mut [Vec<f64>],
) {
    let positions: Vec<Vec<Vector3<f64>>> = frames
        .iter()
        .map(|f| kinematics.pose(f, AngleUnit::Degrees).positions)
        .collect();
    let n = frames.len();
    let mut sum = vec![Vector3::zeros(); n];
    let mut weight = vec![0.0; n];
    for leg in legs.both() {
        for (f, slot) in targets(&positions, leg, ground_m).iter().enumerate() {
            if let Some((w, offset)) = slot {
                sum[f] += *w * Vector3::new(offset.x, 0.0, offset.z);
                weight[f] += *w;
            }
        }
    }
    let wanted: Vec<Vector3<f64>> = sum
        .iter()
        .zip(&weight)
        .map(|(s, w)| s / w.max(1.0) * ROOT_SHARE)
        .collect();
    let x = smooth(&wanted.iter().map(|v| v.x).collect::<Vec<_>>(), ROOT_SIGMA);
    let z = smooth(&wanted.iter().map(|v| v.z).collect::<Vec<_>>(), ROOT_SIGMA);
    for (f, frame) in frames.iter_mut().enumerate() {
        let shift = Vector3::new(x[f], 0.0, z[f]);
        if shift.iter().all(|v| v.is_finite()) {
            *frame = root.translated(frame, &shift);
        }
    }
}

/// Holds planted feet in place, in place on `frames` (canonical layout, degrees): shifts the root
/// by part of the slide, solves two-bone leg IK on every frame near a plant, smooths the angle
/// corrections over neighbouring frames and keeps the legs inside `ranges`.
pub fn clean_footskate(
    skeleton: &Skeleton,
    layout: &MotionLayout,
    ground_m: f64,
    ranges: &JointRanges,
    frames: &mut [Vec<f64>],
) -> Result<(), GenerationError> {
    let legs = Legs::find(skeleton)?;
    let kinematics = Kinematics::new(skeleton, layout);
    let root = RootWriter::new(skeleton, layout);
    adjust_root(&kinematics, &legs, &root, ground_m, frames);
    let positions: Vec<Vec<Vector3<f64>>> = frames
        .iter()
        .map(|f| kinematics.pose(f, AngleUnit::Degrees).positions)
        .collect();
    let before = frames.to_vec();
    let mut channels = Vec::new();
    for leg in legs.both() {
        let Some(rig) = LegRig::new(layout, leg, ranges) else {
            continue;
        };
        channels.extend(rig.channels);
        for (f, slot) in targets(&positions, leg, ground_m).iter().enumerate() {
            let Some((w, offset)) = slot else { continue };
            let wanted_ball = positions[f][leg.ball_joint] + offset * *w;
            rig.solve(&kinematics, &wanted_ball, &mut frames[f]);
        }
    }
    // Smooth the corrections so no IK step shows up as a jerk spike, then respect the ranges.
    for &c in &channels {
        let delta: Vec<f64> = frames
            .iter()
            .zip(&before)
            .map(|(a, b)| a[c] - b[c])
            .collect();
        for ((frame, original), d) in frames
            .iter_mut()
            .zip(&before)
            .zip(smooth(&delta, CORRECTION_SIGMA))
        {
            frame[c] = ranges.clamp(c, original[c] + d);
        }
    }
    Ok(())
}
