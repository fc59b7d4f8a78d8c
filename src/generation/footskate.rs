//! Footskate cleanup: keep stance feet about where they stand with leg IK, the root left alone.
//!
//! Stance phases come from [`super::plants`] (height and speed with hysteresis, confirmed by the
//! gait phase). During a stance the ball of the foot is kept within the subject's stance drift
//! (how far a planted foot wanders in its real walks) of the stance's mean position; in
//! every frame a foot whose ball or toe tip is below the ground is lifted out of it (the toes
//! turn their tip up first, [`super::leg_ik::ToeRig`], and the leg lifts the rest, with a short
//! fade); before and after, the correction fades out with a smoothstep over a ramp long enough
//! that it adds at most [`MAX_ADDED_SPEED_M_S`] to the foot's own speed, and never longer than
//! half the gap to the foot's next stance. The root, and so the body's travel,
//! is never moved: the legs alone absorb the correction ([`super::leg_ik`]), the angle
//! corrections are smoothed in time and kept inside the joint ranges.

use super::body::{Leg, Legs};
use super::error::GenerationError;
use super::joint_range::JointRanges;
use super::leg_ik::{LegRig, ToeRig};
use super::plants::stance_phases;
use super::smoothing::gaussian_smooth;
use crate::mocap::{AngleUnit, Kinematics, MotionLayout, Skeleton};
use nalgebra::Vector3;
use std::ops::Range;

/// Most speed a fading correction adds to the foot (m/s).
pub const MAX_ADDED_SPEED_M_S: f64 = 0.25;
/// Shortest fade (s).
const MIN_FADE_S: f64 = 0.05;
/// Smoothing of the IK angle corrections (frames).
const CORRECTION_SIGMA: f64 = 2.0;
/// Passes after the first that only lift feet still below the ground.
pub const LIFT_PASSES: usize = 8;
/// Damping of the leg IK in the lift passes, relative to the first pass: near full extension the
/// hip and knee raise the foot little per degree, and the first pass's damping stops short.
const LIFT_DAMPING_SCALE: f64 = 0.3;
/// Depth below the ground that needs no further pass (m).
const LIFT_TOLERANCE_M: f64 = 0.002;
/// Most the toes turn up in one pass to lift their tip out of the ground (degrees).
const MAX_TOE_LIFT_DEG: f64 = 10.0;
/// Largest slope of the smoothstep `3x² − 2x³` on `[0, 1]`.
const SMOOTHSTEP_SLOPE: f64 = 1.5;

/// Where the subject's feet stand: the ground's height and how far a planted foot wanders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footing {
    /// Height of the ground (m).
    pub ground_m: f64,
    /// How far the ball of a planted foot may stray from its stance's mean position before it
    /// is held (m; 0 holds it still).
    pub stance_drift_m: f64,
}

/// The horizontal correction that brings `ball` back within `radius` of `mean` (none inside it).
fn back_within(mean: &Vector3<f64>, ball: &Vector3<f64>, radius: f64) -> (f64, f64) {
    let (dx, dz) = (mean.x - ball.x, mean.z - ball.z);
    let distance = dx.hypot(dz);
    if distance <= radius {
        return (0.0, 0.0);
    }
    let keep = 1.0 - radius / distance;
    (dx * keep, dz * keep)
}

/// Smoothstep weight `b` frames into a fade of `length` frames (1 next to the stance, 0 after).
fn fade(b: usize, length: usize) -> f64 {
    let x = 1.0 - b as f64 / (length + 1) as f64;
    x * x * (3.0 - 2.0 * x)
}

/// Frames a fade of a correction of `offset_m` needs so it adds at most the allowed speed.
fn fade_frames(offset_m: f64, frame_rate_hz: f64) -> usize {
    let needed = SMOOTHSTEP_SLOPE * offset_m * frame_rate_hz / MAX_ADDED_SPEED_M_S;
    (needed.ceil() as usize).max((MIN_FADE_S * frame_rate_hz).ceil() as usize)
}

/// How far the lower of the ball and the toe tip of `leg` is below the ground in `pose` (0 above it).
fn depth_below_ground(pose: &[Vector3<f64>], leg: Leg, ground_m: f64) -> f64 {
    (ground_m - pose[leg.ball_joint].y.min(pose[leg.toe_joint].y)).max(0.0)
}

/// Per frame of `leg`: the weighted offset that moves its ball where it should be (`gentle_lift`:
/// lifts fade in and out no faster than the stances' fades).
fn targets(
    positions: &[Vec<Vector3<f64>>],
    leg: Leg,
    stances: &[Range<usize>],
    footing: &Footing,
    frame_rate_hz: f64,
    gentle_lift: bool,
) -> Vec<Option<Vector3<f64>>> {
    let ground_m = footing.ground_m;
    let n = positions.len();
    let mut target: Vec<Option<Vector3<f64>>> = vec![None; n];
    let ball = |f: usize| positions[f][leg.ball_joint];
    // How far the lower of ball and toe tip is below the ground.
    let depth = |f: usize| depth_below_ground(&positions[f], leg, ground_m);
    for (k, stance) in stances.iter().enumerate() {
        let count = stance.len() as f64;
        let mean = stance.clone().map(ball).sum::<Vector3<f64>>() / count;
        let offset_at = |f: usize| {
            let (x, z) = back_within(&mean, &ball(f), footing.stance_drift_m);
            Vector3::new(x, depth(f), z)
        };
        for f in stance.clone() {
            target[f] = Some(offset_at(f));
        }
        // Fades never reach past half of the gap to the neighbouring stances.
        let before_gap = k
            .checked_sub(1)
            .map_or(stance.start, |j| (stance.start - stances[j].end) / 2);
        let after_gap = stances
            .get(k + 1)
            .map_or(n - stance.end, |next| (next.start - stance.end) / 2);
        for (edge, gap, forward) in [
            (stance.start, before_gap, false),
            (stance.end - 1, after_gap, true),
        ] {
            let offset = offset_at(edge);
            let length = fade_frames(offset.norm(), frame_rate_hz).min(gap);
            for b in 1..=length {
                let f = if forward { edge + b } else { edge - b };
                if f < n && target[f].is_none() {
                    target[f] = Some(offset * fade(b, length));
                }
            }
        }
    }
    // Lift the foot out of the ground in every frame, with a fade that dominates the depth: the
    // shortest one in the first pass (a swing foot grazing the ground), in the lift passes one
    // that adds no more speed than a stance's fade.
    let mut lift = vec![0.0f64; n];
    for g in 0..n {
        let d = depth(g);
        if d <= 0.0 {
            continue;
        }
        let length = fade_frames(if gentle_lift { d } else { 0.0 }, frame_rate_hz);
        for (f, up) in lift
            .iter_mut()
            .enumerate()
            .take((g + length + 1).min(n))
            .skip(g.saturating_sub(length))
        {
            *up = up.max(d * fade(f.abs_diff(g), length));
        }
    }
    for (slot, &up) in target.iter_mut().zip(&lift) {
        if up > 0.0 {
            let offset = slot.get_or_insert_with(Vector3::zeros);
            offset.y = offset.y.max(up);
        }
    }
    target
}

/// Holds stance feet in place, in place on `frames` (canonical layout, degrees): finds each
/// foot's stance phases (`phase` is the cumulative gait phase per frame, if known), solves leg IK
/// towards the held positions (within `footing`'s stance drift of each stance's mean), smooths
/// the angle corrections and keeps the legs inside `ranges`.
/// The smoothing and the joint ranges can leave a foot short of the ground's surface, so up to
/// `LIFT_PASSES` (8) more passes lift what is still below it. The root channels are not touched.
pub fn clean_footskate(
    skeleton: &Skeleton,
    layout: &MotionLayout,
    footing: &Footing,
    ranges: &JointRanges,
    frame_rate_hz: f64,
    phase: Option<&[f64]>,
    frames: &mut [Vec<f64>],
) -> Result<(), GenerationError> {
    let ground_m = footing.ground_m;
    let legs = Legs::find(skeleton)?;
    let kinematics = Kinematics::new(skeleton, layout);
    let toes: Vec<ToeRig> = legs
        .both()
        .into_iter()
        .filter_map(|leg| ToeRig::new(layout, leg))
        .collect();
    let poses = |frames: &[Vec<f64>]| -> Vec<Vec<Vector3<f64>>> {
        frames
            .iter()
            .map(|f| kinematics.pose(f, AngleUnit::Degrees).positions)
            .collect()
    };
    for pass in 0..=LIFT_PASSES {
        let mut positions = poses(frames);
        let deepest = |leg: Leg| {
            positions
                .iter()
                .map(|p| depth_below_ground(p, leg, ground_m))
                .fold(0.0, f64::max)
        };
        if pass > 0
            && legs
                .both()
                .into_iter()
                .all(|leg| deepest(leg) <= LIFT_TOLERANCE_M)
        {
            break;
        }
        let before = frames.to_vec();
        // The toes lift their own tip first and the leg only what they cannot (hip and knee
        // alone bent 16's knee 30° more at a forefoot contact and snapped it back in 6 frames).
        let mut lifted = false;
        for (frame, pose) in frames.iter_mut().zip(&positions) {
            for t in toes.iter().filter(|t| pose[t.leg.toe_joint].y < ground_m) {
                t.lift(&kinematics, ground_m, MAX_TOE_LIFT_DEG, frame);
                lifted = true;
            }
        }
        if lifted {
            positions = poses(frames);
        }
        let mut channels: Vec<usize> = toes.iter().map(|t| t.channel).collect();
        for leg in legs.both() {
            let Some(rig) = LegRig::new(layout, leg, ranges) else {
                continue;
            };
            let rig = if pass == 0 {
                rig
            } else {
                rig.with_damping_scale(LIFT_DAMPING_SCALE)
            };
            channels.extend(rig.channels);
            let stances = if pass == 0 {
                stance_phases(&positions, leg, ground_m, frame_rate_hz, phase)
            } else {
                Vec::new()
            };
            let wanted = targets(&positions, leg, &stances, footing, frame_rate_hz, pass > 0);
            for (f, slot) in wanted.iter().enumerate() {
                let Some(offset) = slot else { continue };
                let wanted_ball = positions[f][leg.ball_joint] + offset;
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
                .zip(gaussian_smooth(&delta, CORRECTION_SIGMA))
            {
                frame[c] = ranges.clamp(c, original[c] + d);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ball_within_the_drift_is_left_alone_and_one_beyond_it_brought_back_to_it() {
        let mean = Vector3::new(1.0, 0.0, 2.0);
        assert_eq!(
            back_within(&mean, &Vector3::new(1.02, 0.5, 2.0), 0.03),
            (0.0, 0.0)
        );
        let ball = Vector3::new(1.0, 0.0, 2.1);
        let (x, z) = back_within(&mean, &ball, 0.03);
        assert!(x.abs() < 1e-12 && (z + 0.07).abs() < 1e-12, "{x} {z}");
        let (x, z) = back_within(&mean, &ball, 0.0);
        assert!(x.abs() < 1e-12 && (z + 0.1).abs() < 1e-12, "{x} {z}");
    }

    #[test]
    fn a_fade_adds_at_most_the_allowed_speed() {
        for offset in [0.01, 0.05, 0.2] {
            let rate = 120.0;
            let length = fade_frames(offset, rate);
            let steepest = (0..=length)
                .map(|b| (fade(b, length) - fade(b + 1, length)).abs() * offset * rate)
                .fold(0.0, f64::max);
            assert!(
                steepest <= MAX_ADDED_SPEED_M_S + 1e-9,
                "{offset}: {steepest}"
            );
        }
    }
}
