//! Enrollment on real CMU walks: what is kept of a long mixed capture and of straight walks, the
//! warnings for a walk of another person and for a broad model, and probes at 30 Hz, in 1.5 s
//! windows and with frozen joints identified.

mod common;

use common::{motion, trials};
use gaitkeeper::features::{FeatureLayout, extract_features};
use gaitkeeper::mocap::{Motion, Skeleton};
use gaitkeeper::model::{
    BackgroundWalk, DropReason, FrameRange, SteadyWalkingOptions, SubjectModel, TrainConfig,
    TrainingWalk, WarningCode, check_enrollment, crop, find_steady_walking, shipped_background,
    train_subject,
};
use gaitkeeper::recognition::{
    IdentifyOptions, gallery_rate_hz, identify, probe_at_rate, score_gallery,
};

fn enroll(
    walks: &[(&str, &str)],
    config: &TrainConfig,
    background: &[BackgroundWalk],
) -> SubjectModel {
    let data: Vec<(String, (Skeleton, Motion))> = walks
        .iter()
        .map(|(s, t)| (format!("{s}_{t}"), motion(s, t)))
        .collect();
    let training: Vec<TrainingWalk<'_>> = data
        .iter()
        .map(|(name, (skeleton, motion))| TrainingWalk {
            name,
            skeleton,
            motion,
        })
        .collect();
    let subject = walks[0].0;
    let mut model = train_subject(subject, &training, config).expect("training");
    check_enrollment(&mut model, &training, background).expect("checks");
    model.validate().expect("valid");
    model
}

fn codes(model: &SubjectModel) -> Vec<(WarningCode, Option<String>)> {
    model
        .enrollment
        .as_ref()
        .expect("report")
        .warnings
        .iter()
        .map(|w| (w.code, w.sample.clone()))
        .collect()
}

#[test]
fn straight_walks_keep_nearly_every_frame() {
    let options = SteadyWalkingOptions::default();
    let mut checked = 0;
    for trial in trials() {
        if !["07", "16", "35", "39"].contains(&trial.subject.as_str()) {
            continue;
        }
        let (skeleton, walk) = motion(&trial.subject, &trial.trial);
        let steady = find_steady_walking(&skeleton, &walk, &options);
        let kept = steady.kept_frames() as f64 / walk.frames() as f64;
        assert!(
            kept >= 0.95,
            "{}: kept {kept:.3} ({:?})",
            trial.name(),
            steady.dropped
        );
        checked += 1;
    }
    assert_eq!(checked, 28);
    let (skeleton, walk) = motion("07", "01");
    let steady = find_steady_walking(&skeleton, &walk, &options);
    assert_eq!(
        steady.kept,
        vec![FrameRange {
            start: 0,
            end: walk.frames()
        }]
    );
    assert!(steady.dropped.is_empty());
}

#[test]
fn a_mixed_capture_keeps_its_forward_walking_only() {
    let (skeleton, walk) = motion("09", "12");
    let steady = find_steady_walking(&skeleton, &walk, &SteadyWalkingOptions::default());
    let seconds = steady.kept_frames() as f64 / walk.frame_rate_hz;
    assert!(
        (3.0..7.0).contains(&seconds),
        "{seconds} s kept: {:?}",
        steady.kept
    );
    // The capture walks forward, turns and walks back forward (to frame ~840), then steps
    // sideways and backward to its end (frames ~920 to 1918).
    assert!(
        steady.kept.iter().all(|r| r.end <= 860),
        "{:?}",
        steady.kept
    );
    let frames_for = |reason| -> usize {
        steady
            .dropped
            .iter()
            .filter(|d| d.reason == reason)
            .map(|d| d.range.len())
            .sum()
    };
    assert!(
        frames_for(DropReason::Backward) > 600,
        "{:?}",
        steady.dropped
    );
    assert!(
        frames_for(DropReason::Sideways) > 60,
        "{:?}",
        steady.dropped
    );
    assert!(
        frames_for(DropReason::Turning) > 200,
        "{:?}",
        steady.dropped
    );
    assert!(
        steady
            .dropped
            .iter()
            .any(|d| d.range.start >= 1370 && d.reason == DropReason::Backward)
    );
    // The model's report says the same, in frames and seconds.
    let model = enroll(&[("09", "12")], &TrainConfig::default(), &[]);
    let report = model.enrollment.as_ref().expect("report");
    assert!(report.steady_walking_only);
    assert_eq!(report.samples[0].kept, steady.kept);
    assert_eq!(model.fit_report.n_sequences, steady.kept.len());
    assert_eq!(model.training.frames, vec![steady.kept_frames()]);
    assert!((report.samples[0].kept_s - seconds).abs() < 1e-9);
}

#[test]
fn another_persons_walk_among_a_subjects_walks_is_reported() {
    let own = [("07", "01"), ("07", "02"), ("07", "03")];
    let clean = enroll(&own, &TrainConfig::default(), &[]);
    assert!(codes(&clean).is_empty(), "{:?}", codes(&clean));
    let mixed = enroll(
        &[own[0], own[1], own[2], ("16", "15")],
        &TrainConfig::default(),
        &[],
    );
    assert_eq!(
        codes(&mixed),
        vec![(WarningCode::WalkMismatch, Some("16_15".to_string()))]
    );
}

#[test]
fn a_model_of_a_whole_mixed_capture_is_broad_and_one_of_its_forward_walking_is_not() {
    let background = shipped_background();
    let whole = TrainConfig {
        steady_walking: false,
        ..TrainConfig::default()
    };
    let broad = enroll(&[("09", "12")], &whole, background);
    assert!(
        codes(&broad)
            .iter()
            .any(|(code, _)| *code == WarningCode::BroadModel),
        "{:?}",
        broad.enrollment
    );
    let steady = enroll(&[("09", "12")], &TrainConfig::default(), background);
    assert!(codes(&steady).is_empty(), "{:?}", steady.enrollment);
    let straight = enroll(
        &[("39", "01"), ("39", "02"), ("39", "03")],
        &TrainConfig::default(),
        background,
    );
    assert!(codes(&straight).is_empty(), "{:?}", straight.enrollment);
    // The report survives the model file.
    let read = SubjectModel::from_json(&broad.to_json()).expect("read back");
    assert_eq!(read.enrollment, broad.enrollment);
}

fn decimate(walk: &Motion, factor: usize) -> Motion {
    let values: Vec<f64> = walk
        .iter_frames()
        .step_by(factor)
        .flat_map(|f| f.iter().copied())
        .collect();
    let mut slow =
        Motion::from_values(walk.layout.clone(), walk.angle_unit, 1, values).expect("motion");
    slow.frame_rate_hz = walk.frame_rate_hz / factor as f64;
    slow
}

#[test]
fn probes_at_30_hz_in_short_windows_and_with_frozen_joints_are_identified() {
    let gallery: Vec<SubjectModel> = [
        ("07", ["01", "02", "03"]),
        ("16", ["15", "16", "21"]),
        ("35", ["01", "02", "05"]),
        ("39", ["01", "02", "03"]),
    ]
    .iter()
    .map(|(s, trials)| common::train(s, trials, &TrainConfig::default()))
    .collect();
    let refs: Vec<&SubjectModel> = gallery.iter().collect();
    let rate = gallery_rate_hz(&refs);
    assert_eq!(rate, 120.0);
    let options = IdentifyOptions::default();
    for (subject, trial) in [("07", "04"), ("16", "22"), ("35", "07"), ("39", "04")] {
        let (skeleton, walk) = motion(subject, trial);
        let slow = decimate(&walk, 4);
        assert_eq!(slow.frame_rate_hz, 30.0);
        let resampled = probe_at_rate(&slow, rate).expect("resample");
        assert!(resampled.frames() >= walk.frames() - 4);
        let found = identify(&refs, &skeleton, &resampled, &options).expect("identify");
        assert_eq!(
            found.subject.as_deref(),
            Some(subject),
            "{trial} at 30 Hz: {found:?}"
        );
        // 1.5 s windows at 30 Hz, resampled.
        let window = crop(&slow, FrameRange { start: 10, end: 55 }).expect("window");
        let resampled = probe_at_rate(&window, rate).expect("resample");
        let found = identify(&refs, &skeleton, &resampled, &options).expect("identify");
        assert_eq!(
            found.subject.as_deref(),
            Some(subject),
            "{trial}, 1.5 s at 30 Hz: {found:?}"
        );
        // Two moving joints written as zeros throughout.
        let layout = FeatureLayout::joint_angles(&skeleton);
        let mut values = walk.values().to_vec();
        let width = walk.layout.width();
        let zeroed: Vec<usize> = ["lhumerus", "rtibia"]
            .iter()
            .flat_map(|bone| {
                let s = &walk.layout.segments[walk.layout.segment_index(bone).expect("bone")];
                (s.offset..s.offset + s.dofs.len()).collect::<Vec<_>>()
            })
            .collect();
        for frame in values.chunks_exact_mut(width) {
            for &c in &zeroed {
                frame[c] = 0.0;
            }
        }
        let damaged =
            Motion::from_values(walk.layout.clone(), walk.angle_unit, 1, values).expect("motion");
        let candidates = score_gallery(&refs, &damaged).expect("scores");
        assert_eq!(
            candidates[0].subject, subject,
            "{trial} with zeroed joints: {candidates:?}"
        );
        let raw = extract_features(&damaged, &layout).expect("features");
        let own = refs.iter().find(|m| m.subject == subject).expect("own");
        let thawed = own.normalised_score(own.probe_log_likelihoods(&raw).expect("scores"));
        let frozen = own.normalised_score(own.frame_log_likelihoods(&raw).expect("scores"));
        assert!(
            thawed > frozen,
            "{trial}: thawed {thawed} vs as is {frozen}"
        );
    }
}
