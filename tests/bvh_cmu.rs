//! Hahne's BVH conversions of the shipped CMU trials, read as a rig and a motion.

mod common;

use gaitkeeper::mocap::bvh::{parse_bvh, parse_bvh_str, write_bvh};
use gaitkeeper::mocap::{Kinematics, ReadOptions, maybe_decompress};
use std::io::BufReader;

fn raw_bvh(subject: &str, trial: &str) -> gaitkeeper::mocap::bvh::Bvh {
    let file = std::fs::File::open(common::bvh_path(subject, trial)).unwrap();
    let reader = maybe_decompress(BufReader::new(file)).unwrap();
    parse_bvh(reader, &ReadOptions::default()).unwrap()
}

#[test]
fn the_added_t_pose_is_dropped_and_the_frames_match_the_amc() {
    for (subject, trial) in [
        ("07", "01"),
        ("07", "04"),
        ("02", "01"),
        ("05", "01"),
        ("06", "01"),
    ] {
        let capture = common::bvh_capture(subject, trial);
        let (_, amc) = common::motion(subject, trial);
        let motion = &capture.motion;
        // The shipped 05_01 AMC is shorter than the full trial; the others are whole.
        assert!(motion.frames() >= amc.frames(), "{subject}_{trial}");
        if subject != "05" {
            assert_eq!(motion.frames(), amc.frames(), "{subject}_{trial}");
        }
        assert_eq!(motion.frame_rate_hz, 120.0);
        assert_eq!(motion.first_frame, 2);
        assert!(
            motion.warnings.iter().any(|w| w.message.contains("T-pose")),
            "{:?}",
            motion.warnings
        );
        assert_eq!(
            capture.skeleton.bones.len(),
            30,
            "31 joints, the root is not a bone"
        );
        assert_eq!(motion.layout.width(), 96);
        assert!((capture.skeleton.units.length - 0.45).abs() < 1e-12);
    }
}

#[test]
fn the_rig_poses_like_the_bvh_hierarchy() {
    let bvh = raw_bvh("07", "02");
    let capture = bvh.to_capture();
    let metres = capture.skeleton.units.metres_per_unit();
    let kinematics = Kinematics::new(&capture.skeleton, &capture.motion.layout);
    let names = kinematics.joint_names().to_vec();
    let parents = kinematics.parents();
    let mut worst: f64 = 0.0;
    for index in (0..capture.motion.frames()).step_by(11) {
        let fk = kinematics.pose(capture.motion.frame(index), capture.motion.angle_unit);
        let pose = bvh.pose(index + 1).unwrap();
        for (j, joint) in bvh.joints.iter().enumerate() {
            // A joint sits at the start of its bone, that is at the end of the parent bone.
            let at = match names.iter().position(|n| n == &joint.name) {
                Some(bone_joint) => parents[bone_joint].unwrap(),
                None => 0,
            };
            worst = worst.max((fk.positions[at] - pose.joints[j] * metres).norm());
        }
    }
    assert!(worst < 1e-9, "largest rig/BVH difference {worst} m");
}

#[test]
fn the_conversion_tracks_the_amc_capture() {
    // The same capture on two skeletons: the legs are the same, so the feet are where the AMC puts them.
    let capture = common::bvh_capture("07", "01");
    let (skeleton, amc) = common::motion("07", "01");
    let bvh_fk = Kinematics::new(&capture.skeleton, &capture.motion.layout);
    let amc_fk = Kinematics::new(&skeleton, &amc.layout);
    let bvh_joint = |name: &str| bvh_fk.joint_names().iter().position(|n| n == name).unwrap();
    let amc_joint = |name: &str| amc_fk.joint_names().iter().position(|n| n == name).unwrap();
    // BVH joint `LeftFoot` starts where ASF `ltibia` ends, `RightToeBase` where `rfoot` ends.
    // (The trunk differs: with the thorax folded away the BVH head sits about 12 cm lower.)
    let pairs = [
        (
            bvh_fk.parents()[bvh_joint("LeftFoot")].unwrap(),
            amc_joint("ltibia"),
        ),
        (
            bvh_fk.parents()[bvh_joint("RightToeBase")].unwrap(),
            amc_joint("rfoot"),
        ),
        (bvh_joint("LeftToeBase"), amc_joint("ltoes")),
    ];
    let mut worst: f64 = 0.0;
    for index in (0..amc.frames()).step_by(13) {
        let b = bvh_fk.pose(capture.motion.frame(index), capture.motion.angle_unit);
        let a = amc_fk.pose(amc.frame(index), amc.angle_unit);
        for &(bj, aj) in &pairs {
            worst = worst.max((b.positions[bj] - a.positions[aj]).norm());
        }
    }
    println!("largest BVH/AMC joint distance {worst:.4} m");
    assert!(worst < 0.01, "largest BVH/AMC joint distance {worst} m");
}

#[test]
fn our_own_bvh_reads_back_as_the_skeleton_that_wrote_it() {
    let (skeleton, motion) = common::motion("16", "15");
    let text = String::from_utf8(write_bvh(&skeleton, &motion, Vec::new()).unwrap()).unwrap();
    let capture = parse_bvh_str(&text).unwrap().to_capture();
    assert_eq!(capture.motion.frames(), motion.frames());
    let ours = Kinematics::new(&capture.skeleton, &capture.motion.layout);
    let theirs = Kinematics::new(&skeleton, &motion.layout);
    let mut worst: f64 = 0.0;
    for index in (0..motion.frames()).step_by(9) {
        let a = ours.pose(capture.motion.frame(index), capture.motion.angle_unit);
        let b = theirs.pose(motion.frame(index), motion.angle_unit);
        for (bone_index, bone) in skeleton.bones.iter().enumerate() {
            let mine = ours
                .joint_names()
                .iter()
                .position(|n| n == &bone.name)
                .unwrap();
            worst = worst.max((a.positions[mine] - b.positions[bone_index + 1]).norm());
        }
    }
    assert!(worst < 1e-6, "largest difference {worst} m");
    assert_eq!(
        capture.skeleton.units.metres_per_unit(),
        1.0,
        "our files are in metres"
    );
}
