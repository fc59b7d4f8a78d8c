//! BVH (Biovision hierarchy) export and import: the format every animation tool reads.
//!
//! Our BVH files are in metres, Y-up (CMU's axes), one `ROOT` with six channels
//! (`Xposition Yposition Zposition Zrotation Yrotation Xrotation`) and one `JOINT` per ASF bone with
//! three rotation channels (`Zrotation Yrotation Xrotation`, so the joint's local rotation is
//! `Rz · Ry · Rx` for column vectors, the rotation about x applied first). A joint sits at the start
//! of its bone, so its `OFFSET` is the parent bone's rest vector; leaves close with an `End Site`
//! whose offset is the leaf bone's own vector. With every Acclaim dof at zero the rest pose has
//! world-aligned joint frames, so a bone's local BVH rotation is `C M C⁻¹` (its Acclaim axis frame
//! around its dof rotations) re-decomposed to `Z·Y·X` Euler angles. Bones without dofs (`lhipjoint`,
//! `rhipjoint`) become joints whose channels are always 0.

//!
//! Reading is strict (every error with its line and column) and bounded by [`super::ReadOptions`];
//! a file read becomes a [`BvhCapture`]: its hierarchy as an Acclaim [`super::Skeleton`] (the rig)
//! and its frames as a [`super::Motion`], so BVH walks go wherever ASF and AMC ones go.

mod error;
mod euler;
mod frames;
mod hierarchy;
mod reader;
mod rig;
mod t_pose;
mod units;
mod words;
mod writer;

pub use error::BvhError;
pub use euler::{euler_angles, unwrap_towards};
pub use hierarchy::{Bvh, BvhChannel, BvhJoint, BvhPose};
pub use reader::{parse_bvh, parse_bvh_str};
pub use rig::BvhCapture;
pub use t_pose::starts_with_t_pose;
pub use units::{LengthUnit, judge_length_unit};
pub use writer::{BvhWriter, write_bvh};
