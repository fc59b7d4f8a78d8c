//! Probes as deployments send them: short windows, lower frame rates, frozen joints. The gallery is
//! the main split's (every enrolled subject trained on its training walks with the default
//! settings); the probes are the unseen walks, cut, decimated or damaged, and identified on the
//! same path as whole walks (resampled to the gallery's rate, frozen channels thawed). Rank-1 and
//! the share matched as the right subject at the default threshold are reported.

use super::manifest::{Corpus, Manifest};
use super::rates::Proportion;
use super::svg::{Axes, Series, line_chart};
use crate::features::extract_features;
use crate::mocap::Motion;
use crate::model::{FrameRange, SubjectModel, TrainConfig, crop};
use crate::recognition::{DEFAULT_THRESHOLD, gallery_rate_hz, probe_at_rate, score_gallery};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Window lengths measured, seconds.
pub const WINDOW_LENGTHS_S: [f64; 5] = [0.75, 1.0, 1.5, 2.0, 3.0];
/// Capture rates measured, Hz (the probes are decimated from 120 Hz).
pub const FRAME_RATES_HZ: [f64; 3] = [120.0, 60.0, 30.0];
/// Frozen joint counts measured.
pub const FROZEN_JOINTS: [usize; 4] = [1, 2, 4, 8];
/// Start of one window to the next, seconds.
const WINDOW_HOP_S: f64 = 0.5;
/// Seed of the joints chosen to freeze.
const SEED: u64 = 12;

/// Rank-1 under one condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionPoint {
    /// What was done to the probes.
    pub condition: String,
    /// The condition's number: seconds, Hz or joints (0 for a whole walk).
    pub value: f64,
    /// Probes identified as their own subject at rank 1.
    pub rank1: Proportion,
    /// Probes matched as their own subject at the default threshold (rank 1 and accepted).
    pub accepted: Proportion,
}

/// Rank-1 against probe length, frame rate and frozen joints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbeConditions {
    /// Subjects in the gallery.
    pub gallery: Vec<String>,
    /// Whole unseen walks at 120 Hz (the reference).
    pub whole: ConditionPoint,
    /// Windows of each length at 120 Hz, every 0.5 s (`WINDOW_HOP_S`).
    pub windows: Vec<ConditionPoint>,
    /// Windows of each length captured at 30 Hz.
    pub windows_30_hz: Vec<ConditionPoint>,
    /// Whole walks at each rate, resampled to the gallery's rate.
    pub rates: Vec<ConditionPoint>,
    /// Whole walks at 30 Hz scored as if they were at the gallery's rate (what resampling fixes).
    pub rate_30_hz_not_resampled: ConditionPoint,
    /// Whole walks with joints frozen at their first pose (random joints that move, seeded).
    pub frozen: Vec<ConditionPoint>,
    /// The same with the frozen joints' channels written as zeros (a lost marker).
    pub zeroed: Vec<ConditionPoint>,
    /// Frozen joints scored without thawing them (what thawing fixes).
    pub frozen_not_thawed: Vec<ConditionPoint>,
}

/// One probe: its subject and its motion.
struct Probe {
    truth: String,
    motion: Motion,
}

fn decimate(motion: &Motion, factor: usize) -> Option<Motion> {
    let width = motion.layout.width();
    let values: Vec<f64> = motion
        .iter_frames()
        .step_by(factor.max(1))
        .flat_map(|frame| frame.iter().copied())
        .collect();
    let mut out = Motion::from_values(
        motion.layout.clone(),
        motion.angle_unit,
        motion.first_frame,
        values,
    )?;
    out.frame_rate_hz = motion.frame_rate_hz / factor.max(1) as f64;
    debug_assert_eq!(out.layout.width(), width);
    Some(out)
}

fn windows(motion: &Motion, length_s: f64) -> Vec<Motion> {
    let rate = motion.frame_rate_hz;
    let length = (length_s * rate).round() as usize;
    let hop = ((WINDOW_HOP_S * rate).round() as usize).max(1);
    (0..)
        .map(|i| i * hop)
        .take_while(|start| start + length <= motion.frames())
        .filter_map(|start| {
            crop(
                motion,
                FrameRange {
                    start,
                    end: start + length,
                },
            )
        })
        .collect()
}

/// Whether channel `c` of `motion` spans more than a degree (or radian): a joint that moves.
fn moves(motion: &Motion, c: usize) -> bool {
    let (lo, hi) = motion
        .iter_frames()
        .map(|frame| frame[c])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    hi - lo > 1.0
}

/// The motion with the rotation channels of `joints` (segment indices) held at their first
/// frame's values, or at zero.
fn freeze(motion: &Motion, joints: &[usize], zero: bool) -> Option<Motion> {
    let width = motion.layout.width();
    let columns: Vec<usize> = joints
        .iter()
        .flat_map(|&j| {
            let segment = &motion.layout.segments[j];
            (0..segment.dofs.len()).map(move |i| segment.offset + i)
        })
        .collect();
    let first: Vec<f64> = motion.frame(0).to_vec();
    let mut values = motion.values().to_vec();
    for frame in values.chunks_exact_mut(width) {
        for &c in &columns {
            frame[c] = if zero { 0.0 } else { first[c] };
        }
    }
    let mut out = Motion::from_values(
        motion.layout.clone(),
        motion.angle_unit,
        motion.first_frame,
        values,
    )?;
    out.frame_rate_hz = motion.frame_rate_hz;
    Some(out)
}

/// Rank-1 and acceptance counts from each probe's best `(score, subject)`.
fn tally(best: &[(bool, bool)]) -> (Proportion, Proportion) {
    let count = |f: &dyn Fn(&(bool, bool)) -> bool| best.iter().filter(|b| f(b)).count();
    (
        Proportion::new(count(&|b| b.0), best.len()),
        Proportion::new(count(&|b| b.0 && b.1), best.len()),
    )
}

type Rates = (Proportion, Proportion);

/// Rank-1 and acceptance of probes against the gallery on the identification path.
fn rank1(gallery: &[&SubjectModel], probes: &[Probe]) -> Result<Rates, String> {
    let rate = gallery_rate_hz(gallery);
    let best = probes
        .par_iter()
        .map(|probe| {
            let motion = probe_at_rate(&probe.motion, rate).map_err(|e| e.to_string())?;
            let candidates = score_gallery(gallery, &motion).map_err(|e| e.to_string())?;
            Ok(candidates.first().map_or((false, false), |c| {
                (c.subject == probe.truth, c.score >= DEFAULT_THRESHOLD)
            }))
        })
        .collect::<Result<Vec<(bool, bool)>, String>>()?;
    Ok(tally(&best))
}

/// Rank-1 and acceptance scoring every channel as it is (no thawing of frozen channels).
fn rank1_not_thawed(gallery: &[&SubjectModel], probes: &[Probe]) -> Result<Rates, String> {
    let best = probes
        .par_iter()
        .map(|probe| {
            let best = gallery
                .iter()
                .map(|model| {
                    let raw = extract_features(&probe.motion, &model.layout)
                        .map_err(|e| e.to_string())?;
                    let frames = model
                        .frame_log_likelihoods(&raw)
                        .map_err(|e| e.to_string())?;
                    Ok((model.normalised_score(frames), model.subject.clone()))
                })
                .collect::<Result<Vec<(f64, String)>, String>>()?
                .into_iter()
                .max_by(|a, b| a.0.total_cmp(&b.0));
            Ok(best.map_or((false, false), |(score, subject)| {
                (subject == probe.truth, score >= DEFAULT_THRESHOLD)
            }))
        })
        .collect::<Result<Vec<(bool, bool)>, String>>()?;
    Ok(tally(&best))
}

fn point(condition: String, value: f64, (rank1, accepted): Rates) -> ConditionPoint {
    ConditionPoint {
        condition,
        value,
        rank1,
        accepted,
    }
}

/// Runs the protocol on the manifest's main split with `config`.
pub fn probe_conditions(
    manifest: &Manifest,
    corpus: &Corpus,
    config: &TrainConfig,
) -> Result<ProbeConditions, String> {
    let models = manifest
        .enrolled
        .par_iter()
        .map(|subject| corpus.train(&subject.subject, &subject.train, config))
        .collect::<Result<Vec<SubjectModel>, String>>()?;
    let gallery: Vec<&SubjectModel> = models.iter().collect();
    let unseen: Vec<(&str, &Motion)> = manifest
        .enrolled
        .iter()
        .flat_map(|s| s.test.iter().map(move |name| (s.subject.as_str(), name)))
        .map(|(subject, name)| (subject, &corpus.walks[name].motion))
        .collect();
    let probes_of = |f: &dyn Fn(&Motion) -> Vec<Motion>| -> Vec<Probe> {
        unseen
            .iter()
            .flat_map(|(subject, motion)| {
                f(motion).into_iter().map(|motion| Probe {
                    truth: subject.to_string(),
                    motion,
                })
            })
            .collect()
    };
    let whole = probes_of(&|m| vec![m.clone()]);
    let mut result = ProbeConditions {
        gallery: manifest.subjects(),
        whole: point("whole walk, 120 Hz".into(), 0.0, rank1(&gallery, &whole)?),
        windows: Vec::new(),
        windows_30_hz: Vec::new(),
        rates: Vec::new(),
        rate_30_hz_not_resampled: point(
            String::new(),
            30.0,
            (Proportion::new(0, 0), Proportion::new(0, 0)),
        ),
        frozen: Vec::new(),
        zeroed: Vec::new(),
        frozen_not_thawed: Vec::new(),
    };
    for &length in &WINDOW_LENGTHS_S {
        let probes = probes_of(&|m| windows(m, length));
        result.windows.push(point(
            format!("{length} s windows, 120 Hz"),
            length,
            rank1(&gallery, &probes)?,
        ));
        let probes =
            probes_of(&|m| decimate(m, 4).map_or_else(Vec::new, |slow| windows(&slow, length)));
        result.windows_30_hz.push(point(
            format!("{length} s windows, 30 Hz"),
            length,
            rank1(&gallery, &probes)?,
        ));
    }
    for &rate in &FRAME_RATES_HZ {
        let factor = (crate::mocap::CMU_FRAME_RATE_HZ / rate).round() as usize;
        let probes = probes_of(&|m| decimate(m, factor).into_iter().collect());
        result.rates.push(point(
            format!("whole walk, {rate} Hz"),
            rate,
            rank1(&gallery, &probes)?,
        ));
    }
    let mislabelled = probes_of(&|m| {
        decimate(m, 4)
            .map(|mut slow| {
                slow.frame_rate_hz = m.frame_rate_hz;
                slow
            })
            .into_iter()
            .collect()
    });
    result.rate_30_hz_not_resampled = point(
        "whole walk, 30 Hz read as 120 Hz".into(),
        30.0,
        rank1(&gallery, &mislabelled)?,
    );
    for &count in &FROZEN_JOINTS {
        let choose = |m: &Motion, index: usize| -> Vec<usize> {
            let mut joints: Vec<usize> = (0..m.layout.segments.len())
                .filter(|&j| {
                    let s = &m.layout.segments[j];
                    s.segment != crate::mocap::Segment::Root
                        && (0..s.dofs.len()).any(|i| moves(m, s.offset + i))
                })
                .collect();
            joints.shuffle(&mut ChaCha8Rng::seed_from_u64(SEED + index as u64));
            joints.truncate(count);
            joints
        };
        let damaged = |zero: bool| -> Vec<Probe> {
            unseen
                .iter()
                .enumerate()
                .filter_map(|(index, (subject, motion))| {
                    Some(Probe {
                        truth: subject.to_string(),
                        motion: freeze(motion, &choose(motion, index), zero)?,
                    })
                })
                .collect()
        };
        let frozen = damaged(false);
        result.frozen.push(point(
            format!("{count} joints frozen"),
            count as f64,
            rank1(&gallery, &frozen)?,
        ));
        result.frozen_not_thawed.push(point(
            format!("{count} joints frozen, not thawed"),
            count as f64,
            rank1_not_thawed(&gallery, &frozen)?,
        ));
        result.zeroed.push(point(
            format!("{count} joints zeroed"),
            count as f64,
            rank1(&gallery, &damaged(true))?,
        ));
    }
    Ok(result)
}

/// Rank-1 against window length at 120 and 30 Hz, with whole walks at each rate as a reference.
pub fn probe_conditions_chart(conditions: &ProbeConditions) -> String {
    let curve = |label: &str, points: &[ConditionPoint]| Series {
        label: label.into(),
        points: points.iter().map(|p| (p.value, p.rank1.rate)).collect(),
    };
    let longest = WINDOW_LENGTHS_S.iter().copied().fold(0.0, f64::max);
    let flat = |label: String, rate: f64| Series {
        label,
        points: vec![(0.5, rate), (longest, rate)],
    };
    let mut series = vec![
        curve("windows, 120 Hz", &conditions.windows),
        curve("windows, 30 Hz", &conditions.windows_30_hz),
    ];
    for p in &conditions.rates {
        series.push(flat(format!("whole, {} Hz", p.value), p.rank1.rate));
    }
    line_chart(
        &Axes {
            title: "Rank-1 against probe length and frame rate".into(),
            x_label: "probe length (s)".into(),
            y_label: "rank-1".into(),
            x_range: (0.5, longest),
            y_range: (0.0, 1.0),
            steps: false,
            integer_x: false,
        },
        &series,
    )
}

/// The protocol's section of the markdown report.
pub fn probe_conditions_markdown(conditions: &ProbeConditions) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\n## Probes as deployments send them\n\nGallery: {} trained on the main split's \
         training walks; probes: the unseen walks, cut into windows every {WINDOW_HOP_S} s, \
         decimated from 120 Hz (and resampled back to the gallery's rate), or with random \
         moving joints frozen at their first pose or zeroed (seed {SEED}). Rank 1 by normalised score.\n",
        conditions.gallery.join(", ")
    );
    let _ = writeln!(
        out,
        "| probes | rank-1 | 95% interval | matched at threshold {DEFAULT_THRESHOLD} |"
    );
    let _ = writeln!(out, "|---|---|---|---|");
    let rows = std::iter::once(&conditions.whole)
        .chain(&conditions.windows)
        .chain(&conditions.windows_30_hz)
        .chain(&conditions.rates)
        .chain(std::iter::once(&conditions.rate_30_hz_not_resampled))
        .chain(&conditions.frozen)
        .chain(&conditions.zeroed)
        .chain(&conditions.frozen_not_thawed);
    for p in rows {
        let _ = writeln!(
            out,
            "| {} | {}/{} ({:.1}%) | {:.1}-{:.1}% | {}/{} ({:.1}%) |",
            p.condition,
            p.rank1.successes,
            p.rank1.trials,
            100.0 * p.rank1.rate,
            100.0 * p.rank1.low,
            100.0 * p.rank1.high,
            p.accepted.successes,
            p.accepted.trials,
            100.0 * p.accepted.rate
        );
    }
    let _ = writeln!(out, "\nPicture: `probe_conditions.svg`.");
    out
}
