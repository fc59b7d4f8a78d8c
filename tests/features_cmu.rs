//! Joint-angle features of the real trials: 56 channels, one shared layout, unwrapped and finite.

mod common;

use gaitkeeper::features::{FeatureLayout, Normalisation, Scaling, extract_features};
use gaitkeeper::mocap::{ReadOptions, read_amc_file};

#[test]
fn every_subject_has_the_same_56_channel_layout() {
    let reference = FeatureLayout::joint_angles(&common::skeleton("07"));
    assert_eq!(reference.len(), 56);
    assert!(reference.channels.iter().all(|c| c.bone != "root"));
    for subject in ["02", "05", "06", "10", "16", "35", "39"] {
        assert_eq!(
            FeatureLayout::joint_angles(&common::skeleton(subject)),
            reference
        );
    }
}

#[test]
fn features_are_finite_unwrapped_and_normalise() {
    for trial in common::trials() {
        let skeleton = common::skeleton(&trial.subject);
        let motion = read_amc_file(&trial.amc_path(), &skeleton, &ReadOptions::default()).unwrap();
        let layout = FeatureLayout::joint_angles(&skeleton);
        let x = extract_features(&motion, &layout).unwrap();
        assert_eq!((x.nrows(), x.ncols()), (trial.frames, 56));
        assert!(x.iter().all(|v| v.is_finite()));
        for column in x.column_iter() {
            let biggest_step = column
                .as_slice()
                .windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .fold(0.0, f64::max);
            assert!(biggest_step <= 180.0, "{}", trial.name());
        }
        let n = Normalisation::fit(&[&x], Scaling::PerChannel, 1.0).unwrap();
        let z = n.apply(&x).unwrap();
        assert!(z.row_mean().abs().max() < 1e-9);
    }
}

#[test]
fn a_walk_missing_a_channel_is_refused_with_the_channel_named() {
    let (skeleton, motion) = common::motion("07", "01");
    let mut layout = FeatureLayout::joint_angles(&skeleton);
    layout.channels[0].bone = "tail".into();
    let error = extract_features(&motion, &layout).unwrap_err();
    assert!(error.to_string().contains("tail.rx"), "{error}");
}
