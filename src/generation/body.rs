//! The parts of a skeleton that generation and its metrics need by name: feet, legs and trunk.

use super::error::GenerationError;
use crate::mocap::{Dof, MotionLayout, Segment, Skeleton};

/// Joint indices of one leg in [`crate::mocap::Kinematics`] numbering (`1 + bone` is the end of a bone).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Leg {
    /// Bone index of the femur.
    pub femur: usize,
    /// Bone index of the tibia.
    pub tibia: usize,
    /// Bone index of the foot.
    pub foot: usize,
    /// Bone index of the toes.
    pub toes: usize,
    /// Joint at the hip (start of the femur).
    pub hip_joint: usize,
    /// Joint at the knee (end of the femur).
    pub knee_joint: usize,
    /// Joint at the ankle (end of the tibia).
    pub ankle_joint: usize,
    /// Joint at the ball of the foot (end of the foot bone).
    pub ball_joint: usize,
    /// Joint at the tip of the toes.
    pub toe_joint: usize,
}

impl Leg {
    /// Bone indices of femur, tibia, foot and toes.
    pub fn bones(&self) -> [usize; 4] {
        [self.femur, self.tibia, self.foot, self.toes]
    }
}

/// Bone indices of the trunk: the head and every bone between it and the root (spine and neck),
/// empty for a skeleton without a head.
pub fn trunk_bones(skeleton: &Skeleton) -> Vec<usize> {
    let mut bones = Vec::new();
    let mut next = crate::mocap::segment_bone(skeleton, "head");
    while let Some(bone) = next {
        if bones.contains(&bone) {
            break;
        }
        bones.push(bone);
        next = skeleton.bones[bone].parent;
    }
    bones
}

/// Left and right legs of a CMU-style skeleton.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Legs {
    /// Left leg.
    pub left: Leg,
    /// Right leg.
    pub right: Leg,
}

impl Legs {
    /// Finds `{l,r}femur`, `{l,r}tibia`, `{l,r}foot`, `{l,r}toes`, or the bones that play them
    /// in other rigs (`LeftUpLeg`, `LeftLeg`, … of BVH).
    pub fn find(skeleton: &Skeleton) -> Result<Legs, GenerationError> {
        let leg = |side: &str| -> Result<Leg, GenerationError> {
            let bone = |name: &str| {
                let full = format!("{side}{name}");
                crate::mocap::segment_bone(skeleton, &full)
                    .ok_or(GenerationError::MissingBone(full))
            };
            let (femur, tibia, foot, toes) =
                (bone("femur")?, bone("tibia")?, bone("foot")?, bone("toes")?);
            Ok(Leg {
                femur,
                tibia,
                foot,
                toes,
                hip_joint: skeleton.bones[femur].parent.map_or(0, |p| p + 1),
                knee_joint: femur + 1,
                ankle_joint: tibia + 1,
                ball_joint: foot + 1,
                toe_joint: toes + 1,
            })
        };
        Ok(Legs {
            left: leg("l")?,
            right: leg("r")?,
        })
    }

    /// Both legs, left first.
    pub fn both(&self) -> [Leg; 2] {
        [self.left, self.right]
    }
}

/// The value index of a bone's rotation dof in a motion layout.
pub fn channel(layout: &MotionLayout, bone: usize, dof: Dof) -> Option<usize> {
    layout.channel(Segment::Bone(bone), dof)
}
