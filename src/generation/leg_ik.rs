//! Leg IK as a small damped least-squares problem over the hip (femur rx, ry, rz) and knee (tibia rx)
//! angles: put the ball of the foot on a target, change the angles as little as possible, and pay
//! a steep penalty for leaving the joint ranges. The femur twist is damped hardest, since it barely
//! moves the foot but shows up as hip range of motion.

use super::body::Leg;
use super::joint_range::JointRanges;
use crate::mocap::{AngleUnit, Dof, Kinematics, MotionLayout, Segment};
use nalgebra::{Matrix3x4, Matrix4, Vector3, Vector4};

/// Gauss–Newton iterations per frame.
const ITERATIONS: usize = 6;
/// Finite-difference step (degrees).
const STEP_DEG: f64 = 0.05;
/// Cost of changing an angle by 1° in metres of foot error: femur rx, ry (twist), rz, knee.
const DAMPING_M_PER_DEG: [f64; 4] = [0.002, 0.02, 0.004, 0.002];
/// Cost of 1° beyond a joint range, in metres of foot error.
const LIMIT_M_PER_DEG: f64 = 0.05;

/// The four leg channels IK moves, with their ranges.
#[derive(Debug, Clone)]
pub struct LegRig {
    /// The leg.
    pub leg: Leg,
    /// Canonical channels: femur rx, ry, rz, tibia rx.
    pub channels: [usize; 4],
    ranges: [Option<(f64, f64)>; 4],
    damping_scale: f64,
}

impl LegRig {
    /// The rig of `leg`, or `None` if the femur lacks a rotation dof or the tibia has no rx.
    pub fn new(layout: &MotionLayout, leg: Leg, ranges: &JointRanges) -> Option<LegRig> {
        let femur = |dof| layout.channel(Segment::Bone(leg.femur), dof);
        let channels = [
            femur(Dof::Rx)?,
            femur(Dof::Ry)?,
            femur(Dof::Rz)?,
            layout.channel(Segment::Bone(leg.tibia), Dof::Rx)?,
        ];
        Some(LegRig {
            leg,
            channels,
            ranges: channels.map(|c| ranges.range(c)),
            damping_scale: 1.0,
        })
    }

    /// The same rig with its damping scaled by `scale` (smaller moves the angles more freely).
    pub fn with_damping_scale(mut self, scale: f64) -> LegRig {
        self.damping_scale = scale;
        self
    }

    /// Moves the leg angles of `frame` (degrees) so the ball of the foot approaches `target`.
    /// Leaves the frame unchanged if anything non-finite turns up.
    pub fn solve(&self, kinematics: &Kinematics, target: &Vector3<f64>, frame: &mut [f64]) {
        let start: Vector4<f64> = Vector4::from_fn(|i, _| frame[self.channels[i]]);
        let mut q = start;
        let mut work = frame.to_vec();
        let ball = |q: &Vector4<f64>, work: &mut Vec<f64>| -> Vector3<f64> {
            for (i, &c) in self.channels.iter().enumerate() {
                work[c] = q[i];
            }
            kinematics.pose(work, AngleUnit::Degrees).positions[self.leg.ball_joint]
        };
        let damping = Vector4::from_fn(|i, _| (self.damping_scale * DAMPING_M_PER_DEG[i]).powi(2));
        let penalty = LIMIT_M_PER_DEG.powi(2);
        for _ in 0..ITERATIONS {
            let here = ball(&q, &mut work);
            let residual = here - target;
            let mut jacobian = Matrix3x4::zeros();
            for i in 0..4 {
                let mut moved = q;
                moved[i] += STEP_DEG;
                jacobian.set_column(i, &((ball(&moved, &mut work) - here) / STEP_DEG));
            }
            let mut normal: Matrix4<f64> = jacobian.transpose() * jacobian;
            let mut gradient: Vector4<f64> = jacobian.transpose() * residual;
            for i in 0..4 {
                normal[(i, i)] += damping[i];
                gradient[i] += damping[i] * (q[i] - start[i]);
                if let Some((lo, hi)) = self.ranges[i] {
                    let excess = if q[i] > hi {
                        q[i] - hi
                    } else if q[i] < lo {
                        q[i] - lo
                    } else {
                        0.0
                    };
                    if excess != 0.0 {
                        normal[(i, i)] += penalty;
                        gradient[i] += penalty * excess;
                    }
                }
            }
            let Some(delta) = normal.lu().solve(&(-gradient)) else {
                break;
            };
            if !delta.iter().all(|v| v.is_finite()) {
                break;
            }
            q += delta.map(|v| v.clamp(-10.0, 10.0));
            if delta.norm() < 1e-4 {
                break;
            }
        }
        if q.iter().all(|v| v.is_finite()) {
            for (i, &c) in self.channels.iter().enumerate() {
                frame[c] = q[i];
            }
        }
    }
}

/// The toes' hinge (toes rx), which lifts the tip of the toes out of the ground without moving
/// the rest of the leg: a straight leg barely raises the foot per degree of hip and knee, and
/// bending the knee pitches the toes further down.
#[derive(Debug, Clone)]
pub struct ToeRig {
    /// The leg.
    pub leg: Leg,
    /// Canonical channel of toes rx.
    pub channel: usize,
}

impl ToeRig {
    /// The rig of `leg`, or `None` if the toes have no rx.
    pub fn new(layout: &MotionLayout, leg: Leg) -> Option<ToeRig> {
        Some(ToeRig {
            leg,
            channel: layout.channel(Segment::Bone(leg.toes), Dof::Rx)?,
        })
    }

    /// Turns the toes of `frame` (degrees) so their tip rises to `height` (m) if it is below it,
    /// by at most `max_deg`; leaves the frame unchanged if anything non-finite turns up.
    pub fn lift(&self, kinematics: &Kinematics, height: f64, max_deg: f64, frame: &mut [f64]) {
        let start = frame[self.channel];
        let mut work = frame.to_vec();
        let mut tip = |angle: f64| {
            work[self.channel] = angle;
            kinematics.pose(&work, AngleUnit::Degrees).positions[self.leg.toe_joint].y
        };
        let mut angle = start;
        for _ in 0..ITERATIONS {
            let here = tip(angle);
            if here >= height {
                break;
            }
            let slope = (tip(angle + STEP_DEG) - here) / STEP_DEG;
            if !slope.is_finite() || slope.abs() < 1e-6 {
                break;
            }
            angle = (angle + (height - here) / slope).clamp(start - max_deg, start + max_deg);
        }
        if angle.is_finite() {
            frame[self.channel] = angle;
        }
    }
}
