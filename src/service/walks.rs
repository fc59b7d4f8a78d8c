//! Uploaded walks: bytes (plain or gzip) to a checked skeleton and motion, with a quality report.

use super::error::ServiceError;
use crate::features::FeatureLayout;
use crate::mocap::{Motion, ReadOptions, Skeleton, maybe_decompress, parse_amc, parse_asf};
use serde::Serialize;

/// Limits on uploaded walks.
#[derive(Debug, Clone)]
pub struct WalkLimits {
    /// Reader limits (bytes after decompression, line length, frames).
    pub read: ReadOptions,
    /// Fewest frames a walk may have (the quality gate).
    pub min_frames: usize,
    /// Frame rate assumed for uploads (AMC stores none).
    pub frame_rate_hz: f64,
}

impl Default for WalkLimits {
    fn default() -> Self {
        WalkLimits {
            read: ReadOptions::default()
                .max_input_bytes(64 * 1024 * 1024)
                .max_frames(100_000),
            min_frames: 60,
            frame_rate_hz: crate::mocap::CMU_FRAME_RATE_HZ,
        }
    }
}

/// What the service thinks of an uploaded walk.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct Quality {
    /// Frames read.
    pub frames: usize,
    /// Duration in seconds at the assumed frame rate.
    pub duration_s: f64,
    /// The frame rate assumed.
    pub frame_rate_hz: f64,
    /// Joint-angle channels in the walk.
    pub channels: usize,
    /// Whether the channels match the subject's other samples (or the model's).
    pub layout_ok: bool,
    /// What the reader accepted but the caller should know.
    pub warnings: Vec<String>,
}

/// A parsed walk.
#[derive(Debug, Clone)]
pub struct Walk {
    /// The skeleton.
    pub skeleton: Skeleton,
    /// The motion.
    pub motion: Motion,
    /// Its joint-angle layout.
    pub layout: FeatureLayout,
}

fn upload_error(part: &str, error: crate::mocap::ParseError) -> ServiceError {
    ServiceError::Upload {
        part: part.to_string(),
        error: Box::new(error.in_source(part)),
    }
}

fn io_error(part: &str, error: std::io::Error) -> ServiceError {
    upload_error(
        part,
        crate::mocap::ParseError::at_line(0, crate::mocap::ParseErrorKind::Io(error.to_string())),
    )
}

/// Parses an ASF upload.
pub fn read_skeleton(bytes: &[u8], limits: &WalkLimits) -> Result<Skeleton, ServiceError> {
    let reader = maybe_decompress(bytes).map_err(|e| io_error("asf", e))?;
    parse_asf(reader, &limits.read).map_err(|e| upload_error("asf", e))
}

/// Parses an AMC upload against `skeleton`, then applies the quality gate.
pub fn read_walk(
    skeleton: Skeleton,
    amc: &[u8],
    limits: &WalkLimits,
) -> Result<Walk, ServiceError> {
    let reader = maybe_decompress(amc).map_err(|e| io_error("amc", e))?;
    let mut motion =
        parse_amc(reader, &skeleton, &limits.read).map_err(|e| upload_error("amc", e))?;
    motion.frame_rate_hz = limits.frame_rate_hz;
    if motion.frames() < limits.min_frames {
        return Err(ServiceError::QualityGate {
            code: "too-short",
            reason: format!(
                "the walk has {} frames; at least {} are needed",
                motion.frames(),
                limits.min_frames
            ),
        });
    }
    let layout = FeatureLayout::joint_angles(&skeleton);
    if layout.is_empty() {
        return Err(ServiceError::QualityGate {
            code: "no-joint-angles",
            reason: "the skeleton has no rotational joints".into(),
        });
    }
    Ok(Walk {
        skeleton,
        motion,
        layout,
    })
}

/// The quality report of a walk, compared against `expected` channels when known.
pub fn quality(walk: &Walk, expected: Option<&FeatureLayout>) -> Quality {
    let mut warnings: Vec<String> = walk
        .motion
        .warnings
        .iter()
        .map(|w| format!("line {}: {}", w.line, w.message))
        .collect();
    let layout_ok = expected.is_none_or(|layout| layout == &walk.layout);
    if !layout_ok {
        warnings.push("the joint channels differ from the subject's other samples".into());
    }
    if walk.motion.duration_s() < 2.0 {
        warnings.push("shorter than 2 s: fewer than two gait cycles".into());
    }
    Quality {
        frames: walk.motion.frames(),
        duration_s: walk.motion.duration_s(),
        frame_rate_hz: walk.motion.frame_rate_hz,
        channels: walk.layout.len(),
        layout_ok,
        warnings,
    }
}
