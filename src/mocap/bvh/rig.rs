//! A BVH hierarchy as an Acclaim skeleton (the rig) and its frames as a motion, so that
//! everything that takes an ASF and AMC (features, training, kinematics, the writers) takes BVH.
//!
//! At zero rotation every BVH joint frame is aligned with the world, so each joint becomes a bone
//! with axis 0 whose dofs are its rotation channels (reversed: BVH composes them left to right,
//! Acclaim lists the first-applied first). The bone reaches from the joint to where its children
//! start (its `End Site` for a leaf). A joint whose children start at different places becomes a
//! bone of length 0 and each child hangs on a dof-less bone `parent->child` carrying its offset;
//! so does a child of the root that does not start at the root. This is the inverse of
//! [`super::BvhWriter`]'s mapping, so our own files come back as the skeleton that wrote them.

use super::hierarchy::{Bvh, BvhChannel};
use super::t_pose::starts_with_t_pose;
use super::units::judge_length_unit;
use crate::mocap::{
    AngleUnit, AxisOrder, Bone, Dof, Motion, MotionLayout, ReadWarning, Root, Segment, Skeleton,
    Units,
};
use nalgebra::Vector3;
use std::collections::HashSet;

/// A BVH capture: the rig it carries and its motion.
#[derive(Debug, Clone, PartialEq)]
pub struct BvhCapture {
    /// The BVH hierarchy as an Acclaim skeleton.
    pub skeleton: Skeleton,
    /// The frames in the skeleton's layout (degrees, file length units).
    pub motion: Motion,
}

/// Offsets closer than this (in file units) count as the same place.
const SAME_PLACE: f64 = 1e-9;

impl Bvh {
    /// The rig and motion of this file; an added T-pose first frame is dropped with a warning.
    pub fn to_capture(&self) -> BvhCapture {
        let unit = judge_length_unit(self);
        let skeleton = self.skeleton(unit.metres);
        let layout = MotionLayout::for_skeleton(&skeleton);
        let sources = self.value_sources(&skeleton, &layout);
        let skip = usize::from(starts_with_t_pose(self));
        let mut values = Vec::with_capacity((self.frames - skip) * sources.len());
        for index in skip..self.frames {
            let frame = self.frame(index).unwrap_or_default();
            values.extend(sources.iter().map(|&s| frame[s]));
        }
        let mut motion = Motion::from_values(layout, AngleUnit::Degrees, 1 + skip as u64, values)
            .expect("the root has six channels, so the layout is not empty");
        motion.frame_rate_hz = frame_rate_hz(self.frame_time_s);
        motion.warnings = self.warnings.clone();
        if skip == 1 {
            motion.warnings.push(ReadWarning {
                line: self.first_frame_line,
                message: "dropped frame 1: a T-pose added by the conversion, not captured".into(),
            });
        }
        motion.warnings.push(ReadWarning {
            line: 1,
            message: format!("lengths read as {} (judged from the rig's size)", unit.name),
        });
        BvhCapture { skeleton, motion }
    }

    fn skeleton(&self, metres_per_unit: f64) -> Skeleton {
        let mut names: HashSet<String> = self.joints.iter().map(|j| j.name.clone()).collect();
        let mut bones: Vec<Bone> = Vec::new();
        // The bone that each joint's children hang on (`None`: the root).
        let mut bone_of: Vec<Option<usize>> = Vec::with_capacity(self.joints.len());
        for (index, joint) in self.joints.iter().enumerate() {
            let Some(parent) = joint.parent else {
                bone_of.push(None);
                continue;
            };
            let mut attach = bone_of[parent];
            if !self.children_start_together(parent) || (attach.is_none() && !is_zero(joint.offset))
            {
                let name = unique_name(&mut names, &self.joints[parent].name, &joint.name);
                bones.push(bone(name, joint.offset, Vec::new(), attach));
                attach = Some(bones.len() - 1);
            }
            let dofs = joint
                .channels
                .iter()
                .rev()
                .map(|channel| match channel {
                    BvhChannel::Rotation(0) => Dof::Rx,
                    BvhChannel::Rotation(1) => Dof::Ry,
                    _ => Dof::Rz,
                })
                .collect();
            let reach = self.reach(index);
            bones.push(bone(joint.name.clone(), reach, dofs, attach));
            bone_of.push(Some(bones.len() - 1));
        }
        let root = &self.joints[0];
        let mut order: Vec<Dof> = root
            .channels
            .iter()
            .filter_map(|c| match c {
                BvhChannel::Position(0) => Some(Dof::Tx),
                BvhChannel::Position(1) => Some(Dof::Ty),
                BvhChannel::Position(_) => Some(Dof::Tz),
                BvhChannel::Rotation(_) => None,
            })
            .collect();
        order.extend(root.channels.iter().rev().filter_map(|c| match c {
            BvhChannel::Rotation(0) => Some(Dof::Rx),
            BvhChannel::Rotation(1) => Some(Dof::Ry),
            BvhChannel::Rotation(_) => Some(Dof::Rz),
            BvhChannel::Position(_) => None,
        }));
        Skeleton {
            version: None,
            name: Some(root.name.clone()),
            units: Units {
                mass: 1.0,
                length: 0.0254 / metres_per_unit,
                angle: AngleUnit::Degrees,
            },
            documentation: vec!["read from BVH".into()],
            root: Root {
                order,
                axis: AxisOrder::XYZ,
                position: root.offset.into(),
                orientation: [0.0; 3],
            },
            topological_order: (0..bones.len()).collect(),
            bones,
        }
    }

    /// Where joint `index`'s children start (all at one place), its `End Site`, or nowhere.
    fn reach(&self, index: usize) -> Vector3<f64> {
        let mut children = self.joints.iter().filter(|j| j.parent == Some(index));
        match children.next() {
            Some(first) if self.children_start_together(index) => first.offset,
            Some(_) => Vector3::zeros(),
            None => self.joints[index].end_site.unwrap_or_else(Vector3::zeros),
        }
    }

    fn children_start_together(&self, index: usize) -> bool {
        let mut offsets = self
            .joints
            .iter()
            .filter(|j| j.parent == Some(index))
            .map(|j| j.offset);
        let Some(first) = offsets.next() else {
            return true;
        };
        offsets.all(|o| (o - first).amax() <= SAME_PLACE)
    }

    /// For each value of a motion frame in `layout`, the BVH channel it comes from.
    fn value_sources(&self, skeleton: &Skeleton, layout: &MotionLayout) -> Vec<usize> {
        let mut sources = vec![0; layout.width()];
        for segment in &layout.segments {
            let joint = match segment.segment {
                Segment::Root => &self.joints[0],
                Segment::Bone(b) => self
                    .joints
                    .iter()
                    .find(|j| j.name == skeleton.bones[b].name)
                    .expect("bones with dofs are joints"),
            };
            for (k, dof) in segment.dofs.iter().enumerate() {
                let wanted = match *dof {
                    Dof::Tx => BvhChannel::Position(0),
                    Dof::Ty => BvhChannel::Position(1),
                    Dof::Tz => BvhChannel::Position(2),
                    Dof::Rx => BvhChannel::Rotation(0),
                    Dof::Ry => BvhChannel::Rotation(1),
                    _ => BvhChannel::Rotation(2),
                };
                let channel = joint
                    .channels
                    .iter()
                    .position(|&c| c == wanted)
                    .expect("every dof comes from a channel");
                sources[segment.offset + k] = joint.first_channel + channel;
            }
        }
        sources
    }
}

fn bone(name: String, reach: Vector3<f64>, dofs: Vec<Dof>, parent: Option<usize>) -> Bone {
    let length = reach.norm();
    let direction = if length > 0.0 {
        (reach / length).into()
    } else {
        [0.0, 1.0, 0.0]
    };
    Bone {
        id: None,
        name,
        direction,
        length,
        axis: [0.0; 3],
        axis_order: AxisOrder::XYZ,
        dofs,
        limits: Vec::new(),
        bodymass: None,
        cofmass: None,
        parent,
    }
}

fn is_zero(offset: Vector3<f64>) -> bool {
    offset.amax() <= SAME_PLACE
}

/// `parent->child`, made unique among `names` by trailing `'` marks.
fn unique_name(names: &mut HashSet<String>, parent: &str, child: &str) -> String {
    let mut name = format!("{parent}->{child}");
    while names.contains(&name) {
        name.push('\'');
    }
    names.insert(name.clone());
    name
}

/// Frames per second from a frame time, snapped to a whole rate when the file rounded it
/// (`0.0083333` is 120 Hz).
fn frame_rate_hz(frame_time_s: f64) -> f64 {
    let rate = 1.0 / frame_time_s;
    let whole = rate.round();
    if whole > 0.0 && (rate - whole).abs() <= 1e-4 * whole {
        whole
    } else {
        rate
    }
}
