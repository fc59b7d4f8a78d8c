//! What a viewer sees in a walk: how fast the toes, ankles, wrists and head move, how steadily the
//! body travels, the largest jump of any joint in one frame, how fast each joint angle turns, and
//! each joint angle's range of motion per gait cycle.

use super::contact::horizontal_speed;
use super::limits::quantile;
use crate::generation::smoothing::gaussian_smooth;
use crate::mocap::Skeleton;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Joints whose speed is reported, as `(label, bone whose end is the joint)`.
pub const WATCHED_JOINTS: [(&str, &str); 7] = [
    ("left toe", "ltoes"),
    ("right toe", "rtoes"),
    ("left ankle", "ltibia"),
    ("right ankle", "rtibia"),
    ("left wrist", "lradius"),
    ("right wrist", "rradius"),
    ("head", "head"),
];

/// Speed of one watched joint over a walk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointSpeed {
    /// Label from [`WATCHED_JOINTS`].
    pub joint: String,
    /// 99th percentile of the 3-D speed (m/s).
    pub p99_m_s: f64,
    /// Largest 3-D speed (m/s).
    pub peak_m_s: f64,
}

/// The root's horizontal speed over a walk (5-frame windows, as the skating measure).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RootSpeed {
    /// Mean (m/s).
    pub mean_m_s: f64,
    /// Slowest (m/s).
    pub min_m_s: f64,
    /// Fastest (m/s).
    pub max_m_s: f64,
    /// Coefficient of variation (standard deviation over mean).
    pub cv: f64,
}

/// Angular speed of one joint angle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AngularSpeed {
    /// Channel in the canonical layout.
    pub channel: usize,
    /// 99th percentile of `|dθ/dt|` (°/s).
    pub p99_deg_s: f64,
    /// Largest `|dθ/dt|` (°/s).
    pub peak_deg_s: f64,
}

/// The viewer's measures of one walk.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MotionMetrics {
    /// Speeds of the [`WATCHED_JOINTS`] the skeleton has.
    pub joint_speeds: Vec<JointSpeed>,
    /// Root horizontal speed profile.
    pub root_speed: RootSpeed,
    /// Largest displacement of any joint between consecutive frames (m).
    pub max_step_m: f64,
    /// Angular speed of every joint angle.
    pub angular_speeds: Vec<AngularSpeed>,
    /// Range of motion of every joint angle (`channels` order) in each gait cycle (degrees), after
    /// [`ROM_SMOOTHING_S`] of smoothing.
    pub cycle_rom_deg: Vec<Vec<f64>>,
}

/// Joint indices (in [`crate::mocap::Kinematics`] numbering) of the watched joints the skeleton has.
pub fn watched_joints(skeleton: &Skeleton) -> Vec<(String, usize)> {
    WATCHED_JOINTS
        .iter()
        .filter_map(|(label, bone)| {
            skeleton
                .bone_index(bone)
                .map(|b| (label.to_string(), b + 1))
        })
        .collect()
}

/// 3-D speed (m/s) of `joint` at every frame by central differences (one-sided at the ends).
pub fn joint_speed(positions: &[Vec<Vector3<f64>>], joint: usize, frame_rate_hz: f64) -> Vec<f64> {
    let n = positions.len();
    (0..n)
        .filter_map(|t| {
            let a = t.saturating_sub(1);
            let b = (t + 1).min(n.saturating_sub(1));
            (b > a).then(|| {
                (positions[b][joint] - positions[a][joint]).norm() * frame_rate_hz / (b - a) as f64
            })
        })
        .collect()
}

/// Gaussian smoothing of the angles before their per-cycle range is taken (s): a range (largest
/// minus smallest) is an extreme value, and capture jitter of one frame widens it by several of
/// its deviations. In the CMU walks what the mean cycle and each cycle's deviation leave of a hand
/// or thumb angle is that jitter (no correlation left 0.05 s later; 07's `rhand rz`: 2.7° per
/// frame, half of the angle's variance). A σ of 1/60 s passes 3 Hz at 95% and 5 Hz at 87%.
pub const ROM_SMOOTHING_S: f64 = 1.0 / 60.0;

/// Angle change between two frames, wrapped into ±180°.
fn angle_step(a: f64, b: f64) -> f64 {
    (b - a + 180.0).rem_euclid(360.0) - 180.0
}

/// All [`MotionMetrics`] of a walk from its joint positions, frames (degrees), the joint-angle
/// `channels` and its gait `cycles` (`[start, end)` frame ranges).
pub fn motion_metrics(
    skeleton: &Skeleton,
    positions: &[Vec<Vector3<f64>>],
    frames: &[Vec<f64>],
    channels: &[usize],
    cycles: &[(usize, usize)],
    frame_rate_hz: f64,
) -> MotionMetrics {
    if positions.len() < 3 {
        return MotionMetrics::default();
    }
    let joint_speeds = watched_joints(skeleton)
        .into_iter()
        .map(|(label, joint)| {
            let speed = joint_speed(positions, joint, frame_rate_hz);
            JointSpeed {
                joint: label,
                p99_m_s: quantile(&speed, 0.99),
                peak_m_s: speed.iter().copied().fold(0.0, f64::max),
            }
        })
        .collect();
    let root = horizontal_speed(positions, 0, frame_rate_hz);
    let mean = root.iter().sum::<f64>() / root.len() as f64;
    let sd = (root.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / root.len() as f64).sqrt();
    let root_speed = RootSpeed {
        mean_m_s: mean,
        min_m_s: root.iter().copied().fold(f64::INFINITY, f64::min),
        max_m_s: root.iter().copied().fold(0.0, f64::max),
        cv: if mean > 0.0 { sd / mean } else { 0.0 },
    };
    let max_step_m = positions
        .windows(2)
        .flat_map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (b - a).norm()))
        .fold(0.0, f64::max);
    let angular_speeds = channels
        .iter()
        .map(|&c| {
            let speed: Vec<f64> = frames
                .windows(2)
                .map(|w| angle_step(w[0][c], w[1][c]).abs() * frame_rate_hz)
                .collect();
            AngularSpeed {
                channel: c,
                p99_deg_s: quantile(&speed, 0.99),
                peak_deg_s: speed.iter().copied().fold(0.0, f64::max),
            }
        })
        .collect();
    let smoothed: Vec<Vec<f64>> = channels
        .iter()
        .map(|&c| {
            let track: Vec<f64> = frames.iter().map(|f| f[c]).collect();
            gaussian_smooth(&track, ROM_SMOOTHING_S * frame_rate_hz)
        })
        .collect();
    let cycle_rom_deg = cycles
        .iter()
        .filter(|(a, b)| a < b && *b <= frames.len())
        .map(|&(a, b)| {
            smoothed
                .iter()
                .map(|track| {
                    let (lo, hi) = track[a..b]
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                            (lo.min(v), hi.max(v))
                        });
                    hi - lo
                })
                .collect()
        })
        .collect();
    MotionMetrics {
        joint_speeds,
        root_speed,
        max_step_m,
        angular_speeds,
        cycle_rom_deg,
    }
}

/// Mean and standard deviation of each joint angle's per-cycle range of motion over `cycles`
/// (rows of [`MotionMetrics::cycle_rom_deg`]); the deviation never goes below `floor_deg`, so a
/// joint that barely moves in the real walks does not turn a fraction of a degree into many SD.
pub fn rom_spread(cycles: &[Vec<f64>], floor_deg: f64) -> Vec<(f64, f64)> {
    let Some(width) = cycles.first().map(Vec::len) else {
        return Vec::new();
    };
    (0..width)
        .map(|c| {
            let n = cycles.len() as f64;
            let mean = cycles.iter().map(|r| r[c]).sum::<f64>() / n;
            let var =
                cycles.iter().map(|r| (r[c] - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
            (mean, var.sqrt().max(floor_deg))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_of_a_joint_moving_at_a_known_rate() {
        // Joint 1 moves 1 cm per frame at 100 Hz: 1 m/s; one frame jumps 5 cm.
        let mut x = 0.0;
        let positions: Vec<Vec<Vector3<f64>>> = (0..20)
            .map(|t| {
                x += if t == 10 { 0.05 } else { 0.01 };
                vec![Vector3::zeros(), Vector3::new(x, 0.0, 0.0)]
            })
            .collect();
        let speed = joint_speed(&positions, 1, 100.0);
        assert!((speed[3] - 1.0).abs() < 1e-9);
        assert!((speed[10] - 3.0).abs() < 1e-9);
        assert!((angle_step(179.0, -179.0) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn smoothing_keeps_a_slow_swing_and_removes_frame_jitter() {
        let rate = 120.0;
        let swing: Vec<f64> = (0..240)
            .map(|t| 20.0 * (std::f64::consts::TAU * t as f64 / rate).sin())
            .collect();
        let jittered: Vec<f64> = swing
            .iter()
            .enumerate()
            .map(|(t, v)| v + if t % 2 == 0 { 3.0 } else { -3.0 })
            .collect();
        let range = |v: &[f64]| {
            v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
        };
        let sigma = ROM_SMOOTHING_S * rate;
        assert!((range(&gaussian_smooth(&swing, sigma)) - 40.0).abs() < 0.5);
        assert!(range(&jittered) > 45.0);
        assert!((range(&gaussian_smooth(&jittered, sigma)) - 40.0).abs() < 1.0);
        assert_eq!(gaussian_smooth(&swing, f64::NAN), swing);
    }

    #[test]
    fn rom_spread_floors_the_deviation() {
        let spread = rom_spread(&[vec![10.0, 1.0], vec![14.0, 1.0]], 0.5);
        assert!((spread[0].0 - 12.0).abs() < 1e-12);
        assert!((spread[0].1 - 8f64.sqrt()).abs() < 1e-12);
        assert_eq!(spread[1], (1.0, 0.5));
    }
}
