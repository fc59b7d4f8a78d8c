//! Finding the steady walking in an enrollment capture from its root and feet: the stretches where
//! the person walks forward at walking speed, without turning, with alternating steps. Turns,
//! stops, standing, backward and sideways steps are dropped with a reason.
//!
//! Every signal is measured over a centred window of about one gait cycle (so the pelvis's
//! sway within a step does not count as turning or sideways motion):
//! - forward travel: the root's horizontal displacement over the window against its facing
//!   (the yaw of the pelvis's +z axis);
//! - turning: the change of facing over the window, per second;
//! - regular cycles: within the window each foot both stands (ball nearly still) and swings.

use super::enrollment::{DropReason, DroppedRange, FrameRange};
use crate::generation::{Legs, heading};
use crate::mocap::{Kinematics, Motion, Skeleton};
use serde::{Deserialize, Serialize};

/// Bounds of steady walking. The defaults come from gait biomechanics: a gait cycle lasts about
/// 1 to 1.4 s; slow walking starts near 0.4 m/s (standing still and weight shifting stay under
/// 0.2); the pelvis sways by ±10° about the direction of travel and a straight walk's heading
/// drifts by a few degrees per second, while a walking turn turns at 45°/s and more.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SteadyWalkingOptions {
    /// Window over which speed, direction and turning are measured, in seconds. Default 1.2.
    pub window_s: f64,
    /// Slowest forward speed that counts as walking, m/s. Default 0.3.
    pub min_speed_m_s: f64,
    /// Largest angle between the direction of travel and the facing, degrees; beyond it the
    /// person steps sideways (up to 135°) or backward. Default 40.
    pub max_travel_angle_deg: f64,
    /// Fastest change of facing, degrees per second. Default 40.
    pub max_turn_deg_s: f64,
    /// Window in which each foot must both stand and swing, seconds. Default 1.6 (a slow cycle).
    pub cycle_window_s: f64,
    /// A foot stands while its ball moves slower than this, m/s. Default 0.35.
    pub stance_speed_m_s: f64,
    /// A foot swings while its ball moves faster than this, m/s. Default 0.9.
    pub swing_speed_m_s: f64,
    /// Shortest stretch kept, seconds (about one gait cycle). Default 1.0.
    pub min_stretch_s: f64,
}

impl Default for SteadyWalkingOptions {
    fn default() -> Self {
        SteadyWalkingOptions {
            window_s: 1.2,
            min_speed_m_s: 0.3,
            max_travel_angle_deg: 40.0,
            max_turn_deg_s: 40.0,
            cycle_window_s: 1.6,
            stance_speed_m_s: 0.35,
            swing_speed_m_s: 0.9,
            min_stretch_s: 1.0,
        }
    }
}

/// The steady walking of one capture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SteadyWalking {
    /// Frames in the capture.
    pub frames: usize,
    /// Stretches of steady walking, in order.
    pub kept: Vec<FrameRange>,
    /// Everything else, in order, with why.
    pub dropped: Vec<DroppedRange>,
}

impl SteadyWalking {
    /// Frames kept.
    pub fn kept_frames(&self) -> usize {
        self.kept.iter().map(FrameRange::len).sum()
    }
}

/// Per-frame gait signals of a capture.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitSignals {
    /// Forward speed along the facing, m/s (negative when walking backward).
    pub forward_speed_m_s: Vec<f64>,
    /// Horizontal speed, m/s.
    pub speed_m_s: Vec<f64>,
    /// Angle between the direction of travel and the facing, degrees (0 to 180).
    pub travel_angle_deg: Vec<f64>,
    /// Change of facing, degrees per second (absolute).
    pub turn_deg_s: Vec<f64>,
    /// Whether both feet stand and swing within the cycle window (`None` without feet).
    pub regular: Option<Vec<bool>>,
}

fn half_window(seconds: f64, rate_hz: f64) -> usize {
    ((0.5 * seconds * rate_hz).round() as usize).max(1)
}

/// Measures the gait signals of `motion` (posed with `skeleton`).
pub fn gait_signals(
    skeleton: &Skeleton,
    motion: &Motion,
    options: &SteadyWalkingOptions,
) -> GaitSignals {
    let n = motion.frames();
    let rate = motion.frame_rate_hz;
    let kinematics = Kinematics::new(skeleton, &motion.layout);
    let legs = Legs::find(skeleton).ok();
    let mut root = Vec::with_capacity(n);
    let mut facing = Vec::with_capacity(n);
    let mut balls: [Vec<[f64; 2]>; 2] = [Vec::with_capacity(n), Vec::with_capacity(n)];
    for frame in motion.iter_frames() {
        let pose = kinematics.pose(frame, motion.angle_unit);
        root.push([pose.positions[0].x, pose.positions[0].z]);
        facing.push(heading(&pose.rotations[0]));
        if let Some(legs) = &legs {
            for (side, leg) in legs.both().iter().enumerate() {
                let p = pose.positions[leg.ball_joint];
                balls[side].push([p.x, p.z]);
            }
        }
    }
    unwrap_radians(&mut facing);
    let h = half_window(options.window_s, rate);
    let mut signals = GaitSignals {
        forward_speed_m_s: Vec::with_capacity(n),
        speed_m_s: Vec::with_capacity(n),
        travel_angle_deg: Vec::with_capacity(n),
        turn_deg_s: Vec::with_capacity(n),
        regular: None,
    };
    for t in 0..n {
        let (a, b) = (t.saturating_sub(h), (t + h).min(n.saturating_sub(1)));
        let dt = (b - a).max(1) as f64 / rate;
        let (dx, dz) = (root[b][0] - root[a][0], root[b][1] - root[a][1]);
        let psi = facing[a..=b].iter().sum::<f64>() / (b - a + 1) as f64;
        let forward = (dx * psi.sin() + dz * psi.cos()) / dt;
        let speed = dx.hypot(dz) / dt;
        let lateral = (dx * psi.cos() - dz * psi.sin()) / dt;
        signals.forward_speed_m_s.push(forward);
        signals.speed_m_s.push(speed);
        signals
            .travel_angle_deg
            .push(lateral.abs().atan2(forward).to_degrees());
        signals
            .turn_deg_s
            .push(((facing[b] - facing[a]) / dt).abs().to_degrees());
    }
    if legs.is_some() && n > 1 {
        let step = half_window(1.0 / 30.0, rate);
        let foot_speeds: Vec<Vec<f64>> = balls
            .iter()
            .map(|ball| {
                (0..n)
                    .map(|t| {
                        let (a, b) = (t.saturating_sub(step), (t + step).min(n - 1));
                        let d = (ball[b][0] - ball[a][0]).hypot(ball[b][1] - ball[a][1]);
                        d / ((b - a).max(1) as f64 / rate)
                    })
                    .collect()
            })
            .collect();
        let c = half_window(options.cycle_window_s, rate);
        let regular = (0..n)
            .map(|t| {
                let (a, b) = (t.saturating_sub(c), (t + c).min(n - 1));
                foot_speeds.iter().all(|speeds| {
                    let window = &speeds[a..=b];
                    window.iter().any(|&s| s < options.stance_speed_m_s)
                        && window.iter().any(|&s| s > options.swing_speed_m_s)
                })
            })
            .collect();
        signals.regular = Some(regular);
    }
    signals
}

fn unwrap_radians(values: &mut [f64]) {
    let turn = std::f64::consts::TAU;
    for i in 1..values.len() {
        let step = values[i] - values[i - 1];
        values[i] -= turn * (step / turn).round();
    }
}

/// Why frame `t` is not steady walking, if it is not.
fn frame_reason(
    signals: &GaitSignals,
    t: usize,
    options: &SteadyWalkingOptions,
) -> Option<DropReason> {
    let angle = signals.travel_angle_deg[t];
    if signals.speed_m_s[t] < options.min_speed_m_s {
        Some(DropReason::Standing)
    } else if angle > 135.0 {
        Some(DropReason::Backward)
    } else if angle > options.max_travel_angle_deg {
        Some(DropReason::Sideways)
    } else if signals.forward_speed_m_s[t] < options.min_speed_m_s {
        Some(DropReason::Standing)
    } else if signals.turn_deg_s[t] > options.max_turn_deg_s {
        Some(DropReason::Turning)
    } else if signals.regular.as_ref().is_some_and(|r| !r[t]) {
        Some(DropReason::Irregular)
    } else {
        None
    }
}

/// Splits a capture into steady walking and the rest.
pub fn find_steady_walking(
    skeleton: &Skeleton,
    motion: &Motion,
    options: &SteadyWalkingOptions,
) -> SteadyWalking {
    let signals = gait_signals(skeleton, motion, options);
    let n = motion.frames();
    let reasons: Vec<Option<DropReason>> =
        (0..n).map(|t| frame_reason(&signals, t, options)).collect();
    let min_stretch = (options.min_stretch_s * motion.frame_rate_hz).ceil() as usize;
    let mut kept = Vec::new();
    let mut dropped: Vec<DroppedRange> = Vec::new();
    let mut push_dropped = |range: FrameRange, reason: DropReason| match dropped.last_mut() {
        Some(last) if last.reason == reason && last.range.end == range.start => {
            last.range.end = range.end;
        }
        _ => dropped.push(DroppedRange { range, reason }),
    };
    let mut start = 0;
    while start < n {
        let mut end = start + 1;
        while end < n && reasons[end] == reasons[start] {
            end += 1;
        }
        let range = FrameRange { start, end };
        match reasons[start] {
            None if range.len() >= min_stretch => kept.push(range),
            None => push_dropped(range, DropReason::ShortStretch),
            Some(reason) => push_dropped(range, reason),
        }
        start = end;
    }
    SteadyWalking {
        frames: n,
        kept,
        dropped,
    }
}

/// The frames `range` of `motion` as a motion of their own.
pub fn crop(motion: &Motion, range: FrameRange) -> Option<Motion> {
    let width = motion.layout.width();
    let values = motion
        .values()
        .get(range.start * width..range.end * width)?
        .to_vec();
    let mut cropped = Motion::from_values(
        motion.layout.clone(),
        motion.angle_unit,
        motion.first_frame + range.start as u64,
        values,
    )?;
    cropped.frame_rate_hz = motion.frame_rate_hz;
    cropped.comments = motion.comments.clone();
    cropped.fully_specified = motion.fully_specified;
    Some(cropped)
}
