//! The enrollment report kept with a model: per sample, which frames were modelled and which were
//! dropped and why, and the warnings raised at enrollment; with the bounds an imported report must
//! respect.

use super::error::ModelError;
use serde::{Deserialize, Serialize};

/// Most samples a report may describe.
pub const MAX_REPORT_SAMPLES: usize = 4096;
/// Most kept or dropped ranges per sample.
pub const MAX_RANGES_PER_SAMPLE: usize = 4096;
/// Most warnings a report may carry.
pub const MAX_WARNINGS: usize = 1024;
/// Longest warning message.
const MAX_MESSAGE_CHARS: usize = 1000;
/// Longest sample name.
const MAX_NAME_CHARS: usize = 256;
/// Most frames of one sample.
const MAX_SAMPLE_FRAMES: usize = 10_000_000;

/// Frames `start..end` (0-based, end exclusive) of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameRange {
    /// First frame.
    pub start: usize,
    /// One past the last frame.
    pub end: usize,
}

impl FrameRange {
    /// Frames in the range.
    pub fn len(&self) -> usize {
        self.end.saturating_sub(self.start)
    }

    /// Whether the range holds no frame.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Why frames were not modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DropReason {
    /// Standing, stopping or too slow to be walking.
    Standing,
    /// Walking backward.
    Backward,
    /// Stepping sideways.
    Sideways,
    /// Turning.
    Turning,
    /// The feet do not alternate between standing and swinging.
    Irregular,
    /// Steady walking shorter than a gait cycle between other motion.
    ShortStretch,
}

impl DropReason {
    /// The reason in words.
    pub fn describe(self) -> &'static str {
        match self {
            DropReason::Standing => "standing or too slow",
            DropReason::Backward => "walking backward",
            DropReason::Sideways => "stepping sideways",
            DropReason::Turning => "turning",
            DropReason::Irregular => "no regular steps",
            DropReason::ShortStretch => "steady walking shorter than a gait cycle",
        }
    }
}

/// Frames that were not modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct DroppedRange {
    /// Which frames.
    #[serde(flatten)]
    pub range: FrameRange,
    /// Why.
    pub reason: DropReason,
}

/// What enrollment did with one sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleReport {
    /// The sample's name (walk name or sample id).
    pub name: String,
    /// Frames in the sample.
    pub frames: usize,
    /// Frames modelled, in order.
    pub kept: Vec<FrameRange>,
    /// Frames not modelled, in order, with why.
    pub dropped: Vec<DroppedRange>,
    /// Seconds modelled.
    pub kept_s: f64,
    /// Seconds not modelled.
    pub dropped_s: f64,
}

impl SampleReport {
    /// Frames modelled.
    pub fn kept_frames(&self) -> usize {
        self.kept.iter().map(FrameRange::len).sum()
    }
}

/// What a warning is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WarningCode {
    /// The model accepts other people's walks more readily than a model of steady walking does.
    BroadModel,
    /// A sample's gait does not fit the subject's other samples (another person's walk?).
    WalkMismatch,
    /// A sample, or the whole enrollment, holds little steady walking.
    LittleSteadyWalking,
}

/// A finding at enrollment that the enroller should look at.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnrollmentWarning {
    /// What kind of finding.
    pub code: WarningCode,
    /// One sentence for people.
    pub message: String,
    /// The sample concerned, if one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample: Option<String>,
}

/// What enrollment modelled and what it found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnrollmentReport {
    /// Frame rate of the samples (the model's), Hz.
    pub frame_rate_hz: f64,
    /// Whether the model was trained on the steady walking only (otherwise on whole samples).
    pub steady_walking_only: bool,
    /// Per sample, in upload order.
    pub samples: Vec<SampleReport>,
    /// Findings, possibly none.
    pub warnings: Vec<EnrollmentWarning>,
}

fn bad(field: impl std::fmt::Display, reason: impl std::fmt::Display) -> ModelError {
    ModelError::Invalid(format!("enrollment.{field}: {reason}"))
}

fn check_text(field: &str, text: &str, max: usize) -> Result<(), ModelError> {
    if text.chars().count() > max || text.chars().any(char::is_control) {
        return Err(bad(field, format!("at most {max} printable characters")));
    }
    Ok(())
}

fn check_ranges(
    field: &str,
    ranges: impl Iterator<Item = FrameRange>,
    frames: usize,
) -> Result<(), ModelError> {
    let mut previous_end = 0;
    for (i, range) in ranges.enumerate() {
        if i >= MAX_RANGES_PER_SAMPLE {
            return Err(bad(
                field,
                format!("more than {MAX_RANGES_PER_SAMPLE} ranges"),
            ));
        }
        if range.start < previous_end || range.start >= range.end || range.end > frames {
            return Err(bad(
                format!("{field}[{i}]"),
                format!(
                    "{}..{} is not an ordered range within the sample's {frames} frames",
                    range.start, range.end
                ),
            ));
        }
        previous_end = range.end;
    }
    Ok(())
}

impl EnrollmentReport {
    /// Frames modelled over all samples.
    pub fn kept_frames(&self) -> usize {
        self.samples.iter().map(SampleReport::kept_frames).sum()
    }

    /// Stretches modelled over all samples (the HMM's training sequences).
    pub fn kept_ranges(&self) -> usize {
        self.samples.iter().map(|s| s.kept.len()).sum()
    }

    /// Checks sizes, ranges and numbers; the error names the field at fault.
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(self.frame_rate_hz.is_finite() && (1.0..=10_000.0).contains(&self.frame_rate_hz)) {
            return Err(bad("frame_rate_hz", "between 1 and 10000"));
        }
        if self.samples.len() > MAX_REPORT_SAMPLES {
            return Err(bad("samples", format!("at most {MAX_REPORT_SAMPLES}")));
        }
        if self.warnings.len() > MAX_WARNINGS {
            return Err(bad("warnings", format!("at most {MAX_WARNINGS}")));
        }
        for (i, sample) in self.samples.iter().enumerate() {
            let field = format!("samples[{i}]");
            check_text(&format!("{field}.name"), &sample.name, MAX_NAME_CHARS)?;
            if sample.frames > MAX_SAMPLE_FRAMES {
                return Err(bad(
                    format!("{field}.frames"),
                    format!("at most {MAX_SAMPLE_FRAMES}"),
                ));
            }
            check_ranges(
                &format!("{field}.kept"),
                sample.kept.iter().copied(),
                sample.frames,
            )?;
            check_ranges(
                &format!("{field}.dropped"),
                sample.dropped.iter().map(|d| d.range),
                sample.frames,
            )?;
            let dropped: usize = sample.dropped.iter().map(|d| d.range.len()).sum();
            if sample.kept_frames() + dropped != sample.frames {
                return Err(bad(
                    &field,
                    "kept and dropped frames do not add up to its frames",
                ));
            }
            for (name, seconds, frames) in [
                ("kept_s", sample.kept_s, sample.kept_frames()),
                ("dropped_s", sample.dropped_s, dropped),
            ] {
                let expected = frames as f64 / self.frame_rate_hz;
                if !(seconds.is_finite() && (seconds - expected).abs() <= 1e-6 * expected.max(1.0))
                {
                    return Err(bad(
                        format!("{field}.{name}"),
                        format!("{seconds} is not {expected}"),
                    ));
                }
            }
        }
        for (i, warning) in self.warnings.iter().enumerate() {
            check_text(
                &format!("warnings[{i}].message"),
                &warning.message,
                MAX_MESSAGE_CHARS,
            )?;
            if let Some(sample) = &warning.sample {
                check_text(&format!("warnings[{i}].sample"), sample, MAX_NAME_CHARS)?;
            }
        }
        Ok(())
    }
}

/// A sample's report from its kept and dropped ranges.
pub fn sample_report(
    name: &str,
    frames: usize,
    kept: Vec<FrameRange>,
    dropped: Vec<DroppedRange>,
    frame_rate_hz: f64,
) -> SampleReport {
    let kept_frames: usize = kept.iter().map(FrameRange::len).sum();
    let dropped_frames: usize = dropped.iter().map(|d| d.range.len()).sum();
    SampleReport {
        name: name.to_string(),
        frames,
        kept,
        dropped,
        kept_s: kept_frames as f64 / frame_rate_hz,
        dropped_s: dropped_frames as f64 / frame_rate_hz,
    }
}
