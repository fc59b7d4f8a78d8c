//! Strict BVH reader: the hierarchy and frames, every error with its line and column, every size bounded.
//!
//! The header is read word by word (so `{` may share a line with a name, as some exporters write);
//! after `Frame Time:` each non-blank line is one frame of exactly as many numbers as there are
//! channels. Limits come from [`ReadOptions`]: input size, line length, joints, channels per frame
//! and frames (the `Frames:` count is checked before anything is allocated for it).

use super::frames::read_frames;
use super::hierarchy::{Bvh, BvhChannel, BvhJoint};
use super::words::{Word, Words};
use crate::mocap::error::{ParseError, ParseErrorKind};
use crate::mocap::lines::{LineReader, truncate_for_message};
use crate::mocap::options::ReadOptions;
use nalgebra::Vector3;
use std::collections::HashSet;
use std::io::BufRead;

/// Shortest frame time accepted (1 MHz): shorter is no capture, and its rate would overflow.
const MIN_FRAME_TIME_S: f64 = 1e-6;
/// Longest frame time accepted.
const MAX_FRAME_TIME_S: f64 = 60.0;

/// Parses BVH text from any buffered reader.
pub fn parse_bvh<R: BufRead>(reader: R, options: &ReadOptions) -> Result<Bvh, ParseError> {
    let mut words = Words::new(LineReader::new(reader, options));
    let joints = read_hierarchy(&mut words, options)?;
    words.expect("MOTION")?;
    words.expect("Frames:")?;
    let frames_word = words.take("the frame count")?;
    let frames = match frames_word.text.parse::<u64>() {
        Ok(0) => return Err(frames_word.error(ParseErrorKind::NoFrames)),
        Ok(n) if n > options.max_frames as u64 => {
            return Err(frames_word.error(ParseErrorKind::TooManyFrames {
                limit: options.max_frames,
            }));
        }
        Ok(n) => n as usize,
        Err(_) => return Err(frames_word.unexpected("a whole number of frames")),
    };
    words.expect("Frame")?;
    words.expect("Time:")?;
    let time_word = words.take("the frame time")?;
    let frame_time_s =
        crate::mocap::lines::parse_number(&time_word.text, || "the frame time".to_string())
            .map_err(|kind| time_word.error(kind))?;
    if !(MIN_FRAME_TIME_S..=MAX_FRAME_TIME_S).contains(&frame_time_s) {
        return Err(time_word.unexpected("a frame time between 1 µs and 60 s"));
    }
    if let Some(extra) = words.rest_of_line() {
        return Err(extra.unexpected("the end of the line after the frame time"));
    }
    let read = read_frames(&mut words.lines, &joints, frames, options)?;
    Ok(Bvh {
        joints,
        frame_time_s,
        frames: read.frames,
        values: read.values,
        first_frame_line: read.first_line,
        warnings: read.warnings,
    })
}

/// Parses BVH text held in a string, with the default limits.
pub fn parse_bvh_str(text: &str) -> Result<Bvh, ParseError> {
    parse_bvh(text.as_bytes(), &ReadOptions::default())
}

/// Reads `HIERARCHY`, the `ROOT` and its joints, without recursion (depth is bounded by the joint limit).
fn read_hierarchy<R: BufRead>(
    words: &mut Words<R>,
    options: &ReadOptions,
) -> Result<Vec<BvhJoint>, ParseError> {
    words.expect("HIERARCHY")?;
    let root = words.expect("ROOT")?;
    let mut hierarchy = Hierarchy {
        joints: Vec::new(),
        names: HashSet::new(),
        channels: 0,
        options,
    };
    hierarchy.open_joint(words, &root, None)?;
    let mut open = vec![0usize];
    while let Some(&current) = open.last() {
        let word = words.take("`JOINT`, `End Site` or `}`")?;
        if word.text == "}" {
            open.pop();
        } else if word.is("JOINT") {
            let index = hierarchy.open_joint(words, &word, Some(current))?;
            open.push(index);
        } else if word.is("End") {
            words.expect("Site")?;
            words.expect("{")?;
            let offset = read_offset(words)?;
            words.expect("}")?;
            if hierarchy.joints[current].end_site.replace(offset).is_some() {
                return Err(word.error(ParseErrorKind::DuplicateKeyword {
                    keyword: format!("End Site of `{}`", hierarchy.joints[current].name),
                }));
            }
        } else {
            return Err(word.unexpected("`JOINT`, `End Site` or `}`"));
        }
    }
    Ok(hierarchy.joints)
}

struct Hierarchy<'a> {
    joints: Vec<BvhJoint>,
    names: HashSet<String>,
    channels: usize,
    options: &'a ReadOptions,
}

impl Hierarchy<'_> {
    /// Reads `name { OFFSET x y z CHANNELS n …` after `keyword` (`ROOT` or `JOINT`).
    fn open_joint<R: BufRead>(
        &mut self,
        words: &mut Words<R>,
        keyword: &Word,
        parent: Option<usize>,
    ) -> Result<usize, ParseError> {
        if self.joints.len() >= self.options.max_joints {
            return Err(keyword.error(ParseErrorKind::TooManyJoints {
                limit: self.options.max_joints,
            }));
        }
        let name_word = words.take("a joint name")?;
        if name_word.text == "{" || name_word.text == "}" {
            return Err(name_word.unexpected("a joint name"));
        }
        // `root` names the root segment of the skeleton a BVH becomes, as in an ASF.
        let reserved = parent.is_some() && name_word.text.eq_ignore_ascii_case("root");
        if reserved || !self.names.insert(name_word.text.clone()) {
            return Err(name_word.error(ParseErrorKind::DuplicateBone {
                name: truncate_for_message(&name_word.text),
            }));
        }
        words.expect("{")?;
        let offset = read_offset(words)?;
        let channels_word = words.expect("CHANNELS")?;
        let (_, count) = words.count("the channel count", 6)?;
        let mut channels = Vec::with_capacity(count);
        for _ in 0..count {
            let word = words.take("a channel name")?;
            let channel = BvhChannel::parse(&word.text).ok_or_else(|| {
                word.error(ParseErrorKind::UnknownChannel {
                    token: truncate_for_message(&word.text),
                })
            })?;
            channels.push(channel);
        }
        if let Some(reason) = channel_problem(&channels, parent.is_none()) {
            return Err(channels_word.error(ParseErrorKind::BadChannels {
                joint: truncate_for_message(&name_word.text),
                reason,
            }));
        }
        if self.channels + count > self.options.max_channels {
            return Err(channels_word.error(ParseErrorKind::TooManyChannels {
                limit: self.options.max_channels,
            }));
        }
        self.joints.push(BvhJoint {
            name: name_word.text,
            parent,
            offset,
            first_channel: self.channels,
            channels,
            end_site: None,
        });
        self.channels += count;
        Ok(self.joints.len() - 1)
    }
}

/// Why a joint's channels cannot drive a rig: the root translates and rotates about all three
/// axes; other joints only rotate; no axis twice.
fn channel_problem(channels: &[BvhChannel], root: bool) -> Option<String> {
    let mut seen = HashSet::new();
    if let Some(repeated) = channels.iter().find(|c| !seen.insert(**c)) {
        return Some(format!("channel `{}` is listed twice", repeated.as_str()));
    }
    let positions = channels
        .iter()
        .filter(|c| matches!(c, BvhChannel::Position(_)))
        .count();
    if root && (positions != 3 || channels.len() != 6) {
        return Some(
            "the root needs six channels: X, Y and Z position and X, Y and Z rotation".into(),
        );
    }
    if !root && positions > 0 {
        return Some("only the root may have position channels".into());
    }
    None
}

fn read_offset<R: BufRead>(words: &mut Words<R>) -> Result<Vector3<f64>, ParseError> {
    words.expect("OFFSET")?;
    Ok(Vector3::new(
        words.number("OFFSET x")?,
        words.number("OFFSET y")?,
        words.number("OFFSET z")?,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "HIERARCHY\nROOT hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n JOINT leg\n {\n  OFFSET 0 -1 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n1 2 3 0 0 0 90 0 0\n";

    #[test]
    fn reads_and_poses_a_small_file() {
        let bvh = parse_bvh_str(SMALL).unwrap();
        assert_eq!(bvh.joints.len(), 2);
        assert_eq!(bvh.channel_count(), 9);
        let pose = bvh.pose(0).unwrap();
        assert_eq!(pose.joints[0], Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(pose.joints[1], Vector3::new(1.0, 1.0, 3.0));
        // 90 degrees about z turns (0, -1, 0) into (1, 0, 0).
        let end = pose.end_sites[1].unwrap();
        assert!((end - Vector3::new(2.0, 1.0, 3.0)).norm() < 1e-12);
    }

    #[test]
    fn errors_name_line_and_column() {
        let broken = SMALL.replace("Yposition", "Wposition");
        let error = parse_bvh_str(&broken).unwrap_err();
        assert_eq!((error.line, error.column), (5, Some(23)), "{error}");
        assert_eq!(error.kind.code(), "unknown-channel");
        let short = SMALL.replace("90 0 0", "90 0");
        let error = parse_bvh_str(&short).unwrap_err();
        assert_eq!(error.kind.code(), "wrong-count", "{error}");
        assert_eq!(error.line, 19);
    }
}
