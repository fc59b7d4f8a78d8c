//! The T-pose frame that some BVH conversions put before the capture.
//!
//! Bruce Hahne's conversions of the CMU database add a frame 1 that is not part of the capture:
//! the root stands where it stands in frame 2 but is not turned, and every joint angle is a whole
//! number of degrees (mostly 0, the arms at ±21 or so). A captured frame is never like that.

use super::hierarchy::{Bvh, BvhChannel};

/// Whether frame 0 of `bvh` is such an added T-pose: there is a frame after it, the root position
/// equals the next frame's, the root rotation is zero, every other angle is a whole number of
/// degrees, and the frame is not simply a copy of the next one.
pub fn starts_with_t_pose(bvh: &Bvh) -> bool {
    let (Some(first), Some(second)) = (bvh.frame(0), bvh.frame(1)) else {
        return false;
    };
    let Some(root) = bvh.joints.first() else {
        return false;
    };
    let root_channels = root.first_channel..root.first_channel + root.channels.len();
    let root_still = root.channels.iter().enumerate().all(|(k, channel)| {
        let index = root.first_channel + k;
        match channel {
            BvhChannel::Position(_) => first[index] == second[index],
            BvhChannel::Rotation(_) => first[index] == 0.0,
        }
    });
    let whole_angles = first
        .iter()
        .enumerate()
        .filter(|(index, _)| !root_channels.contains(index))
        .all(|(_, value)| value.fract() == 0.0 && value.abs() <= 180.0);
    root_still && whole_angles && first != second
}
