//! Footskate cleanup after Kovar, Schreiner & Gleicher (2002): find footplants, hold each planted
//! foot where it landed with analytic two-bone leg IK (femur swing, knee flexion), and blend the
//! correction in and out over neighbouring frames.

use super::body::{Leg, Legs};
use super::error::GenerationError;
use super::metrics::CONTACT_HEIGHT_M;
use crate::mocap::bvh::euler_angles;
use crate::mocap::{
    AngleUnit, AxisOrder, Dof, Kinematics, MotionLayout, Segment, Skeleton, euler_rotation,
};
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

/// Frames over which a correction fades in before and out after a plant.
const BLEND_FRAMES: usize = 8;
/// Shortest plant held.
const MIN_PLANT_FRAMES: usize = 3;

/// Leg IK data: channels and axis frames of the femur and tibia.
struct LegRig {
    leg: Leg,
    femur_channels: [usize; 3],
    femur_order: AxisOrder,
    femur_axis: Matrix3<f64>,
    tibia_channel: usize,
    tibia_axis: Matrix3<f64>,
    knee_limits: (f64, f64),
}

fn rig(skeleton: &Skeleton, layout: &MotionLayout, leg: Leg) -> Option<LegRig> {
    let femur = &skeleton.bones[leg.femur];
    let tibia = &skeleton.bones[leg.tibia];
    let axes: Vec<usize> = femur
        .dofs
        .iter()
        .filter_map(|d| d.rotation_axis())
        .collect();
    if axes.len() != 3 {
        return None;
    }
    let mut femur_channels = [0; 3];
    for dof in [Dof::Rx, Dof::Ry, Dof::Rz] {
        let axis = dof.rotation_axis()?;
        femur_channels[axis] = layout.channel(Segment::Bone(leg.femur), dof)?;
    }
    let radians = |a: [f64; 3]| a.map(|v| skeleton.units.angle.to_radians(v));
    let knee = tibia.dofs.iter().position(|&d| d == Dof::Rx)?;
    let to_deg = |v: f64| match skeleton.units.angle {
        AngleUnit::Degrees => v,
        AngleUnit::Radians => v.to_degrees(),
    };
    let knee_limits = tibia
        .limits
        .get(knee)
        .map_or((-180.0, 180.0), |(lo, hi)| (to_deg(*lo), to_deg(*hi)));
    Some(LegRig {
        leg,
        femur_channels,
        femur_order: AxisOrder([axes[0], axes[1], axes[2]]),
        femur_axis: euler_rotation(femur.axis_order, radians(femur.axis)),
        tibia_channel: layout.channel(Segment::Bone(leg.tibia), Dof::Rx)?,
        tibia_axis: euler_rotation(tibia.axis_order, radians(tibia.axis)),
        knee_limits,
    })
}

/// Holds planted feet in place, in place on `frames` (canonical layout, degrees).
pub fn clean_footskate(
    skeleton: &Skeleton,
    layout: &MotionLayout,
    ground_m: f64,
    frames: &mut [Vec<f64>],
) -> Result<(), GenerationError> {
    let legs = Legs::find(skeleton)?;
    let kinematics = Kinematics::new(skeleton, layout);
    let n = frames.len();
    for leg in legs.both() {
        let Some(rig) = rig(skeleton, layout, leg) else {
            continue;
        };
        let positions: Vec<Vec<Vector3<f64>>> = frames
            .iter()
            .map(|f| kinematics.pose(f, AngleUnit::Degrees).positions)
            .collect();
        let low: Vec<bool> = positions
            .iter()
            .map(|p| p[leg.ball_joint].y.min(p[leg.toe_joint].y) - ground_m < CONTACT_HEIGHT_M)
            .collect();
        // Desired ball offset per frame (weight, offset).
        let mut target: Vec<Option<(f64, Vector3<f64>)>> = vec![None; n];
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
            let end = t; // exclusive
            if end - start < MIN_PLANT_FRAMES {
                continue;
            }
            let anchor = positions[(start + end) / 2][leg.ball_joint];
            let offset_at = |f: usize| {
                let ball = positions[f][leg.ball_joint];
                Vector3::new(
                    anchor.x - ball.x,
                    (ground_m - ball.y).max(0.0),
                    anchor.z - ball.z,
                )
            };
            for (f, slot) in target.iter_mut().enumerate().take(end).skip(start) {
                *slot = Some((1.0, offset_at(f)));
            }
            for b in 1..=BLEND_FRAMES {
                let w =
                    0.5 + 0.5 * (std::f64::consts::PI * b as f64 / (BLEND_FRAMES + 1) as f64).cos();
                if start >= b && target[start - b].is_none() {
                    target[start - b] = Some((w, offset_at(start)));
                }
                if end - 1 + b < n && target[end - 1 + b].is_none() {
                    target[end - 1 + b] = Some((w, offset_at(end - 1)));
                }
            }
        }
        for (f, slot) in target.iter().enumerate() {
            let Some((w, offset)) = slot else { continue };
            let goal_shift = offset * *w;
            for _ in 0..3 {
                let pose = kinematics.pose(&frames[f], AngleUnit::Degrees);
                let ball_now = pose.positions[leg.ball_joint];
                let wanted_ball = positions[f][leg.ball_joint] + goal_shift;
                let error = wanted_ball - ball_now;
                if error.norm() < 1e-5 {
                    break;
                }
                let ankle_goal = pose.positions[leg.ankle_joint] + error;
                solve_leg(&rig, &pose, &ankle_goal, &mut frames[f]);
            }
        }
    }
    Ok(())
}

/// Two-bone IK: bends the knee so hip–ankle distance fits, then swings the femur onto the goal.
fn solve_leg(rig: &LegRig, pose: &crate::mocap::Pose, goal: &Vector3<f64>, frame: &mut [f64]) {
    let leg = rig.leg;
    let hip = pose.positions[leg.hip_joint];
    let knee = pose.positions[leg.knee_joint];
    let ankle = pose.positions[leg.ankle_joint];
    let (l1, l2) = ((knee - hip).norm(), (ankle - knee).norm());
    let reach = (goal - hip)
        .norm()
        .clamp((l1 - l2).abs() + 1e-4, l1 + l2 - 1e-4);
    // Knee: rotate the shank about the knee axis n by delta so |ankle - hip| = reach.
    let femur_global = pose.rotations[leg.femur + 1];
    let n = Unit::new_normalize(femur_global * rig.tibia_axis * Vector3::x());
    let u = ankle - knee;
    let u_par = n.into_inner() * n.dot(&u);
    let u_perp = u - u_par;
    let kh = knee - hip;
    let a = kh.dot(&u_par);
    let b = kh.dot(&u_perp);
    let c = kh.dot(&n.cross(&u_perp));
    let q = (reach * reach - l1 * l1 - l2 * l2) / 2.0;
    let r = (b * b + c * c).sqrt();
    let mut delta = 0.0;
    if r > 1e-9 {
        let phi = c.atan2(b);
        let spread = ((q - a) / r).clamp(-1.0, 1.0).acos();
        let wrap = |x: f64| {
            (x + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        };
        let (d1, d2) = (wrap(phi + spread), wrap(phi - spread));
        delta = if d1.abs() < d2.abs() { d1 } else { d2 };
    }
    let knee_value =
        (frame[rig.tibia_channel] + delta.to_degrees()).clamp(rig.knee_limits.0, rig.knee_limits.1);
    let applied = (knee_value - frame[rig.tibia_channel]).to_radians();
    let new_ankle = knee + Rotation3::from_axis_angle(&n, applied) * u;
    // Femur: the smallest rotation about the hip taking the new ankle direction onto the goal.
    let from = new_ankle - hip;
    let to = goal - hip;
    let Some(swing) = Rotation3::rotation_between(&from, &to) else {
        return;
    };
    let parent = pose.rotations[leg.hip_joint];
    let new_global = swing.matrix() * femur_global;
    let local = rig.femur_axis.transpose() * parent.transpose() * new_global * rig.femur_axis;
    let first = euler_angles(rig.femur_order, &local).map(f64::to_degrees);
    // The same rotation on the other Euler branch: outer and inner + 180°, middle 180° − middle.
    let [inner, middle, outer] = rig.femur_order.0;
    let mut second = first;
    second[inner] += 180.0;
    second[outer] += 180.0;
    second[middle] = 180.0 - first[middle];
    let unwrapped = |angles: [f64; 3]| -> [f64; 3] {
        std::array::from_fn(|axis| {
            crate::mocap::bvh::unwrap_towards(angles[axis], frame[rig.femur_channels[axis]], 360.0)
        })
    };
    let (a, b) = (unwrapped(first), unwrapped(second));
    let cost = |c: &[f64; 3]| -> f64 {
        (0..3)
            .map(|axis| (c[axis] - frame[rig.femur_channels[axis]]).abs())
            .sum()
    };
    let best = if cost(&a) <= cost(&b) { a } else { b };
    // A degenerate goal (on the hip, or straight behind the leg) gives no usable swing: leave the
    // frame as it was rather than write a non-finite angle.
    if !(knee_value.is_finite() && best.iter().all(|v| v.is_finite())) {
        return;
    }
    frame[rig.tibia_channel] = knee_value;
    for axis in 0..3 {
        frame[rig.femur_channels[axis]] = best[axis];
    }
}
