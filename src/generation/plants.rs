//! Footplant detection: the stance phases of one foot, from its height and horizontal speed
//! together (with hysteresis), confirmed by the gait phase the generator knows.
//!
//! A stance starts when the foot (lower of ball and toe tip) is under [`ENTER_HEIGHT_M`] above the
//! ground and its ball moves slower than [`ENTER_SPEED_M_S`]; it lasts while the foot stays under
//! [`EXIT_HEIGHT_M`] and slower than [`EXIT_SPEED_M_S`]. So a foot that is still low but already
//! swinging forward (early swing) is never taken for a plant. When every frame's gait phase is
//! known, a frame is kept only if the foot is in stance at that phase in most cycles of the clip:
//! a stance is a property of the phase, not of one cycle's accident.
//!
//! A real planted foot is not still: its ball wanders a few centimetres while the foot rolls
//! from heel to toe. [`stance_drift`] measures how far, so the cleanup can leave that much alone.

use super::body::{Leg, Legs};
use super::metrics::{horizontal_speed, quantile};
use nalgebra::Vector3;
use std::ops::Range;

/// Height under which a stance may start (m above the ground).
pub const ENTER_HEIGHT_M: f64 = 0.03;
/// Height above which a stance ends.
pub const EXIT_HEIGHT_M: f64 = 0.05;
/// Ball speed under which a stance may start (m/s, 5-frame horizontal speed).
pub const ENTER_SPEED_M_S: f64 = 0.4;
/// Ball speed above which a stance ends.
pub const EXIT_SPEED_M_S: f64 = 0.8;
/// Shortest stance kept (s).
pub const MIN_STANCE_S: f64 = 0.05;
/// Phase bins of the stance vote.
const PHASE_BINS: usize = 40;

/// Stance flags of one foot by height and speed with hysteresis.
fn stance_flags(heights: &[f64], speeds: &[f64]) -> Vec<bool> {
    let mut on = false;
    heights
        .iter()
        .zip(speeds)
        .map(|(&h, &v)| {
            on = if on {
                h < EXIT_HEIGHT_M && v < EXIT_SPEED_M_S
            } else {
                h < ENTER_HEIGHT_M && v < ENTER_SPEED_M_S
            };
            on
        })
        .collect()
}

/// Keeps a flag only where most frames of the same phase bin are flagged.
fn phase_vote(flags: &[bool], phase: &[f64]) -> Vec<bool> {
    let bin = |p: f64| ((p.rem_euclid(1.0) * PHASE_BINS as f64) as usize).min(PHASE_BINS - 1);
    let mut count = [(0usize, 0usize); PHASE_BINS];
    for (&f, &p) in flags.iter().zip(phase) {
        let c = &mut count[bin(p)];
        c.0 += usize::from(f);
        c.1 += 1;
    }
    flags
        .iter()
        .zip(phase)
        .map(|(&f, &p)| {
            let (on, all) = count[bin(p)];
            f && 2 * on > all
        })
        .collect()
}

/// The stance phases of `leg` as frame ranges. `phase` (cumulative gait phase per frame, one per
/// cycle), when given, must have one value per frame.
pub fn stance_phases(
    positions: &[Vec<Vector3<f64>>],
    leg: Leg,
    ground_m: f64,
    frame_rate_hz: f64,
    phase: Option<&[f64]>,
) -> Vec<Range<usize>> {
    let heights: Vec<f64> = positions
        .iter()
        .map(|p| p[leg.ball_joint].y.min(p[leg.toe_joint].y) - ground_m)
        .collect();
    let speeds = horizontal_speed(positions, leg.ball_joint, frame_rate_hz);
    let mut flags = stance_flags(&heights, &speeds);
    if let Some(phase) = phase.filter(|p| p.len() == flags.len()) {
        flags = phase_vote(&flags, phase);
    }
    let shortest = ((MIN_STANCE_S * frame_rate_hz).ceil() as usize).max(2);
    let mut out = Vec::new();
    let mut t = 0;
    while t < flags.len() {
        if !flags[t] {
            t += 1;
            continue;
        }
        let start = t;
        while t < flags.len() && flags[t] {
            t += 1;
        }
        if t - start >= shortest {
            out.push(start..t);
        }
    }
    out
}

/// Largest horizontal distance (m) of the ball of `leg` from its mean position over `stance`.
pub fn ball_drift(positions: &[Vec<Vector3<f64>>], leg: Leg, stance: &Range<usize>) -> f64 {
    let ball = |f: usize| positions[f][leg.ball_joint];
    let mean = stance.clone().map(ball).sum::<Vector3<f64>>() / stance.len().max(1) as f64;
    stance
        .clone()
        .map(|f| (ball(f).x - mean.x).hypot(ball(f).z - mean.z))
        .fold(0.0, f64::max)
}

/// How far a planted foot wanders in captured walks: the median `ball_drift` over every stance
/// of both feet in `walks` (each walk's legs and joint positions per frame, levelled onto the
/// ground at `ground_m`); `None` without a stance.
pub fn stance_drift(
    walks: &[(Legs, Vec<Vec<Vector3<f64>>>)],
    ground_m: f64,
    frame_rate_hz: f64,
) -> Option<f64> {
    let drifts: Vec<f64> = walks
        .iter()
        .flat_map(|(legs, positions)| {
            legs.both().into_iter().flat_map(move |leg| {
                stance_phases(positions, leg, ground_m, frame_rate_hz, None)
                    .into_iter()
                    .map(move |stance| ball_drift(positions, leg, &stance))
            })
        })
        .collect();
    (!drifts.is_empty()).then(|| quantile(&drifts, 0.5))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_low_but_moving_foot_is_not_a_stance() {
        let heights = [0.1, 0.02, 0.02, 0.04, 0.04, 0.02, 0.02];
        let speeds = [2.0, 0.1, 0.1, 0.5, 1.0, 1.5, 0.1];
        // Enters at frame 1, holds through 3 (under the exit bounds), leaves at 4 (too fast),
        // stays out at 5 (fast) and re-enters at 6.
        assert_eq!(
            stance_flags(&heights, &speeds),
            vec![false, true, true, true, false, false, true]
        );
    }

    #[test]
    fn the_phase_vote_drops_a_stance_at_an_odd_phase() {
        // Three cycles of 4 frames; the foot is down at phase 0 in every cycle and at phase 0.5
        // only once.
        let phase: Vec<f64> = (0..12).map(|t| t as f64 / 4.0).collect();
        let mut flags = vec![false; 12];
        for c in 0..3 {
            flags[4 * c] = true;
        }
        flags[6] = true;
        let voted = phase_vote(&flags, &phase);
        assert!(voted[0] && voted[4] && voted[8]);
        assert!(!voted[6]);
    }
}
