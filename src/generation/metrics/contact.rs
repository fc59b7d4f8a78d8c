//! Foot contact, skating, slide distance, contact consistency, penetration and floating.
//!
//! A foot's height is the lower of its ball (end of the foot bone) and toe tip, above the ground
//! height estimated from the subject's real walks. A foot is in contact when that height is under
//! [`CONTACT_HEIGHT_M`] on two consecutive frames; a contact frame skates when the ball's horizontal
//! speed over a 5-frame window exceeds [`SKATE_SPEED_M_S`].

use crate::generation::body::Legs;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Contact threshold above the ground.
pub const CONTACT_HEIGHT_M: f64 = 0.05;
/// Horizontal speed above which a contact frame skates.
pub const SKATE_SPEED_M_S: f64 = 0.5;

/// Contact-related measures of one walk.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactMetrics {
    /// Contact frames (both feet counted).
    pub contact_frames: usize,
    /// Share of contact frames that skate.
    pub skate_fraction: f64,
    /// Horizontal ball travel during contact, summed over both feet, in cm per metre the root walked.
    pub slide_cm_per_m: f64,
    /// Share of frames with at least one foot down.
    pub support_share: f64,
    /// Share of frames with both feet down.
    pub double_support_share: f64,
    /// Share of consecutive contact onsets that switch foot (1 = perfect left/right alternation).
    pub alternation: f64,
    /// Mean depth of the lowest foot point below the ground (m, 0 when above).
    pub penetration_mean_m: f64,
    /// Largest depth below the ground (m).
    pub penetration_max_m: f64,
    /// Mean height of the lowest foot point above the ground (m): about 0 when a foot is always down.
    pub floating_mean_m: f64,
    /// Share of frames with no foot within the contact threshold.
    pub floating_share: f64,
    /// Root horizontal path length (m).
    pub root_travel_m: f64,
}

/// Per-foot heights above the ground and contact flags.
#[derive(Debug, Clone, PartialEq)]
pub struct Contacts {
    /// `heights[foot][frame]`, left then right, metres above the ground.
    pub heights: [Vec<f64>; 2],
    /// `contact[foot][frame]`.
    pub contact: [Vec<bool>; 2],
}

/// Height of each foot above `ground_m` and contact flags (two consecutive frames under threshold).
pub fn contacts(positions: &[Vec<Vector3<f64>>], legs: &Legs, ground_m: f64) -> Contacts {
    let side = |leg: crate::generation::body::Leg| {
        let heights: Vec<f64> = positions
            .iter()
            .map(|p| p[leg.ball_joint].y.min(p[leg.toe_joint].y) - ground_m)
            .collect();
        let low: Vec<bool> = heights.iter().map(|h| *h < CONTACT_HEIGHT_M).collect();
        let n = low.len();
        let contact = (0..n)
            .map(|t| low[t] && ((t > 0 && low[t - 1]) || (t + 1 < n && low[t + 1])))
            .collect();
        (heights, contact)
    };
    let (lh, lc) = side(legs.left);
    let (rh, rc) = side(legs.right);
    Contacts {
        heights: [lh, rh],
        contact: [lc, rc],
    }
}

/// Horizontal distance between two points.
pub fn horizontal(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    ((a.x - b.x).powi(2) + (a.z - b.z).powi(2)).sqrt()
}

/// Horizontal speed (m/s) of joint `joint` at each frame over a 5-frame centred window (shrunk at the ends).
pub fn horizontal_speed(
    positions: &[Vec<Vector3<f64>>],
    joint: usize,
    frame_rate_hz: f64,
) -> Vec<f64> {
    let n = positions.len();
    (0..n)
        .map(|t| {
            let a = t.saturating_sub(2);
            let b = (t + 2).min(n.saturating_sub(1));
            if b <= a {
                0.0
            } else {
                horizontal(&positions[b][joint], &positions[a][joint]) * frame_rate_hz
                    / (b - a) as f64
            }
        })
        .collect()
}

/// All contact measures of a walk.
pub fn contact_metrics(
    positions: &[Vec<Vector3<f64>>],
    legs: &Legs,
    ground_m: f64,
    frame_rate_hz: f64,
) -> ContactMetrics {
    let n = positions.len();
    if n < 2 {
        return ContactMetrics::default();
    }
    let c = contacts(positions, legs, ground_m);
    let mut contact_frames = 0;
    let mut skating = 0;
    let mut slide = 0.0;
    for (foot, leg) in legs.both().iter().enumerate() {
        let speed = horizontal_speed(positions, leg.ball_joint, frame_rate_hz);
        for t in 0..n {
            if c.contact[foot][t] {
                contact_frames += 1;
                if speed[t] > SKATE_SPEED_M_S {
                    skating += 1;
                }
                if t + 1 < n && c.contact[foot][t + 1] {
                    slide += horizontal(
                        &positions[t + 1][leg.ball_joint],
                        &positions[t][leg.ball_joint],
                    );
                }
            }
        }
    }
    let root_travel_m: f64 = positions
        .windows(2)
        .map(|w| horizontal(&w[1][0], &w[0][0]))
        .sum();
    let support = (0..n)
        .filter(|&t| c.contact[0][t] || c.contact[1][t])
        .count();
    let double = (0..n)
        .filter(|&t| c.contact[0][t] && c.contact[1][t])
        .count();
    let mut onsets: Vec<(usize, usize)> = Vec::new();
    for foot in 0..2 {
        for t in 1..n {
            if c.contact[foot][t] && !c.contact[foot][t - 1] {
                onsets.push((t, foot));
            }
        }
    }
    onsets.sort_unstable();
    let switches = onsets.windows(2).filter(|w| w[0].1 != w[1].1).count();
    let alternation = if onsets.len() >= 2 {
        switches as f64 / (onsets.len() - 1) as f64
    } else {
        0.0
    };
    let lowest: Vec<f64> = (0..n)
        .map(|t| c.heights[0][t].min(c.heights[1][t]))
        .collect();
    let depth: Vec<f64> = lowest.iter().map(|h| (-h).max(0.0)).collect();
    ContactMetrics {
        contact_frames,
        skate_fraction: ratio(skating as f64, contact_frames as f64),
        slide_cm_per_m: ratio(100.0 * slide, root_travel_m),
        support_share: support as f64 / n as f64,
        double_support_share: double as f64 / n as f64,
        alternation,
        penetration_mean_m: depth.iter().sum::<f64>() / n as f64,
        penetration_max_m: depth.iter().copied().fold(0.0, f64::max),
        floating_mean_m: lowest.iter().map(|h| h.max(0.0)).sum::<f64>() / n as f64,
        floating_share: lowest.iter().filter(|h| **h >= CONTACT_HEIGHT_M).count() as f64 / n as f64,
        root_travel_m,
    }
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 { a / b } else { 0.0 }
}
