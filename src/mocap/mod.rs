//! Motion capture: ASF skeletons, AMC motions, BVH captures, and forward kinematics.

mod amc;
mod amc_writer;
mod asf;
pub mod bvh;
mod error;
mod files;
mod gzip;
mod joint_names;
mod kinematics;
mod lines;
mod motion;
mod options;
mod positions_json;
mod resample;
mod rotation;
mod skeleton;
mod sniff;

pub use amc::{parse_amc, parse_amc_str};
pub use amc_writer::{AmcWriter, write_amc};
pub use asf::{parse_asf, parse_asf_str};
pub use error::{ParseError, ParseErrorKind};
pub use files::{MocapError, read_amc_file, read_asf_file, read_bvh_file, read_walk_file};
pub use gzip::maybe_decompress;
pub use joint_names::{segment_aliases, segment_bone};
pub use kinematics::{Kinematics, Pose};
pub use motion::{CMU_FRAME_RATE_HZ, Motion, MotionLayout, ReadWarning, SegmentChannels};
pub use options::ReadOptions;
pub use positions_json::{PositionsDocument, PositionsFormat, PositionsWriter, write_positions};
pub use resample::{MAX_RESAMPLED_FRAMES, ResampleError, resample};
pub use rotation::{axis_rotation, euler_rotation};
pub use skeleton::{
    AngleUnit, AxisOrder, Bone, CMU_METRES_PER_UNIT, Dof, Root, Segment, Skeleton, Units,
};
pub use sniff::{WalkFormat, format_from_name, looks_like_bvh};
