//! Forward kinematics: joint positions in metres (Y-up) from a skeleton and motion frames.
//!
//! Column-vector convention: `C` is the bone's axis frame, `M` its dof rotations composed in channel
//! order, `G_bone = G_parent C M C⁻¹`, and a bone ends at its start plus `G_bone (length · direction)`.

use super::motion::{Motion, MotionLayout};
use super::rotation::{axis_rotation, euler_rotation};
use super::skeleton::{AngleUnit, Dof, Segment, Skeleton};
use nalgebra::{Matrix3, Vector3};

/// Where a rotation dof's value sits in a frame.
#[derive(Debug, Clone)]
struct RotationChannel {
    axis: usize,
    index: usize,
}

#[derive(Debug, Clone)]
struct Link {
    parent: Option<usize>,
    axis_frame: Matrix3<f64>,
    axis_frame_inverse: Matrix3<f64>,
    offset_m: Vector3<f64>,
    rotations: Vec<RotationChannel>,
}

/// Joint of a posed skeleton: index 0 is the root, index `1 + i` is the end of bone `i`.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Joint positions in metres.
    pub positions: Vec<Vector3<f64>>,
    /// Global rotation of each joint's segment (root, then bones).
    pub rotations: Vec<Matrix3<f64>>,
}

/// Precomputed forward kinematics for one skeleton and one motion layout.
#[derive(Debug, Clone)]
pub struct Kinematics {
    names: Vec<String>,
    links: Vec<Link>,
    order: Vec<usize>,
    root_axis_frame: Matrix3<f64>,
    root_rest_m: Vector3<f64>,
    root_translations: Vec<(usize, usize)>,
    root_rotations: Vec<RotationChannel>,
    metres_per_unit: f64,
}

impl Kinematics {
    /// Prepares forward kinematics; dofs absent from `layout` count as 0.
    pub fn new(skeleton: &Skeleton, layout: &MotionLayout) -> Kinematics {
        let units = skeleton.units;
        let metres = units.metres_per_unit();
        let radians = |angles: [f64; 3]| angles.map(|a| units.angle.to_radians(a));
        let rotations_of = |segment: Segment| -> Vec<RotationChannel> {
            skeleton
                .segment_dofs(segment)
                .iter()
                .filter_map(|&dof| {
                    Some(RotationChannel {
                        axis: dof.rotation_axis()?,
                        index: layout.channel(segment, dof)?,
                    })
                })
                .collect()
        };
        let links = skeleton
            .bones
            .iter()
            .enumerate()
            .map(|(index, bone)| {
                let axis_frame = euler_rotation(bone.axis_order, radians(bone.axis));
                let direction = Vector3::from(bone.direction);
                let norm = direction.norm();
                let unit = if norm > 0.0 {
                    direction / norm
                } else {
                    direction
                };
                Link {
                    parent: bone.parent,
                    axis_frame,
                    axis_frame_inverse: axis_frame.transpose(),
                    offset_m: unit * bone.length * metres,
                    rotations: rotations_of(Segment::Bone(index)),
                }
            })
            .collect();
        let root_translations = [Dof::Tx, Dof::Ty, Dof::Tz]
            .iter()
            .filter_map(|&dof| Some((dof.translation_axis()?, layout.channel(Segment::Root, dof)?)))
            .collect();
        let names = std::iter::once("root".to_string())
            .chain(skeleton.bones.iter().map(|b| b.name.clone()))
            .collect();
        Kinematics {
            names,
            links,
            order: skeleton.topological_order.clone(),
            root_axis_frame: euler_rotation(skeleton.root.axis, radians(skeleton.root.orientation)),
            root_rest_m: Vector3::from(skeleton.root.position) * metres,
            root_translations,
            root_rotations: rotations_of(Segment::Root),
            metres_per_unit: metres,
        }
    }

    /// Joint names: `root`, then the bones in skeleton order.
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// Parent joint of each joint (`None` for the root).
    pub fn parents(&self) -> Vec<Option<usize>> {
        std::iter::once(None)
            .chain(
                self.links
                    .iter()
                    .map(|link| Some(link.parent.map_or(0, |p| p + 1))),
            )
            .collect()
    }

    /// The rest-pose offset of each bone in metres (global rest-pose axes), root first (zero).
    pub fn rest_offsets_m(&self) -> Vec<Vector3<f64>> {
        std::iter::once(Vector3::zeros())
            .chain(self.links.iter().map(|link| link.offset_m))
            .collect()
    }

    /// Poses one frame whose rotation values are in `angle_unit`.
    pub fn pose(&self, frame: &[f64], angle_unit: AngleUnit) -> Pose {
        let dof_rotation = |channels: &[RotationChannel]| {
            channels.iter().fold(Matrix3::identity(), |acc, channel| {
                let angle = angle_unit.to_radians(frame.get(channel.index).copied().unwrap_or(0.0));
                axis_rotation(channel.axis, angle) * acc
            })
        };
        let mut root = self.root_rest_m;
        for &(axis, index) in &self.root_translations {
            root[axis] += frame.get(index).copied().unwrap_or(0.0) * self.metres_per_unit;
        }
        let root_rotation = self.root_axis_frame
            * dof_rotation(&self.root_rotations)
            * self.root_axis_frame.transpose();
        let joints = self.links.len() + 1;
        let mut positions = vec![Vector3::zeros(); joints];
        let mut rotations = vec![Matrix3::identity(); joints];
        positions[0] = root;
        rotations[0] = root_rotation;
        for &bone in &self.order {
            let link = &self.links[bone];
            let parent = link.parent.map_or(0, |p| p + 1);
            let global = rotations[parent]
                * link.axis_frame
                * dof_rotation(&link.rotations)
                * link.axis_frame_inverse;
            positions[bone + 1] = positions[parent] + global * link.offset_m;
            rotations[bone + 1] = global;
        }
        Pose {
            positions,
            rotations,
        }
    }

    /// The pose with every dof at zero and the root at its rest position.
    pub fn rest_pose(&self) -> Pose {
        self.pose(&[], AngleUnit::Radians)
    }

    /// Joint positions for every frame of a motion.
    pub fn positions(&self, motion: &Motion) -> Vec<Vec<Vector3<f64>>> {
        motion
            .iter_frames()
            .map(|frame| self.pose(frame, motion.angle_unit).positions)
            .collect()
    }
}
