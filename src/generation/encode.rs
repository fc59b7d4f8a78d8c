//! Writing a generated walk frame by frame as AMC, BVH or joint positions (JSON or NDJSON).

use super::generate::GeneratedWalk;
use crate::mocap::bvh::BvhWriter;
use crate::mocap::{AmcWriter, AngleUnit, PositionsFormat, PositionsWriter, Skeleton};
use std::io::{self, Write};

/// File format of an encoded walk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WalkEncoding {
    /// AMC for the subject's skeleton.
    Amc,
    /// BVH with the subject's hierarchy.
    Bvh,
    /// One JSON document of joint positions.
    Json,
    /// A header line, then one JSON line of joint positions per frame.
    Ndjson,
}

/// Streams `walk` into `out`; `comments` become the AMC header's `#` lines.
pub fn write_walk<W: Write>(
    out: W,
    walk: GeneratedWalk,
    skeleton: &Skeleton,
    encoding: WalkEncoding,
    comments: &[String],
) -> io::Result<()> {
    let (layout, rate, frames) = (walk.layout.clone(), walk.frame_rate_hz, walk.len());
    let bvh = |e: crate::mocap::bvh::BvhError| io::Error::other(e.to_string());
    match encoding {
        WalkEncoding::Amc => {
            let mut writer = AmcWriter::new(out, layout, AngleUnit::Degrees, comments)?;
            for (index, frame) in walk.enumerate() {
                writer.write_frame(index as u64 + 1, &frame)?;
            }
            writer.finish()?;
        }
        WalkEncoding::Bvh => {
            let mut writer =
                BvhWriter::new(out, skeleton, &layout, AngleUnit::Degrees, rate, frames)
                    .map_err(bvh)?;
            for frame in walk {
                writer.write_frame(&frame).map_err(bvh)?;
            }
            writer.finish().map_err(bvh)?;
        }
        WalkEncoding::Json | WalkEncoding::Ndjson => {
            let format = if encoding == WalkEncoding::Json {
                PositionsFormat::Json
            } else {
                PositionsFormat::Ndjson
            };
            let mut writer = PositionsWriter::new(
                out,
                skeleton,
                &layout,
                AngleUnit::Degrees,
                rate,
                frames,
                format,
            )?;
            for frame in walk {
                writer.write_frame(&frame)?;
            }
            writer.finish()?;
        }
    }
    Ok(())
}
