//! BVH reader: enough of the format to read our own files (and ordinary ones) back and pose them.

use super::error::BvhError;
use crate::mocap::axis_rotation;
use nalgebra::{Matrix3, Vector3};

/// One channel of a BVH joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BvhChannel {
    /// Translation along axis 0, 1 or 2.
    Position(usize),
    /// Rotation about axis 0, 1 or 2, in degrees.
    Rotation(usize),
}

/// One `ROOT` or `JOINT` of a BVH hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct BvhJoint {
    /// Joint name.
    pub name: String,
    /// Parent joint index (`None` for the root).
    pub parent: Option<usize>,
    /// `OFFSET` from the parent joint, in the parent's frame.
    pub offset: Vector3<f64>,
    /// Channels in file order.
    pub channels: Vec<BvhChannel>,
    /// Index of the joint's first channel in a frame.
    pub first_channel: usize,
    /// `End Site` offset, when the joint has one.
    pub end_site: Option<Vector3<f64>>,
}

/// A parsed BVH file: hierarchy and frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    /// Joints in file (depth-first) order.
    pub joints: Vec<BvhJoint>,
    /// Seconds per frame.
    pub frame_time_s: f64,
    /// Number of frames.
    pub frames: usize,
    values: Vec<f64>,
}

/// Joint positions of one posed frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BvhPose {
    /// Position of each joint, in file units.
    pub joints: Vec<Vector3<f64>>,
    /// Position of each joint's `End Site`, when it has one.
    pub end_sites: Vec<Option<Vector3<f64>>>,
}

impl Bvh {
    /// Channels per frame.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// The values of frame `index`, or `None` past the end.
    pub fn frame(&self, index: usize) -> Option<&[f64]> {
        let width = self.channel_count();
        self.values.get(index * width..(index + 1) * width)
    }

    /// The index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Poses frame `index`: a joint's rotation is its channels composed left to right.
    pub fn pose(&self, index: usize) -> Option<BvhPose> {
        let frame = self.frame(index)?;
        let mut positions: Vec<Vector3<f64>> = Vec::with_capacity(self.joints.len());
        let mut rotations: Vec<Matrix3<f64>> = Vec::with_capacity(self.joints.len());
        let mut end_sites = Vec::with_capacity(self.joints.len());
        for joint in &self.joints {
            let mut translation = joint.offset;
            let mut local = Matrix3::identity();
            for (k, channel) in joint.channels.iter().enumerate() {
                let value = frame[joint.first_channel + k];
                match *channel {
                    BvhChannel::Position(axis) => translation[axis] += value,
                    BvhChannel::Rotation(axis) => {
                        local *= axis_rotation(axis, value.to_radians());
                    }
                }
            }
            let (position, rotation) = match joint.parent {
                Some(parent) => (
                    positions[parent] + rotations[parent] * translation,
                    rotations[parent] * local,
                ),
                None => (translation, local),
            };
            end_sites.push(joint.end_site.map(|offset| position + rotation * offset));
            positions.push(position);
            rotations.push(rotation);
        }
        Some(BvhPose {
            joints: positions,
            end_sites,
        })
    }
}

struct Tokens<'a> {
    items: Vec<(usize, &'a str)>,
    next: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        let items = text
            .lines()
            .enumerate()
            .flat_map(|(line, content)| content.split_whitespace().map(move |t| (line + 1, t)))
            .collect();
        Tokens { items, next: 0 }
    }

    fn line(&self) -> usize {
        self.items
            .get(self.next)
            .or(self.items.last())
            .map_or(1, |(line, _)| *line)
    }

    fn error(&self, message: impl Into<String>) -> BvhError {
        BvhError::Syntax {
            line: self.line(),
            message: message.into(),
        }
    }

    fn take(&mut self, what: &str) -> Result<&'a str, BvhError> {
        let token = self
            .items
            .get(self.next)
            .map(|(_, t)| *t)
            .ok_or_else(|| self.error(format!("unexpected end of file, expected {what}")))?;
        self.next += 1;
        Ok(token)
    }

    fn expect(&mut self, keyword: &str) -> Result<(), BvhError> {
        let token = self.take(keyword)?;
        if token.eq_ignore_ascii_case(keyword) {
            Ok(())
        } else {
            self.next -= 1;
            Err(self.error(format!("expected `{keyword}`, found `{token}`")))
        }
    }

    fn number(&mut self, what: &str) -> Result<f64, BvhError> {
        let token = self.take(what)?;
        token
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                self.next -= 1;
                self.error(format!("expected a number for {what}, found `{token}`"))
            })
    }

    fn peek(&self) -> Option<&'a str> {
        self.items.get(self.next).map(|(_, t)| *t)
    }
}

/// Parses BVH text.
pub fn parse_bvh_str(text: &str) -> Result<Bvh, BvhError> {
    let mut tokens = Tokens::new(text);
    tokens.expect("HIERARCHY")?;
    tokens.expect("ROOT")?;
    let mut joints = Vec::new();
    let mut channel_count = 0;
    parse_joint(&mut tokens, None, &mut joints, &mut channel_count)?;
    tokens.expect("MOTION")?;
    tokens.expect("Frames:")?;
    let frames_value = tokens.number("the frame count")?;
    if frames_value < 0.0 || frames_value.fract() != 0.0 {
        return Err(tokens.error("the frame count must be a whole number"));
    }
    let frames = frames_value as usize;
    tokens.expect("Frame")?;
    tokens.expect("Time:")?;
    let frame_time_s = tokens.number("the frame time")?;
    if frame_time_s <= 0.0 {
        return Err(tokens.error("the frame time must be positive"));
    }
    let expected = frames.saturating_mul(channel_count);
    let mut values = Vec::with_capacity(expected.min(1 << 24));
    while tokens.peek().is_some() {
        values.push(tokens.number("a channel value")?);
    }
    if values.len() != expected {
        return Err(BvhError::FrameWidth {
            expected,
            found: values.len(),
        });
    }
    Ok(Bvh {
        joints,
        frame_time_s,
        frames,
        values,
    })
}

fn parse_offset(tokens: &mut Tokens<'_>) -> Result<Vector3<f64>, BvhError> {
    tokens.expect("OFFSET")?;
    Ok(Vector3::new(
        tokens.number("OFFSET x")?,
        tokens.number("OFFSET y")?,
        tokens.number("OFFSET z")?,
    ))
}

fn parse_joint(
    tokens: &mut Tokens<'_>,
    parent: Option<usize>,
    joints: &mut Vec<BvhJoint>,
    channel_count: &mut usize,
) -> Result<(), BvhError> {
    let name = tokens.take("a joint name")?.to_string();
    tokens.expect("{")?;
    let offset = parse_offset(tokens)?;
    tokens.expect("CHANNELS")?;
    let count = tokens.number("the channel count")?;
    if !(0.0..=6.0).contains(&count) || count.fract() != 0.0 {
        return Err(tokens.error("the channel count must be 0 to 6"));
    }
    let mut channels = Vec::new();
    for _ in 0..count as usize {
        let token = tokens.take("a channel name")?;
        let channel = match token.to_ascii_lowercase().as_str() {
            "xposition" => BvhChannel::Position(0),
            "yposition" => BvhChannel::Position(1),
            "zposition" => BvhChannel::Position(2),
            "xrotation" => BvhChannel::Rotation(0),
            "yrotation" => BvhChannel::Rotation(1),
            "zrotation" => BvhChannel::Rotation(2),
            _ => {
                tokens.next -= 1;
                return Err(tokens.error(format!("unknown channel `{token}`")));
            }
        };
        channels.push(channel);
    }
    let index = joints.len();
    joints.push(BvhJoint {
        name,
        parent,
        offset,
        first_channel: *channel_count,
        channels,
        end_site: None,
    });
    *channel_count += count as usize;
    loop {
        match tokens.take("`JOINT`, `End Site` or `}`")? {
            "}" => return Ok(()),
            t if t.eq_ignore_ascii_case("JOINT") => {
                parse_joint(tokens, Some(index), joints, channel_count)?;
            }
            t if t.eq_ignore_ascii_case("End") => {
                tokens.expect("Site")?;
                tokens.expect("{")?;
                joints[index].end_site = Some(parse_offset(tokens)?);
                tokens.expect("}")?;
            }
            other => {
                tokens.next -= 1;
                return Err(tokens.error(format!(
                    "expected `JOINT`, `End Site` or `}}`, found `{other}`"
                )));
            }
        }
    }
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
    fn errors_name_the_line() {
        let broken = SMALL.replace("Yposition", "Wposition");
        let error = parse_bvh_str(&broken).unwrap_err().to_string();
        assert!(error.starts_with("line 5:"), "{error}");
        assert!(error.contains("Wposition"), "{error}");
        let short = SMALL.replace("90 0 0", "90 0");
        assert!(matches!(
            parse_bvh_str(&short),
            Err(BvhError::FrameWidth { .. })
        ));
    }
}
