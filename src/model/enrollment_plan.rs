//! Which frames of each enrollment walk train the model: the steady walking, or whole walks when
//! the settings ask for it or the walks hold too little steady walking to model.

use super::config::TrainConfig;
use super::enrollment::{
    EnrollmentReport, EnrollmentWarning, FrameRange, SampleReport, WarningCode, sample_report,
};
use super::error::ModelError;
use super::steady_walking::{SteadyWalkingOptions, crop, find_steady_walking};
use super::train::TrainingWalk;
use crate::mocap::Motion;
use std::borrow::Cow;
use std::collections::BTreeMap;

/// Least steady walking, in seconds, for a model of steady walking only; with less, the model
/// covers whole walks. Three seconds are about three gait cycles: few enough for short uploads,
/// enough for four states.
pub const MIN_STEADY_TOTAL_S: f64 = 3.0;

/// A sample keeping less steady walking than this, in seconds, is reported.
pub const MIN_STEADY_SAMPLE_S: f64 = 2.0;

fn whole(name: &str, motion: &Motion) -> SampleReport {
    let frames = motion.frames();
    sample_report(
        name,
        frames,
        vec![FrameRange {
            start: 0,
            end: frames,
        }],
        Vec::new(),
        motion.frame_rate_hz,
    )
}

/// Seconds dropped per reason, largest first, in words (`"5.1 s walking backward, 2.0 s turning"`).
pub fn dropped_summary(sample: &SampleReport, frame_rate_hz: f64) -> String {
    let mut by_reason: BTreeMap<&'static str, usize> = BTreeMap::new();
    for dropped in &sample.dropped {
        *by_reason.entry(dropped.reason.describe()).or_default() += dropped.range.len();
    }
    let mut parts: Vec<(&str, usize)> = by_reason.into_iter().collect();
    parts.sort_by_key(|part| std::cmp::Reverse(part.1));
    parts
        .iter()
        .map(|(what, frames)| format!("{:.1} s {what}", *frames as f64 / frame_rate_hz))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Decides what each walk contributes and reports it (warnings about little steady walking
/// included; the other warnings come from [`check_enrollment`](super::check_enrollment)).
pub fn plan_enrollment(walks: &[TrainingWalk<'_>], config: &TrainConfig) -> EnrollmentReport {
    let frame_rate_hz = walks
        .first()
        .map_or(crate::mocap::CMU_FRAME_RATE_HZ, |w| w.motion.frame_rate_hz);
    let whole_walks = |warnings| EnrollmentReport {
        frame_rate_hz,
        steady_walking_only: false,
        samples: walks.iter().map(|w| whole(w.name, w.motion)).collect(),
        warnings,
    };
    if !config.steady_walking {
        return whole_walks(Vec::new());
    }
    let options = SteadyWalkingOptions::default();
    let samples: Vec<SampleReport> = walks
        .iter()
        .map(|walk| {
            let steady = find_steady_walking(walk.skeleton, walk.motion, &options);
            sample_report(
                walk.name,
                steady.frames,
                steady.kept,
                steady.dropped,
                walk.motion.frame_rate_hz,
            )
        })
        .collect();
    let kept_s: f64 = samples.iter().map(|s| s.kept_s).sum();
    let total_s: f64 = samples.iter().map(|s| s.kept_s + s.dropped_s).sum();
    if kept_s < MIN_STEADY_TOTAL_S {
        return whole_walks(vec![EnrollmentWarning {
            code: WarningCode::LittleSteadyWalking,
            message: format!(
                "only {kept_s:.1} s of the {total_s:.1} s of walks are steady forward walking \
                 (at least {MIN_STEADY_TOTAL_S} s are needed to model it alone): the model covers \
                 the whole walks, turns, stops and other steps included"
            ),
            sample: None,
        }]);
    }
    let warnings = samples
        .iter()
        .filter(|sample| sample.kept_s < MIN_STEADY_SAMPLE_S)
        .map(|sample| EnrollmentWarning {
            code: WarningCode::LittleSteadyWalking,
            message: format!(
                "`{}` holds {:.1} s of steady forward walking of {:.1} s ({}); {}",
                sample.name,
                sample.kept_s,
                sample.kept_s + sample.dropped_s,
                dropped_summary(sample, frame_rate_hz),
                if sample.kept.is_empty() {
                    "it does not contribute to the model"
                } else {
                    "only that part is modelled"
                }
            ),
            sample: Some(sample.name.clone()),
        })
        .collect();
    EnrollmentReport {
        frame_rate_hz,
        steady_walking_only: true,
        samples,
        warnings,
    }
}

/// The stretches that train the model, as `(walk index, motion)` in walk order.
pub fn training_pieces<'a>(
    walks: &[TrainingWalk<'a>],
    report: &EnrollmentReport,
) -> Result<Vec<(usize, Cow<'a, Motion>)>, ModelError> {
    let mut pieces = Vec::new();
    for (index, (walk, sample)) in walks.iter().zip(&report.samples).enumerate() {
        for &range in &sample.kept {
            if range.start == 0 && range.end == walk.motion.frames() {
                pieces.push((index, Cow::Borrowed(walk.motion)));
                continue;
            }
            let motion = crop(walk.motion, range).ok_or_else(|| {
                ModelError::Invalid(format!(
                    "`{}`: frames {}..{} are outside the walk",
                    walk.name, range.start, range.end
                ))
            })?;
            pieces.push((index, Cow::Owned(motion)));
        }
    }
    if pieces.is_empty() {
        return Err(ModelError::NoWalks);
    }
    Ok(pieces)
}
