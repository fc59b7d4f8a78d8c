//! Plausibility bounds of a [`GaitStyle`]: the shapes and numbers learning produces, checked on
//! every style that comes from outside (a model file, an imported bundle) before it can reach an
//! allocation or a loop. [`GaitStyle::validate`] refuses anything else.

use super::durations::DurationModel;
use super::error::GenerationError;
use super::jitter::MAX_SD_DEG as MAX_JITTER_SD_DEG;
use super::phase::FourierSeries;
use super::style::{GaitStyle, MEAN_HARMONICS, RESIDUAL_HARMONICS, ROOT_CHANNELS, ROOT_VARIED};

/// Longest state a style may hold, in seconds (a whole gait cycle takes about one).
pub const MAX_STATE_SECONDS: f64 = 10.0;
/// Longest state generation ever draws, in frames, whatever the style says (10 s at 1000 Hz).
pub const MAX_STATE_FRAMES: usize = 10_000;
/// Frame rates a style may have, Hz.
pub const FRAME_RATE_RANGE_HZ: (f64, f64) = (1.0, 1000.0);
/// Most training-cycle deviations a style keeps (generation mixes all of them into every frame,
/// so this bounds its cost per frame; seven CMU walks give about 20).
pub const MAX_CYCLE_DEVIATIONS: usize = 256;
/// Largest joint angle (or Fourier coefficient of one) in degrees.
const MAX_ABS_ANGLE_DEG: f64 = 1e4;
/// Largest root height, travel or turn coefficient (m or rad per cycle).
const MAX_ABS_ROOT: f64 = 100.0;
/// Largest stance drift (m): a foot that wanders further is no plant.
const MAX_STANCE_DRIFT_M: f64 = 1.0;
/// Largest root channel value of the paper's root (ASF length units or degrees).
const MAX_ABS_PAPER_ROOT: f64 = 1e6;
/// Largest per-frame root step of the paper's root.
const MAX_ABS_PAPER_STEP: f64 = 1e3;
/// Root channels of an ASF root (at most three translations and three rotations).
const MAX_ROOT_DOFS: usize = 6;
/// Largest standard deviation of ln(frames) learning keeps.
const MAX_LOG_SD: f64 = 0.5;
/// Most runs a duration is fitted on.
const MAX_RUNS: usize = 10_000_000;

fn implausible(field: impl std::fmt::Display, reason: impl std::fmt::Display) -> GenerationError {
    GenerationError::Implausible(format!("style.{field}: {reason}"))
}

fn within(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), GenerationError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(implausible(
            field,
            format!("{value:?} is outside {lo:?} to {hi:?}"),
        ))
    }
}

fn check_series(
    field: &str,
    series: &FourierSeries,
    harmonics: usize,
    channels: usize,
    bound: &dyn Fn(usize) -> f64,
) -> Result<(), GenerationError> {
    if series.harmonics != harmonics {
        return Err(implausible(
            field,
            format!("{} harmonics, expected {harmonics}", series.harmonics),
        ));
    }
    if series.coefficients.len() != channels {
        return Err(implausible(
            field,
            format!(
                "{} channels, expected {channels}",
                series.coefficients.len()
            ),
        ));
    }
    for (c, coefficients) in series.coefficients.iter().enumerate() {
        if coefficients.len() != 1 + 2 * harmonics {
            return Err(implausible(
                format!("{field}.coefficients[{c}]"),
                format!(
                    "{} terms, expected {}",
                    coefficients.len(),
                    1 + 2 * harmonics
                ),
            ));
        }
        let limit = bound(c);
        for (i, &value) in coefficients.iter().enumerate() {
            within(
                &format!("{field}.coefficients[{c}][{i}]"),
                value,
                -limit,
                limit,
            )?;
        }
    }
    Ok(())
}

/// A duration model whose runs lie between 1 and `longest` frames, with its log-normal inside them.
fn check_duration(
    field: &str,
    duration: &DurationModel,
    longest: usize,
    frame_rate_hz: f64,
) -> Result<(), GenerationError> {
    if !(1..=longest).contains(&duration.min_frames)
        || !(duration.min_frames..=longest).contains(&duration.max_frames)
    {
        return Err(implausible(
            field,
            format!(
                "min_frames {} and max_frames {} must satisfy 1 <= min <= max <= {longest} \
                 ({MAX_STATE_SECONDS} s at {frame_rate_hz} Hz)",
                duration.min_frames, duration.max_frames
            ),
        ));
    }
    let (low, high) = (
        (duration.min_frames as f64).ln() - 1e-9,
        (duration.max_frames as f64).ln() + 1e-9,
    );
    within(&format!("{field}.log_mean"), duration.log_mean, low, high)?;
    within(&format!("{field}.log_sd"), duration.log_sd, 0.0, MAX_LOG_SD)?;
    if duration.runs > MAX_RUNS {
        return Err(implausible(
            format!("{field}.runs"),
            format!("{} exceeds {MAX_RUNS}", duration.runs),
        ));
    }
    Ok(())
}

impl GaitStyle {
    /// Checks that the style is one learning could have produced for an HMM of `n_states`
    /// states over `channels` joint angles: every shape consistent, the state order a
    /// permutation, every duration within [`MAX_STATE_SECONDS`] at the style's frame rate, and
    /// every number finite and within the bounds a walk can have.
    pub fn validate(&self, n_states: usize, channels: usize) -> Result<(), GenerationError> {
        let (lo_hz, hi_hz) = FRAME_RATE_RANGE_HZ;
        within("frame_rate_hz", self.frame_rate_hz, lo_hz, hi_hz)?;
        if self.state_order.len() != n_states {
            return Err(implausible(
                "state_order",
                format!("{} states, the HMM has {n_states}", self.state_order.len()),
            ));
        }
        let mut seen = vec![false; n_states];
        for (position, &state) in self.state_order.iter().enumerate() {
            match seen.get_mut(state) {
                Some(slot) if !*slot => *slot = true,
                _ => {
                    return Err(implausible(
                        format!("state_order[{position}]"),
                        format!("{state} is not a state or appears twice"),
                    ));
                }
            }
        }
        if self.durations.len() != n_states {
            return Err(implausible(
                "durations",
                format!("{} durations for {n_states} states", self.durations.len()),
            ));
        }
        let longest =
            ((MAX_STATE_SECONDS * self.frame_rate_hz).round() as usize).clamp(1, MAX_STATE_FRAMES);
        for (state, duration) in self.durations.iter().enumerate() {
            check_duration(
                &format!("durations[{state}]"),
                duration,
                longest,
                self.frame_rate_hz,
            )?;
        }
        if let Some(cycle) = &self.cycle_duration {
            check_duration("cycle_duration", cycle, longest, self.frame_rate_hz)?;
        }
        let root = |c: usize| {
            if c < channels {
                MAX_ABS_ANGLE_DEG
            } else {
                MAX_ABS_ROOT
            }
        };
        check_series(
            "cycle",
            &self.cycle,
            MEAN_HARMONICS,
            channels + ROOT_CHANNELS.len(),
            &root,
        )?;
        if self.cycle_deviations.len() > MAX_CYCLE_DEVIATIONS {
            return Err(implausible(
                "cycle_deviations",
                format!(
                    "{} deviations exceed {MAX_CYCLE_DEVIATIONS}",
                    self.cycle_deviations.len()
                ),
            ));
        }
        for (i, series) in self.cycle_deviations.iter().enumerate() {
            check_series(
                &format!("cycle_deviations[{i}]"),
                series,
                RESIDUAL_HARMONICS,
                channels,
                &|_| MAX_ABS_ANGLE_DEG,
            )?;
        }
        if !self.root_deviations.is_empty()
            && self.root_deviations.len() != self.cycle_deviations.len()
        {
            return Err(implausible(
                "root_deviations",
                format!(
                    "{} root deviations for {} cycle deviations",
                    self.root_deviations.len(),
                    self.cycle_deviations.len()
                ),
            ));
        }
        for (i, series) in self.root_deviations.iter().enumerate() {
            check_series(
                &format!("root_deviations[{i}]"),
                series,
                RESIDUAL_HARMONICS,
                ROOT_VARIED,
                &|_| MAX_ABS_ROOT,
            )?;
        }
        if !self.jitter.is_empty() && self.jitter.len() != channels {
            return Err(implausible(
                "jitter",
                format!("{} entries for {channels} channels", self.jitter.len()),
            ));
        }
        for (c, j) in self.jitter.iter().enumerate() {
            within(
                &format!("jitter[{c}].sd_deg"),
                j.sd_deg,
                0.0,
                MAX_JITTER_SD_DEG,
            )?;
            if !j.is_stationary() {
                return Err(implausible(
                    format!("jitter[{c}]"),
                    format!(
                        "autocorrelations {:?} and {:?} are not those of a stationary process",
                        j.lag1, j.lag2
                    ),
                ));
            }
        }
        if self.angle_range.len() != channels {
            return Err(implausible(
                "angle_range",
                format!("{} ranges for {channels} channels", self.angle_range.len()),
            ));
        }
        for (c, &(lo, hi)) in self.angle_range.iter().enumerate() {
            let field = format!("angle_range[{c}]");
            within(&field, lo, -MAX_ABS_ANGLE_DEG, MAX_ABS_ANGLE_DEG)?;
            within(&field, hi, lo, MAX_ABS_ANGLE_DEG)?;
        }
        if !self.limit_shares.is_empty() && self.limit_shares.len() != channels {
            return Err(implausible(
                "limit_shares",
                format!("{} shares for {channels} channels", self.limit_shares.len()),
            ));
        }
        for (c, &(below, above)) in self.limit_shares.iter().enumerate() {
            let field = format!("limit_shares[{c}]");
            within(&field, below, 0.0, 1.0)?;
            within(&field, above, 0.0, 1.0 - below + 1e-9)?;
        }
        within("ground_m", self.ground_m, -MAX_ABS_ROOT, MAX_ABS_ROOT)?;
        if let Some(drift) = self.stance_drift_m {
            within("stance_drift_m", drift, 0.0, MAX_STANCE_DRIFT_M)?;
        }
        let paper = &self.paper_root;
        if paper.start.len() > MAX_ROOT_DOFS
            || paper.per_frame.len() != paper.start.len()
            || paper.mean.len() != paper.start.len()
        {
            return Err(implausible(
                "paper_root",
                format!("start, per_frame and mean need the same length (at most {MAX_ROOT_DOFS})"),
            ));
        }
        for (j, ((&start, &step), &mean)) in paper
            .start
            .iter()
            .zip(&paper.per_frame)
            .zip(&paper.mean)
            .enumerate()
        {
            within(
                &format!("paper_root.start[{j}]"),
                start,
                -MAX_ABS_PAPER_ROOT,
                MAX_ABS_PAPER_ROOT,
            )?;
            within(
                &format!("paper_root.mean[{j}]"),
                mean,
                -MAX_ABS_PAPER_ROOT,
                MAX_ABS_PAPER_ROOT,
            )?;
            within(
                &format!("paper_root.per_frame[{j}]"),
                step,
                -MAX_ABS_PAPER_STEP,
                MAX_ABS_PAPER_STEP,
            )?;
        }
        Ok(())
    }
}
