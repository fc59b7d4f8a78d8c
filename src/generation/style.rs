//! `GaitStyle`: what generation needs beyond the HMM, learnt once from the training walks.
//!
//! The training walks are Viterbi-aligned with the subject's HMM. The state order along the cycle
//! comes from the transition matrix; complete state runs give explicit duration distributions;
//! state boundaries are phase anchors (state `k` of the cycle starts at phase `k / K`), and periodic
//! Fourier series over that phase give the mean joint angles and the root motion in the heading
//! frame. Each complete training cycle's deviation from the mean is kept (as a low-order series) to
//! give generated cycles seeded, plausible variety.

use super::body::Legs;
use super::durations::DurationModel;
use super::error::GenerationError;
use super::floor::FloorTilt;
use super::glitches::{contiguous_runs, fit_without_glitches};
use super::jitter::{Jitter, JitterEstimate};
use super::metrics::quantile;
use super::phase::{FourierSeries, monotone_phase};
use super::plants::stance_drift;
use super::root::{heading, tilt};
use super::style_bounds::MAX_CYCLE_DEVIATIONS;
use crate::features::{FeatureLayout, Normalisation};
use crate::hmm::GaussianHmm;
use crate::mocap::bvh::unwrap_towards;
use crate::mocap::{Kinematics, Motion, Skeleton};
use nalgebra::{DMatrix, Vector3};
use serde::{Deserialize, Serialize};

/// Harmonics of the mean cycle.
pub const MEAN_HARMONICS: usize = 8;
/// Harmonics of a cycle's deviation from the mean.
pub const RESIDUAL_HARMONICS: usize = 3;
/// Root channels that vary from cycle to cycle ([`GaitStyle::root_deviations`]).
pub const ROOT_VARIED: usize = 6;
/// Root channels appended after the joint angles in [`GaitStyle::cycle`].
pub const ROOT_CHANNELS: [&str; 7] = [
    "height_m",
    "tilt_x_rad",
    "tilt_y_rad",
    "tilt_z_rad",
    "lateral_m_per_cycle",
    "forward_m_per_cycle",
    "turn_rad_per_cycle",
];

/// The paper's root: a real walk's travel per frame and its mean orientation and height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperRoot {
    /// Root channel values (AMC order and units) of the walk's first frame.
    pub start: Vec<f64>,
    /// Per-frame change of each root channel: the walk's displacement over one generated cycle
    /// divided by the cycle's frames (translations only; rotations 0).
    pub per_frame: Vec<f64>,
    /// Mean of each root channel over the walk (rotations unwrapped); height and rotations use it.
    pub mean: Vec<f64>,
}

/// A subject's style for generation. Serialisable; learnt at training time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaitStyle {
    /// HMM states in cycle order (from the transition matrix).
    pub state_order: Vec<usize>,
    /// Duration of each state (indexed by state, not by cycle position).
    pub durations: Vec<DurationModel>,
    /// Duration of a whole cycle: the complete training cycles (every state once, in cycle
    /// order). Absent in models from before it was learnt, or with fewer than two such cycles.
    #[serde(default)]
    pub cycle_duration: Option<DurationModel>,
    /// Mean cycle: the joint angles (feature layout, degrees) then [`ROOT_CHANNELS`].
    pub cycle: FourierSeries,
    /// Each complete training cycle's joint-angle deviation from the mean.
    pub cycle_deviations: Vec<FourierSeries>,
    /// The same cycles' deviations of the root: its height, tilt and heading-frame travel (the
    /// first `ROOT_VARIED` (6) of [`ROOT_CHANNELS`]; the turn is left out so the walk runs straight).
    /// One per entry of `cycle_deviations`; empty in models from before it was learnt.
    #[serde(default)]
    pub root_deviations: Vec<FourierSeries>,
    /// Each joint angle's frame-to-frame jitter around those cycles' series (feature order).
    /// Empty in models from before it was learnt.
    #[serde(default)]
    pub jitter: Vec<Jitter>,
    /// 0.5th and 99.5th percentile of each joint angle in the training walks (feature order).
    pub angle_range: Vec<(f64, f64)>,
    /// Share of training samples of each joint angle (feature order) below its ASF lower limit and
    /// above its upper limit (0 without a limit). Empty in models from before it was learnt.
    #[serde(default)]
    pub limit_shares: Vec<(f64, f64)>,
    /// Ground height under the training walks: 5th percentile of toe-tip height (m).
    pub ground_m: f64,
    /// How far a planted foot wanders in the training walks (m, [`super::plants::stance_drift`]):
    /// the footskate cleanup leaves a stance foot this free. Absent in models from before it was
    /// learnt, whose stance feet are held still.
    #[serde(default)]
    pub stance_drift_m: Option<f64>,
    /// The paper's root re-insertion data.
    pub paper_root: PaperRoot,
    /// Frames per second of the training walks.
    pub frame_rate_hz: f64,
}

/// One training walk: its skeleton, motion, and raw features in the model's layout.
pub type StyleWalk<'a> = (&'a Skeleton, &'a Motion, &'a DMatrix<f64>);

/// The state order implied by a transition matrix: from `start`, follow each row's largest
/// off-diagonal entry.
pub fn state_order(transmat: &DMatrix<f64>, start: usize) -> Vec<usize> {
    let n = transmat.nrows();
    let mut order = vec![start.min(n.saturating_sub(1))];
    while order.len() < n {
        let Some(&current) = order.last() else { break };
        let next = (0..n)
            .filter(|&j| j != current && !order.contains(&j))
            .max_by(|&a, &b| transmat[(current, a)].total_cmp(&transmat[(current, b)]));
        match next {
            Some(j) => order.push(j),
            None => break,
        }
    }
    order
}

/// The frames of one cycle of the paper's generator: `round(1 / (1 - a_ii))` per state.
pub fn paper_state_frames(hmm: &GaussianHmm) -> Vec<usize> {
    let a = hmm.transmat();
    (0..hmm.n_states())
        .map(|i| {
            DurationModel::from_self_transition(a[(i, i)])
                .median_frames()
                .max(1)
        })
        .collect()
}

struct Aligned {
    phases: Vec<f64>,
    rows: Vec<Vec<f64>>,
    cycle_of: Vec<i64>,
}

impl GaitStyle {
    /// Learns the style from the training walks of the model `(hmm, normalisation, layout)`.
    pub fn learn(
        hmm: &GaussianHmm,
        normalisation: &Normalisation,
        layout: &FeatureLayout,
        walks: &[StyleWalk<'_>],
    ) -> Result<GaitStyle, GenerationError> {
        let k = hmm.n_states();
        let d = layout.len();
        if hmm.n_features() != d || normalisation.dims() != d {
            return Err(GenerationError::Inconsistent(format!(
                "layout has {d} channels, normalisation {}, HMM {}",
                normalisation.dims(),
                hmm.n_features()
            )));
        }
        let (first_skeleton, first_motion, _) = *walks
            .first()
            .ok_or_else(|| GenerationError::NotEnoughData("no training walks".into()))?;
        let order = state_order(hmm.transmat(), 0);
        if order.len() != k {
            return Err(GenerationError::Inconsistent(
                "transition matrix has no cycle".into(),
            ));
        }
        let mut position = vec![0usize; k];
        for (p, &s) in order.iter().enumerate() {
            position[s] = p;
        }
        let mut runs_by_state: Vec<Vec<usize>> = vec![Vec::new(); k];
        let mut cycle_lengths = Vec::new();
        let mut aligned = Aligned {
            phases: Vec::new(),
            rows: Vec::new(),
            cycle_of: Vec::new(),
        };
        // First the state runs of every walk: their durations shape the phase of every cycle.
        let mut walk_runs = Vec::with_capacity(walks.len());
        for &(_, motion, raw) in walks {
            if raw.ncols() != d || raw.nrows() != motion.frames() {
                return Err(GenerationError::Inconsistent(format!(
                    "features are {}x{}, motion has {} frames and the layout {d} channels",
                    raw.nrows(),
                    raw.ncols(),
                    motion.frames()
                )));
            }
            let z = normalisation.apply(raw)?;
            let runs = runs_of(&hmm.decode(&z)?.states);
            for &(state, _, length) in runs.iter().skip(1).rev().skip(1) {
                runs_by_state[state].push(length);
            }
            cycle_lengths.extend(complete_cycles(&runs, &position));
            walk_runs.push(runs);
        }
        let durations: Vec<DurationModel> = (0..k)
            .map(|s| {
                DurationModel::fit(&runs_by_state[s])
                    .unwrap_or_else(|| DurationModel::from_self_transition(hmm.transmat()[(s, s)]))
            })
            .collect();
        let shares: Vec<f64> = order.iter().map(|&s| durations[s].log_mean.exp()).collect();
        let mut toes = Vec::new();
        let mut levelled = Vec::new();
        let mut cycle_base = 0i64;
        for (&(skeleton, motion, raw), runs) in walks.iter().zip(&walk_runs) {
            // Anchors at the start of every run after the first.
            let mut anchor_t = Vec::new();
            let mut anchor_phase = Vec::new();
            let mut phase = 0.0f64;
            for (index, &(state, start, _)) in runs.iter().enumerate().skip(1) {
                let step = (position[state] + k - position[runs[index - 1].0]) % k;
                if anchor_t.is_empty() {
                    phase = position[state] as f64 / k as f64;
                } else {
                    phase += step.max(1) as f64 / k as f64;
                }
                anchor_t.push(start as f64 - 0.5);
                anchor_phase.push(phase);
            }
            if anchor_t.len() < 2 {
                continue;
            }
            even_out_cycles(&mut anchor_t, &anchor_phase, &shares);
            let kin = Kinematics::new(skeleton, &motion.layout);
            let legs = Legs::find(skeleton)?;
            let mut poses: Vec<_> = motion
                .iter_frames()
                .map(|f| kin.pose(f, motion.angle_unit))
                .collect();
            FloorTilt::level_walk(&mut poses, &legs);
            for p in &poses {
                toes.push(p.positions[legs.left.toe_joint].y);
                toes.push(p.positions[legs.right.toe_joint].y);
            }
            levelled.push((legs, poses.iter().map(|p| p.positions.clone()).collect()));
            let mut psi = Vec::with_capacity(poses.len());
            for p in &poses {
                let raw_psi = heading(&p.rotations[0]);
                psi.push(match psi.last() {
                    Some(&prev) => unwrap_towards(raw_psi, prev, std::f64::consts::TAU),
                    None => raw_psi,
                });
            }
            let times: Vec<f64> = (0..poses.len()).map(|t| t as f64).collect();
            let phase_of = monotone_phase(&anchor_t, &anchor_phase, &times);
            let (first, last) = (anchor_t[0], anchor_t[anchor_t.len() - 1]);
            for t in 1..poses.len().saturating_sub(1) {
                if (t as f64) < first || (t as f64) > last {
                    continue;
                }
                let rate = (phase_of[t + 1] - phase_of[t - 1]) / 2.0;
                if rate <= 1e-6 {
                    continue;
                }
                let velocity = (poses[t + 1].positions[0] - poses[t - 1].positions[0]) / 2.0;
                let local = crate::mocap::axis_rotation(1, -psi[t]) * velocity;
                let turn = (psi[t + 1] - psi[t - 1]) / 2.0;
                let w = tilt(&poses[t].rotations[0], psi[t]);
                let mut row: Vec<f64> = raw.row(t).iter().copied().collect();
                row.extend([
                    poses[t].positions[0].y,
                    w.x,
                    w.y,
                    w.z,
                    local.x / rate,
                    local.z / rate,
                    turn / rate,
                ]);
                aligned.phases.push(phase_of[t].rem_euclid(1.0));
                aligned.rows.push(row);
                aligned
                    .cycle_of
                    .push(cycle_base + phase_of[t].floor() as i64);
            }
            cycle_base += anchor_phase[anchor_phase.len() - 1].ceil() as i64 + 1;
        }
        let (cycle, _) = fit_without_glitches(
            &aligned.phases,
            &mut aligned.rows,
            &aligned.cycle_of,
            d,
            MEAN_HARMONICS,
        )
        .ok_or_else(|| {
            GenerationError::NotEnoughData("too few aligned frames to fit a cycle".into())
        })?;
        let (cycle_deviations, root_deviations, jitter) = deviations(&aligned, &cycle, d);
        let angle_range = (0..d)
            .map(|c| {
                let values: Vec<f64> = walks
                    .iter()
                    .flat_map(|(_, _, raw)| raw.column(c).iter().copied().collect::<Vec<_>>())
                    .collect();
                (quantile(&values, 0.005), quantile(&values, 0.995))
            })
            .collect();
        let limit_shares = limit_shares(first_skeleton, layout, walks)?;
        let paper_root = paper_root(
            first_skeleton,
            first_motion,
            paper_state_frames(hmm).iter().sum(),
        );
        let cycle_duration = if cycle_lengths.len() >= 2 {
            DurationModel::fit(&cycle_lengths)
        } else {
            None
        };
        let ground_m = quantile(&toes, 0.05);
        let stance_drift_m = stance_drift(&levelled, ground_m, first_motion.frame_rate_hz);
        Ok(GaitStyle {
            state_order: order,
            durations,
            cycle_duration,
            cycle,
            cycle_deviations,
            root_deviations,
            jitter,
            angle_range,
            limit_shares,
            ground_m,
            stance_drift_m,
            paper_root,
            frame_rate_hz: first_motion.frame_rate_hz,
        })
    }

    /// Mean cycle duration in frames (sum of the states' median durations).
    pub fn median_cycle_frames(&self) -> usize {
        self.durations
            .iter()
            .map(DurationModel::median_frames)
            .sum()
    }

    /// Forward travel per cycle of the mean cycle (m).
    pub fn stride_m(&self) -> f64 {
        let d = self.angle_range.len();
        let lateral = self.cycle.mean(d + 4);
        let forward = self.cycle.mean(d + 5);
        Vector3::new(lateral, 0.0, forward).norm()
    }
}

/// Per feature channel, the share of training samples below and above its ASF limits.
fn limit_shares(
    skeleton: &Skeleton,
    layout: &FeatureLayout,
    walks: &[StyleWalk<'_>],
) -> Result<Vec<(f64, f64)>, GenerationError> {
    let canonical = crate::mocap::MotionLayout::for_skeleton(skeleton);
    let indices = super::paper::feature_indices(skeleton, &canonical, layout)?;
    let limits = super::metrics::asf_limits(skeleton, &canonical);
    Ok(indices
        .iter()
        .enumerate()
        .map(|(c, index)| {
            let Some(&(_, lo, hi)) = limits.iter().find(|l| l.0 == *index) else {
                return (0.0, 0.0);
            };
            let (mut below, mut above, mut total) = (0usize, 0usize, 0usize);
            for (_, _, raw) in walks {
                for &v in raw.column(c).iter() {
                    total += 1;
                    below += usize::from(v < lo);
                    above += usize::from(v > hi);
                }
            }
            let share = |k: usize| k as f64 / total.max(1) as f64;
            (share(below), share(above))
        })
        .collect())
}

/// Moves the anchors inside each complete cycle (between two anchors a whole phase apart) to the
/// cycle's start plus its length times the cumulative `shares` of the states before them, the
/// phase model generation uses: single state boundaries jitter by frames (adjacent runs are
/// anti-correlated), and a jittered phase blurs the mean cycle and modulates the root's speed.
fn even_out_cycles(anchor_t: &mut [f64], anchor_phase: &[f64], shares: &[f64]) {
    let k = shares.len();
    let total: f64 = shares.iter().sum();
    if k == 0 || !total.is_finite() || total <= 0.0 {
        return;
    }
    let cumulative: Vec<f64> = (0..=k)
        .map(|p| shares[..p].iter().sum::<f64>() / total)
        .collect();
    let step = |i: usize| (anchor_phase[i] * k as f64).round() as i64;
    let starts: Vec<usize> = (0..anchor_t.len())
        .filter(|&i| step(i).rem_euclid(k as i64) == 0)
        .collect();
    for pair in starts.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if step(b) - step(a) != k as i64 {
            continue;
        }
        let (t0, t1) = (anchor_t[a], anchor_t[b]);
        for (i, t) in anchor_t.iter_mut().enumerate().take(b).skip(a + 1) {
            let position = (step(i) - step(a)).clamp(0, k as i64) as usize;
            *t = t0 + (t1 - t0) * cumulative[position];
        }
    }
}

/// Frames of each complete cycle among `runs`: `K` consecutive complete runs (neither the first
/// nor the last run of the walk) whose states are cycle positions `0, 1, …, K − 1`.
fn complete_cycles(runs: &[(usize, usize, usize)], position: &[usize]) -> Vec<usize> {
    let k = position.len();
    let inner = runs.get(1..runs.len().saturating_sub(1)).unwrap_or(&[]);
    inner
        .windows(k)
        .filter(|w| w.iter().enumerate().all(|(p, run)| position[run.0] == p))
        .map(|w| w.iter().map(|run| run.2).sum())
        .collect()
}

/// `(state, first frame, length)` of each run of equal states.
fn runs_of(states: &[usize]) -> Vec<(usize, usize, usize)> {
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    for (t, &s) in states.iter().enumerate() {
        match runs.last_mut() {
            Some(run) if run.0 == s => run.2 += 1,
            _ => runs.push((s, t, 1)),
        }
    }
    runs
}

/// Each complete cycle's deviation from the mean cycle (a low-order series): of the joint angles,
/// and of the first [`ROOT_VARIED`] root channels; and the joint angles' jitter around them.
fn deviations(
    aligned: &Aligned,
    cycle: &FourierSeries,
    d: usize,
) -> (Vec<FourierSeries>, Vec<FourierSeries>, Vec<Jitter>) {
    let (mut joints, mut root) = (Vec::new(), Vec::new());
    let mut jitter = JitterEstimate::new(d);
    let width = d + ROOT_VARIED;
    for (start, end) in contiguous_runs(&aligned.cycle_of) {
        let phases = &aligned.phases[start..end];
        let covered = phases.iter().copied().fold(f64::INFINITY, f64::min) < 0.05
            && phases.iter().copied().fold(0.0, f64::max) > 0.95;
        // Generation mixes every deviation into every frame: keep their number bounded.
        if covered && end - start >= 40 && joints.len() < MAX_CYCLE_DEVIATIONS {
            let residual: Vec<Vec<f64>> = phases
                .iter()
                .zip(&aligned.rows[start..end])
                .map(|(p, row)| {
                    let mean = cycle.eval(*p);
                    (0..width).map(|c| row[c] - mean[c]).collect()
                })
                .collect();
            if let Some(mut series) = FourierSeries::fit(phases, &residual, RESIDUAL_HARMONICS) {
                let left: Vec<Vec<f64>> = phases
                    .iter()
                    .zip(&residual)
                    .map(|(p, row)| {
                        let fitted = series.eval(*p);
                        row.iter().zip(fitted).map(|(r, f)| r - f).collect()
                    })
                    .collect();
                jitter.add_cycle(&left);
                let root_part = series.coefficients.split_off(d);
                root.push(FourierSeries {
                    harmonics: series.harmonics,
                    coefficients: root_part,
                });
                joints.push(series);
            }
        }
    }
    (joints, root, jitter.finish())
}

fn paper_root(skeleton: &Skeleton, motion: &Motion, cycle_frames: usize) -> PaperRoot {
    let layout = &motion.layout;
    let root = layout
        .segments
        .iter()
        .find(|s| s.segment == crate::mocap::Segment::Root);
    let Some(root) = root else {
        return PaperRoot {
            start: Vec::new(),
            per_frame: Vec::new(),
            mean: Vec::new(),
        };
    };
    let _ = skeleton;
    let n = motion.frames();
    let span = cycle_frames.min(n.saturating_sub(1)).max(1);
    let mut start = Vec::new();
    let mut per_frame = Vec::new();
    let mut mean = Vec::new();
    for (k, dof) in root.dofs.iter().enumerate() {
        let mut values: Vec<f64> = motion.iter_frames().map(|f| f[root.offset + k]).collect();
        if dof.is_rotation() {
            crate::features::unwrap_degrees(&mut values);
        }
        start.push(values.first().copied().unwrap_or(0.0));
        mean.push(values.iter().sum::<f64>() / values.len().max(1) as f64);
        per_frame.push(
            if dof.translation_axis().is_some_and(|axis| axis != 1) && n > 1 {
                (values[span] - values[0]) / span as f64
            } else {
                0.0
            },
        );
    }
    PaperRoot {
        start,
        per_frame,
        mean,
    }
}
