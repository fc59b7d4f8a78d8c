//! AMC writer: frames out one at a time, values printed so they read back bit-identical.

use super::motion::{Motion, MotionLayout};
use super::skeleton::AngleUnit;
use std::fmt::Write as _;
use std::io::{self, Write};

/// Writes an AMC header and then frames, so a motion can be streamed as it is produced.
pub struct AmcWriter<W> {
    out: W,
    layout: MotionLayout,
    line: String,
}

impl<W: Write> AmcWriter<W> {
    /// Writes the header (`comments` as `#` lines, `:FULLY-SPECIFIED`, the angle unit).
    pub fn new(
        mut out: W,
        layout: MotionLayout,
        angle_unit: AngleUnit,
        comments: &[String],
    ) -> io::Result<Self> {
        for comment in comments {
            writeln!(out, "#{comment}")?;
        }
        writeln!(out, ":FULLY-SPECIFIED")?;
        match angle_unit {
            AngleUnit::Degrees => writeln!(out, ":DEGREES")?,
            AngleUnit::Radians => writeln!(out, ":RADIANS")?,
        }
        Ok(AmcWriter {
            out,
            layout,
            line: String::with_capacity(1024),
        })
    }

    /// Writes one frame with its number; `values` follow the writer's layout.
    pub fn write_frame(&mut self, number: u64, values: &[f64]) -> io::Result<()> {
        if values.len() != self.layout.width() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "frame has {} values, layout needs {}",
                    values.len(),
                    self.layout.width()
                ),
            ));
        }
        self.line.clear();
        let _ = writeln!(self.line, "{number}");
        for &index in &self.layout.line_order {
            let segment = &self.layout.segments[index];
            self.line.push_str(&segment.name);
            for value in &values[segment.offset..segment.offset + segment.dofs.len()] {
                self.line.push(' ');
                push_value(&mut self.line, *value);
            }
            self.line.push('\n');
        }
        self.out.write_all(self.line.as_bytes())
    }

    /// Flushes and returns the inner writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Writes a whole motion as AMC.
pub fn write_amc<W: Write>(motion: &Motion, out: W) -> io::Result<W> {
    let mut writer = AmcWriter::new(
        out,
        motion.layout.clone(),
        motion.angle_unit,
        &motion.comments,
    )?;
    for (index, frame) in motion.iter_frames().enumerate() {
        writer.write_frame(motion.first_frame + index as u64, frame)?;
    }
    writer.finish()
}

/// Appends the shortest text that parses back to exactly `value`.
fn push_value(line: &mut String, value: f64) {
    let magnitude = value.abs();
    if magnitude == 0.0 || (1e-5..1e16).contains(&magnitude) {
        let _ = write!(line, "{value}");
    } else {
        let _ = write!(line, "{value:e}");
    }
}
