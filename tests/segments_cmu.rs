//! Rig-independent segment features on the shipped data: the same walk gives the same features
//! from its AMC (on the ASF) and from Hahne's BVH conversion (on its own rig), other rigs' names
//! are understood, and a rig lacking a segment is refused with the segment named.

mod common;

use gaitkeeper::features::{FeatureError, segment_features, segment_layout, walk_features};
use gaitkeeper::mocap::Skeleton;
use nalgebra::DMatrix;

/// Per channel, the mean absolute difference (degree-equivalents) between the AMC's and the
/// BVH's features of the same trial, and the largest of those means.
fn channel_differences(subject: &str, trial: &str) -> (Vec<f64>, f64) {
    let (skeleton, motion) = common::motion(subject, trial);
    let amc = segment_features(&skeleton, &motion).unwrap();
    let capture = common::bvh_capture(subject, trial);
    let bvh = segment_features(&capture.skeleton, &capture.motion).unwrap();
    assert_eq!(amc.nrows(), bvh.nrows(), "the T-pose frame is dropped");
    let diff: DMatrix<f64> = (&amc - &bvh).abs();
    let means: Vec<f64> = diff
        .column_iter()
        .map(|c| c.sum() / c.len() as f64)
        .collect();
    let worst = means.iter().copied().fold(0.0, f64::max);
    (means, worst)
}

#[test]
fn an_amc_walk_and_its_bvh_conversion_give_the_same_features() {
    let layout = segment_layout();
    for (subject, trial) in [("07", "01"), ("07", "05"), ("02", "01")] {
        let (means, worst) = channel_differences(subject, trial);
        let report: Vec<String> = layout
            .channels
            .iter()
            .zip(&means)
            .map(|(c, m)| format!("{c} {m:.2}"))
            .collect();
        eprintln!("{subject}_{trial}: worst {worst:.5}; {}", report.join(", "));
        assert!(
            worst < TOLERANCE,
            "{subject}_{trial}: worst channel {worst:.2}"
        );
    }
}

/// Largest mean difference of a channel between a walk's AMC and BVH features (degree-equivalents).
const TOLERANCE: f64 = 0.05;

#[test]
fn joint_angle_features_of_the_two_formats_are_not_comparable() {
    // The reason for the segment layout: the ASF's dof channels are not the BVH rig's.
    let (skeleton, motion) = common::motion("07", "01");
    let angles = gaitkeeper::features::FeatureLayout::joint_angles(&skeleton);
    let capture = common::bvh_capture("07", "01");
    assert!(matches!(
        walk_features(&capture.skeleton, &capture.motion, &angles),
        Err(FeatureError::LayoutMismatch { .. })
    ));
    assert!(walk_features(&skeleton, &motion, &angles).is_ok());
}

fn renamed(skeleton: &Skeleton, rename: impl Fn(&str) -> String) -> Skeleton {
    let mut skeleton = skeleton.clone();
    for bone in &mut skeleton.bones {
        bone.name = rename(&bone.name);
    }
    skeleton
}

#[test]
fn mixamo_and_other_rig_names_give_the_same_features() {
    let capture = common::bvh_capture("07", "01");
    let own = segment_features(&capture.skeleton, &capture.motion).unwrap();
    let mixamo = renamed(&capture.skeleton, |n| format!("mixamorig:{n}"));
    assert_eq!(segment_features(&mixamo, &capture.motion).unwrap(), own);
    // Hahne's other release: LeftHip/LeftKnee/LeftAnkle, LeftCollar/LeftShoulder/LeftElbow.
    let other = renamed(&capture.skeleton, |n| {
        let map = [
            ("LeftUpLeg", "LeftHip"),
            ("LeftLeg", "LeftKnee"),
            ("LeftFoot", "LeftAnkle"),
            ("RightUpLeg", "RightHip"),
            ("RightLeg", "RightKnee"),
            ("RightFoot", "RightAnkle"),
            ("LeftShoulder", "LeftCollar"),
            ("LeftArm", "LeftShoulder"),
            ("LeftForeArm", "LeftElbow"),
            ("RightShoulder", "RightCollar"),
            ("RightArm", "RightShoulder"),
            ("RightForeArm", "RightElbow"),
        ];
        map.iter()
            .find(|(from, _)| *from == n)
            .map_or(n.to_string(), |(_, to)| to.to_string())
    });
    assert_eq!(segment_features(&other, &capture.motion).unwrap(), own);
    // The ASF's own names on the ASF.
    let (skeleton, motion) = common::motion("07", "01");
    let upper = renamed(&skeleton, |n| n.to_string());
    assert!(segment_features(&upper, &motion).is_ok());
}

#[test]
fn a_rig_without_a_needed_segment_is_refused_with_its_name() {
    let capture = common::bvh_capture("07", "01");
    let handless = renamed(&capture.skeleton, |n| {
        if n == "LeftForeArm" {
            "LeftThing".to_string()
        } else {
            n.to_string()
        }
    });
    let error = segment_features(&handless, &capture.motion).unwrap_err();
    assert!(
        matches!(&error, FeatureError::MissingSegment { segment, .. } if segment == "left forearm"),
        "{error}"
    );
    let message = error.to_string();
    assert!(
        message.contains("left forearm")
            && message.contains("`lradius`")
            && message.contains("`LeftForeArm`"),
        "{message}"
    );
    let (skeleton, motion) = common::motion("07", "01");
    let headless = renamed(
        &skeleton,
        |n| if n == "head" { "hat".into() } else { n.into() },
    );
    let error = segment_features(&headless, &motion).unwrap_err();
    assert!(error.to_string().contains("no head"), "{error}");
}
