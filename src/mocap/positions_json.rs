//! Joint positions as JSON (one document) or NDJSON (a header line, then one line per frame).
//!
//! Document: `{"fps": 120, "units": "m", "up": "y", "joints": [names], "parents": [index or -1],
//! "frames": [[[x, y, z] per joint] per frame]}`. NDJSON: the same object without `frames` (and with
//! `"frame_count"`) on the first line, then one `[[x, y, z], …]` line per frame. Joints follow
//! [`Kinematics`]: `root` first, then one joint per bone placed at the bone's *end* (the joint called
//! `ltibia` is the left ankle). Positions are metres, Y-up, printed to the micrometre.

use super::kinematics::Kinematics;
use super::motion::{Motion, MotionLayout};
use super::skeleton::{AngleUnit, Skeleton};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::{self, Write};

/// The two layouts of the positions export.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PositionsFormat {
    /// One JSON document.
    Json,
    /// Newline-delimited JSON: header line, then one line per frame.
    Ndjson,
}

/// A whole positions document, as read back by tests and notebooks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PositionsDocument {
    /// Frames per second.
    pub fps: f64,
    /// Length unit (`m`).
    pub units: String,
    /// Up axis (`y`).
    pub up: String,
    /// Joint names.
    pub joints: Vec<String>,
    /// Parent joint index, -1 for the root.
    pub parents: Vec<i64>,
    /// `frames[f][j] = [x, y, z]`.
    pub frames: Vec<Vec<[f64; 3]>>,
}

/// Streams joint positions as JSON or NDJSON.
pub struct PositionsWriter<W> {
    out: W,
    kinematics: Kinematics,
    layout_width: usize,
    angle_unit: AngleUnit,
    format: PositionsFormat,
    written: usize,
    line: String,
}

impl<W: Write> PositionsWriter<W> {
    /// Writes the header; `frame_count` is announced in the NDJSON header line only.
    pub fn new(
        mut out: W,
        skeleton: &Skeleton,
        layout: &MotionLayout,
        angle_unit: AngleUnit,
        frame_rate_hz: f64,
        frame_count: usize,
        format: PositionsFormat,
    ) -> io::Result<Self> {
        let kinematics = Kinematics::new(skeleton, layout);
        let names = serde_json::to_string(kinematics.joint_names()).map_err(io::Error::other)?;
        let parents: Vec<i64> = kinematics
            .parents()
            .iter()
            .map(|p| p.map_or(-1, |p| p as i64))
            .collect();
        let parents = serde_json::to_string(&parents).map_err(io::Error::other)?;
        let head = format!(
            "{{\"fps\":{frame_rate_hz},\"units\":\"m\",\"up\":\"y\",\"joints\":{names},\"parents\":{parents}"
        );
        match format {
            PositionsFormat::Json => write!(out, "{head},\"frames\":[")?,
            PositionsFormat::Ndjson => writeln!(out, "{head},\"frame_count\":{frame_count}}}")?,
        }
        Ok(PositionsWriter {
            out,
            kinematics,
            layout_width: layout.width(),
            angle_unit,
            format,
            written: 0,
            line: String::with_capacity(4096),
        })
    }

    /// Poses one frame of Acclaim values and writes its joint positions.
    pub fn write_frame(&mut self, values: &[f64]) -> io::Result<()> {
        if values.len() != self.layout_width {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "frame has {} values, layout needs {}",
                    values.len(),
                    self.layout_width
                ),
            ));
        }
        let pose = self.kinematics.pose(values, self.angle_unit);
        self.line.clear();
        if self.format == PositionsFormat::Json && self.written > 0 {
            self.line.push(',');
        }
        self.line.push('[');
        for (index, p) in pose.positions.iter().enumerate() {
            if index > 0 {
                self.line.push(',');
            }
            let c = |v: f64| if v.abs() < 5e-7 { 0.0 } else { v };
            let _ = write!(self.line, "[{:.6},{:.6},{:.6}]", c(p.x), c(p.y), c(p.z));
        }
        self.line.push(']');
        if self.format == PositionsFormat::Ndjson {
            self.line.push('\n');
        }
        self.out.write_all(self.line.as_bytes())?;
        self.written += 1;
        Ok(())
    }

    /// Closes the document, flushes and returns the inner writer.
    pub fn finish(mut self) -> io::Result<W> {
        if self.format == PositionsFormat::Json {
            writeln!(self.out, "]}}")?;
        }
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Writes a whole motion's joint positions.
pub fn write_positions<W: Write>(
    skeleton: &Skeleton,
    motion: &Motion,
    format: PositionsFormat,
    out: W,
) -> io::Result<W> {
    let mut writer = PositionsWriter::new(
        out,
        skeleton,
        &motion.layout,
        motion.angle_unit,
        motion.frame_rate_hz,
        motion.frames(),
        format,
    )?;
    for frame in motion.iter_frames() {
        writer.write_frame(frame)?;
    }
    writer.finish()
}
