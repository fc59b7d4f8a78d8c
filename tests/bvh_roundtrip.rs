//! BVH written from real CMU walks reads back and poses to the same joint positions as our FK.

mod common;

use gaitkeeper::mocap::bvh::{parse_bvh_str, write_bvh};
use gaitkeeper::mocap::{Kinematics, Motion, Skeleton};

/// Checks every `step`-th frame: BVH joints sit at the start of their bones, End Sites at the end.
pub fn assert_bvh_matches_fk(skeleton: &Skeleton, motion: &Motion, step: usize) {
    let bytes = write_bvh(skeleton, motion, Vec::new()).unwrap();
    let text = String::from_utf8(bytes).unwrap();
    let bvh = parse_bvh_str(&text).unwrap();
    assert_eq!(bvh.frames, motion.frames());
    assert_eq!(bvh.channel_count(), 6 + 3 * skeleton.bones.len());
    assert!((bvh.frame_time_s - 1.0 / motion.frame_rate_hz).abs() < 1e-12);
    let kinematics = Kinematics::new(skeleton, &motion.layout);
    let mut worst: f64 = 0.0;
    for index in (0..motion.frames()).step_by(step) {
        let fk = kinematics
            .pose(motion.frame(index), motion.angle_unit)
            .positions;
        let pose = bvh.pose(index).unwrap();
        assert!((pose.joints[0] - fk[0]).norm() < 1e-6);
        for (bone_index, bone) in skeleton.bones.iter().enumerate() {
            let joint = bvh.joint_index(&bone.name).unwrap();
            let start = bone.parent.map_or(0, |p| p + 1);
            worst = worst.max((pose.joints[joint] - fk[start]).norm());
            if let Some(end) = pose.end_sites[joint] {
                worst = worst.max((end - fk[bone_index + 1]).norm());
            }
        }
    }
    assert!(worst < 1e-6, "largest BVH/FK difference {worst} m");
}

#[test]
fn bvh_of_real_walks_poses_like_forward_kinematics() {
    for (subject, trial) in [("07", "01"), ("35", "01"), ("16", "15")] {
        let (skeleton, motion) = common::motion(subject, trial);
        assert_bvh_matches_fk(&skeleton, &motion, 7);
    }
}

#[test]
fn bvh_header_is_standard() {
    let (skeleton, motion) = common::motion("39", "01");
    let text = String::from_utf8(write_bvh(&skeleton, &motion, Vec::new()).unwrap()).unwrap();
    assert!(text.starts_with("HIERARCHY\nROOT root\n"));
    assert!(text.contains("\nMOTION\nFrames: 378\nFrame Time: 0.008333333333333333\n"));
    assert_eq!(
        text.matches("End Site").count(),
        7,
        "toes, fingers, thumbs and the head"
    );
    assert_eq!(text.matches("JOINT ").count(), skeleton.bones.len());
}
