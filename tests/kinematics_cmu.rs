//! Forward kinematics on the real CMU trials: bone lengths, root height, feet on the ground, travel.

mod common;

use gaitkeeper::mocap::{
    CMU_METRES_PER_UNIT, Kinematics, MotionLayout, ReadOptions, read_amc_file,
};

#[test]
fn rest_pose_bones_have_their_asf_lengths_in_metres() {
    for subject in ["02", "05", "06", "07", "10", "16", "35", "39"] {
        let skeleton = common::skeleton(subject);
        let kinematics = Kinematics::new(&skeleton, &MotionLayout::for_skeleton(&skeleton));
        let pose = kinematics.rest_pose();
        let parents = kinematics.parents();
        for (index, bone) in skeleton.bones.iter().enumerate() {
            let joint = index + 1;
            let parent = parents[joint].expect("bones have parents");
            let length = (pose.positions[joint] - pose.positions[parent]).norm();
            let expected = bone.length * CMU_METRES_PER_UNIT;
            assert!(
                (length - expected).abs() < 1e-5 * expected.max(1.0),
                "{subject} {}: {length} vs {expected}",
                bone.name
            );
        }
    }
}

#[test]
fn every_walk_is_plausible_walking() {
    for trial in common::trials() {
        let skeleton = common::skeleton(&trial.subject);
        let motion = read_amc_file(&trial.amc_path(), &skeleton, &ReadOptions::default()).unwrap();
        let kinematics = Kinematics::new(&skeleton, &motion.layout);
        let names = kinematics.joint_names();
        let joint = |name: &str| names.iter().position(|n| n == name).unwrap();
        let (ltoes, rtoes, lfoot, rfoot) = (
            joint("ltoes"),
            joint("rtoes"),
            joint("lfoot"),
            joint("rfoot"),
        );
        let frames = kinematics.positions(&motion);
        let mut heights: Vec<f64> = frames.iter().map(|p| p[0].y).collect();
        heights.sort_by(f64::total_cmp);
        let median_root = heights[heights.len() / 2];
        assert!(
            (0.8..=1.1).contains(&median_root),
            "{}: root height {median_root}",
            trial.name()
        );
        let lowest_foot = frames
            .iter()
            .flat_map(|p| [ltoes, rtoes, lfoot, rfoot].map(|j| p[j].y))
            .fold(f64::INFINITY, f64::min);
        assert!(
            lowest_foot.abs() < 0.1,
            "{}: lowest foot {lowest_foot}",
            trial.name()
        );
        // Path length of the root over the ground, sampled every 0.25 s (09_12 walks forward,
        // backward and sideways, so its net displacement is small).
        let step = 30;
        let travel: f64 = frames
            .iter()
            .step_by(step)
            .zip(frames.iter().step_by(step).skip(1))
            .map(|(a, b)| ((b[0].x - a[0].x).powi(2) + (b[0].z - a[0].z).powi(2)).sqrt())
            .sum();
        let seconds = motion.duration_s();
        assert!(
            travel > 0.3 * seconds && travel > 1.0,
            "{}: travelled {travel} m in {seconds} s",
            trial.name()
        );
    }
}
