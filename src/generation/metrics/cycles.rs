//! Gait cycles cut at left-foot stance onsets: gait parameters and phase-normalised cycle features.

use super::contact::{Contacts, horizontal};
use crate::generation::body::Legs;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Samples per cycle of the phase-normalised cycle features.
pub const PHASE_SAMPLES: usize = 16;

/// Gait parameters of one cycle.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct GaitParameters {
    /// Cycle duration (s).
    pub duration_s: f64,
    /// Steps per minute (two steps per cycle).
    pub cadence_steps_per_min: f64,
    /// Horizontal travel of the left ball of the foot between consecutive contacts (m).
    pub stride_m: f64,
    /// Root horizontal displacement over the cycle divided by its duration (m/s).
    pub speed_m_s: f64,
    /// Range of the femur `rx` (flexion), mean of both legs (degrees).
    pub hip_rom_deg: f64,
    /// Range of the tibia `rx` (knee flexion), both legs (degrees).
    pub knee_rom_deg: f64,
    /// Range of the foot `rx` (ankle flexion), both legs (degrees).
    pub ankle_rom_deg: f64,
}

impl GaitParameters {
    /// The parameters as a fixed-order array (names in [`GaitParameters::NAMES`]).
    pub fn to_array(&self) -> [f64; 7] {
        [
            self.duration_s,
            self.cadence_steps_per_min,
            self.stride_m,
            self.speed_m_s,
            self.hip_rom_deg,
            self.knee_rom_deg,
            self.ankle_rom_deg,
        ]
    }

    /// Field names in array order.
    pub const NAMES: [&'static str; 7] = [
        "duration_s",
        "cadence_steps_per_min",
        "stride_m",
        "speed_m_s",
        "hip_rom_deg",
        "knee_rom_deg",
        "ankle_rom_deg",
    ];
}

/// Frame ranges `[start, end)` of the cycles between consecutive left stance onsets, dropping
/// cycles shorter than `min_frames`. A stance is a contact run of at least `min_stance_frames`:
/// shorter runs are a swinging foot passing close to the ground (toe clearance in mid-swing is a
/// centimetre or two) or contact flicker, not a step.
pub fn cycle_ranges(
    contacts: &Contacts,
    min_frames: usize,
    min_stance_frames: usize,
) -> Vec<(usize, usize)> {
    let left = &contacts.contact[0];
    let n = left.len();
    let onsets: Vec<usize> = (1..n)
        .filter(|&t| left[t] && !left[t - 1])
        .filter(|&t| left[t..].iter().take_while(|&&c| c).count() >= min_stance_frames)
        .collect();
    onsets
        .windows(2)
        .map(|w| (w[0], w[1]))
        .filter(|(a, b)| b - a >= min_frames)
        .collect()
}

/// Channels of the angles whose range of motion the parameters report: `[hip, knee, ankle]` per leg.
#[derive(Debug, Clone, Copy)]
pub struct RomChannels {
    /// `[[femur rx, tibia rx, foot rx]; 2]` channel indices, left then right.
    pub legs: [[Option<usize>; 3]; 2],
}

/// The gait parameters of the cycle `range`.
pub fn parameters(
    frames: &[Vec<f64>],
    positions: &[Vec<Vector3<f64>>],
    legs: &Legs,
    rom: &RomChannels,
    range: (usize, usize),
    frame_rate_hz: f64,
) -> GaitParameters {
    let (a, b) = range;
    let duration_s = (b - a) as f64 / frame_rate_hz;
    let stride_m = horizontal(
        &positions[b][legs.left.ball_joint],
        &positions[a][legs.left.ball_joint],
    );
    let root = horizontal(&positions[b][0], &positions[a][0]);
    let range_of = |channel: Option<usize>| {
        channel.map_or(0.0, |c| {
            let values = frames[a..b].iter().map(|f| f[c]);
            let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
            hi - lo
        })
    };
    let rom_of = |joint: usize| (range_of(rom.legs[0][joint]) + range_of(rom.legs[1][joint])) / 2.0;
    GaitParameters {
        duration_s,
        cadence_steps_per_min: 120.0 / duration_s,
        stride_m,
        speed_m_s: root / duration_s,
        hip_rom_deg: rom_of(0),
        knee_rom_deg: rom_of(1),
        ankle_rom_deg: rom_of(2),
    }
}

/// The cycle's `channels` resampled at [`PHASE_SAMPLES`] evenly spaced phases (channel-major).
pub fn phase_features(frames: &[Vec<f64>], channels: &[usize], range: (usize, usize)) -> Vec<f64> {
    let (a, b) = range;
    let span = (b - a) as f64;
    let mut out = Vec::with_capacity(channels.len() * PHASE_SAMPLES);
    for &c in channels {
        for k in 0..PHASE_SAMPLES {
            let t = a as f64 + span * k as f64 / PHASE_SAMPLES as f64;
            let i = t.floor() as usize;
            let f = t - i as f64;
            let j = (i + 1).min(b);
            out.push(frames[i][c] * (1.0 - f) + frames[j][c] * f);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycles_run_between_left_onsets() {
        let pattern = [0, 1, 1, 0, 0, 0, 1, 1, 1, 0, 0, 1, 1];
        let left: Vec<bool> = pattern.iter().map(|&v| v == 1).collect();
        let contacts = Contacts {
            heights: [vec![0.0; 13], vec![0.0; 13]],
            contact: [left, vec![false; 13]],
        };
        assert_eq!(cycle_ranges(&contacts, 2, 1), vec![(1, 6), (6, 11)]);
        assert_eq!(cycle_ranges(&contacts, 6, 1), vec![]);
        // Only runs of 3 frames count as stances: the onsets at 1 and 11 (2 frames) are dropped,
        // so no cycle is left.
        assert_eq!(cycle_ranges(&contacts, 2, 3), vec![]);
    }
}
