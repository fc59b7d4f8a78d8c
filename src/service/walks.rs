//! Uploaded walks: bytes (AMC with its ASF, or BVH; plain or gzip) to a checked skeleton and
//! motion, with a quality report.

use super::error::ServiceError;
use crate::features::FeatureLayout;
use crate::mocap::bvh::parse_bvh;
use crate::mocap::{
    Motion, ParseErrorKind, ReadOptions, Skeleton, looks_like_bvh, maybe_decompress, parse_amc,
    parse_asf,
};
use serde::Serialize;
use std::io::{BufRead, Read};

/// Largest absolute channel value of an uploaded walk (degrees, or the skeleton's length unit):
/// anything beyond is not a human motion, and would only push scores towards overflow.
pub const MAX_ABS_CHANNEL_VALUE: f64 = 1e5;

/// Limits on uploaded walks.
#[derive(Debug, Clone)]
pub struct WalkLimits {
    /// Reader limits per file (bytes after decompression, line length, frames).
    pub read: ReadOptions,
    /// Bytes all the files of one request may decompress to, together.
    pub max_request_bytes: u64,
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
            max_request_bytes: 128 * 1024 * 1024,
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

/// What the files of one request may still decompress to.
#[derive(Debug, Clone)]
pub struct Budget {
    remaining: u64,
    total: u64,
}

impl Budget {
    /// The whole budget of one request.
    pub fn new(limits: &WalkLimits) -> Budget {
        Budget {
            remaining: limits.max_request_bytes,
            total: limits.max_request_bytes,
        }
    }

    /// Reader options for the next file: the per-file limit, or what is left if that is less.
    fn options(&self, limits: &WalkLimits) -> ReadOptions {
        let mut read = limits.read.clone();
        read.max_input_bytes = read.max_input_bytes.min(self.remaining);
        read
    }

    fn binds(&self, limits: &WalkLimits) -> bool {
        self.remaining < limits.read.max_input_bytes
    }

    fn too_large(&self) -> ServiceError {
        ServiceError::PayloadTooLarge(format!(
            "the request's files decompress to more than {} MiB together",
            self.total >> 20
        ))
    }
}

/// A reader that counts the bytes consumed from it.
struct Counting<'a, R> {
    inner: R,
    count: &'a mut u64,
}

impl<R: BufRead> Read for Counting<'_, R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        *self.count += n as u64;
        Ok(n)
    }
}

impl<R: BufRead> BufRead for Counting<'_, R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        self.inner.fill_buf()
    }

    fn consume(&mut self, amount: usize) {
        *self.count += amount as u64;
        self.inner.consume(amount);
    }
}

/// Runs `parse` on the decompressed bytes of `part` within the request's budget.
fn within_budget<T>(
    part: &str,
    bytes: &[u8],
    limits: &WalkLimits,
    budget: &mut Budget,
    parse: impl FnOnce(&mut dyn BufRead, &ReadOptions) -> Result<T, crate::mocap::ParseError>,
) -> Result<T, ServiceError> {
    let options = budget.options(limits);
    let mut reader = maybe_decompress(bytes).map_err(|e| io_error(part, e))?;
    let mut used = 0u64;
    let result = parse(
        &mut Counting {
            inner: &mut reader,
            count: &mut used,
        },
        &options,
    );
    budget.remaining = budget.remaining.saturating_sub(used);
    match result {
        Ok(value) => Ok(value),
        Err(error)
            if matches!(error.kind, ParseErrorKind::InputTooLarge { .. })
                && budget.binds(limits) =>
        {
            Err(budget.too_large())
        }
        Err(error) => Err(upload_error(part, error)),
    }
}

/// Parses an ASF upload.
pub fn read_skeleton(
    bytes: &[u8],
    limits: &WalkLimits,
    budget: &mut Budget,
) -> Result<Skeleton, ServiceError> {
    within_budget("asf", bytes, limits, budget, |reader, options| {
        parse_asf(reader, options)
    })
}

/// Parses an AMC upload against `skeleton` (no quality gate), refusing values beyond
/// [`MAX_ABS_CHANNEL_VALUE`].
pub fn read_motion(
    skeleton: &Skeleton,
    amc: &[u8],
    limits: &WalkLimits,
    budget: &mut Budget,
) -> Result<Motion, ServiceError> {
    let mut motion = within_budget("amc", amc, limits, budget, |reader, options| {
        parse_amc(reader, skeleton, options)
    })?;
    motion.frame_rate_hz = limits.frame_rate_hz;
    check_values(&motion)?;
    Ok(motion)
}

/// Whether an upload (plain or gzip) is BVH: its text starts with `HIERARCHY`.
pub fn is_bvh(bytes: &[u8]) -> bool {
    maybe_decompress(bytes)
        .and_then(|mut reader| Ok(looks_like_bvh(reader.fill_buf()?)))
        .unwrap_or(false)
}

/// Parses a walk upload of either format (no quality gate): BVH with the rig it carries (and its
/// own frame rate), or AMC against the `asf` part, which an AMC walk needs.
pub fn read_any_motion(
    asf: Option<&[u8]>,
    walk: &[u8],
    limits: &WalkLimits,
    budget: &mut Budget,
) -> Result<(Skeleton, Motion), ServiceError> {
    if is_bvh(walk) {
        let bvh = within_budget("bvh", walk, limits, budget, |reader, options| {
            parse_bvh(reader, options)
        })?;
        let capture = bvh.to_capture();
        check_values(&capture.motion)?;
        return Ok((capture.skeleton, capture.motion));
    }
    let asf = asf.ok_or_else(|| {
        ServiceError::invalid(
            "asf",
            "an AMC walk needs its `asf` part (a BVH walk carries its own skeleton)",
        )
    })?;
    let skeleton = read_skeleton(asf, limits, budget)?;
    let motion = read_motion(&skeleton, walk, limits, budget)?;
    Ok((skeleton, motion))
}

/// [`read_any_motion`], then the quality gate.
pub fn read_any_walk(
    asf: Option<&[u8]>,
    walk: &[u8],
    limits: &WalkLimits,
    budget: &mut Budget,
) -> Result<Walk, ServiceError> {
    let (skeleton, motion) = read_any_motion(asf, walk, limits, budget)?;
    gate(skeleton, motion, limits)
}

/// Refuses a motion with a value beyond [`MAX_ABS_CHANNEL_VALUE`].
fn check_values(motion: &Motion) -> Result<(), ServiceError> {
    let width = motion.layout.width().max(1);
    if let Some((index, value)) = motion
        .iter_frames()
        .flatten()
        .enumerate()
        .find(|(_, v)| v.abs() > MAX_ABS_CHANNEL_VALUE)
    {
        return Err(ServiceError::QualityGate {
            code: "implausible-values",
            reason: format!(
                "frame {} holds {value}, beyond the {MAX_ABS_CHANNEL_VALUE} a walk can have",
                motion.first_frame + (index / width) as u64
            ),
        });
    }
    Ok(())
}

/// Parses an AMC upload against `skeleton`, then applies the quality gate.
pub fn read_walk(
    skeleton: Skeleton,
    amc: &[u8],
    limits: &WalkLimits,
    budget: &mut Budget,
) -> Result<Walk, ServiceError> {
    let motion = read_motion(&skeleton, amc, limits, budget)?;
    gate(skeleton, motion, limits)
}

/// The quality gate: enough frames, and joint angles to compare.
fn gate(skeleton: Skeleton, motion: Motion, limits: &WalkLimits) -> Result<Walk, ServiceError> {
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

/// The SHA-256 (hex) of a motion's values, channel by channel and frame by frame: the same walk
/// gives the same digest whether it came plain or gzip-compressed, with other comments or line
/// endings.
pub fn content_sha256(motion: &Motion) -> String {
    use sha2::{Digest, Sha256};
    let mut hash = Sha256::new();
    hash.update((motion.layout.width() as u64).to_le_bytes());
    for value in motion.values() {
        hash.update(value.to_bits().to_le_bytes());
    }
    hash.finalize().iter().map(|b| format!("{b:02x}")).collect()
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
