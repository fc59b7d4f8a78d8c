//! A BVH file as read: the joint hierarchy, its channels, and the frames of channel values.

use crate::mocap::{ReadWarning, axis_rotation};
use nalgebra::{Matrix3, Vector3};

/// One channel of a BVH joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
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
    /// Frame-major channel values.
    pub(super) values: Vec<f64>,
    /// 1-based line of the first frame.
    pub first_frame_line: usize,
    /// What the reader accepted but the caller should know about.
    pub warnings: Vec<ReadWarning>,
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

impl BvhChannel {
    /// The channel's name as BVH writes it, e.g. `Zrotation`.
    pub fn as_str(self) -> &'static str {
        match self {
            BvhChannel::Position(0) => "Xposition",
            BvhChannel::Position(1) => "Yposition",
            BvhChannel::Position(_) => "Zposition",
            BvhChannel::Rotation(0) => "Xrotation",
            BvhChannel::Rotation(1) => "Yrotation",
            BvhChannel::Rotation(_) => "Zrotation",
        }
    }

    /// Parses a channel name, case-insensitively.
    pub fn parse(token: &str) -> Option<BvhChannel> {
        let channel = match token.to_ascii_lowercase().as_str() {
            "xposition" => BvhChannel::Position(0),
            "yposition" => BvhChannel::Position(1),
            "zposition" => BvhChannel::Position(2),
            "xrotation" => BvhChannel::Rotation(0),
            "yrotation" => BvhChannel::Rotation(1),
            "zrotation" => BvhChannel::Rotation(2),
            _ => return None,
        };
        Some(channel)
    }
}
