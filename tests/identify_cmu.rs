//! Identification on the paper split of the real trials: every unseen walk of an enrolled subject is
//! matched, every never-enrolled walk is unknown, at the default threshold.

mod common;

use gaitkeeper::model::{SubjectModel, TrainConfig};
use gaitkeeper::recognition::{Decision, IdentifyOptions, UnknownReason, identify, verify};

const SPLIT: [(&str, [&str; 7]); 4] = [
    ("07", ["01", "02", "03", "04", "05", "06", "07"]),
    ("16", ["15", "16", "21", "22", "31", "32", "47"]),
    ("35", ["01", "02", "05", "07", "08", "09", "10"]),
    ("39", ["01", "02", "03", "04", "05", "06", "07"]),
];

fn gallery() -> Vec<SubjectModel> {
    SPLIT
        .iter()
        .map(|(subject, trials)| common::train(subject, &trials[..3], &TrainConfig::default()))
        .collect()
}

#[test]
fn paper_split_open_set_decisions() {
    let models = gallery();
    let refs: Vec<&SubjectModel> = models.iter().collect();
    let options = IdentifyOptions::default();
    for (subject, trials) in SPLIT {
        for trial in &trials[3..] {
            let (skeleton, motion) = common::motion(subject, trial);
            let result = identify(&refs, &skeleton, &motion, &options).unwrap();
            assert_eq!(
                result.decision,
                Decision::Match,
                "{subject}_{trial}: {result:?}"
            );
            assert_eq!(
                result.subject.as_deref(),
                Some(subject),
                "{subject}_{trial}"
            );
            assert_eq!(result.candidates.len(), 4);
            assert!(
                result
                    .candidates
                    .windows(2)
                    .all(|w| w[0].score >= w[1].score)
            );
            let claim = &models.iter().find(|m| m.subject == subject).unwrap();
            assert!(
                verify(claim, &skeleton, &motion, &options)
                    .unwrap()
                    .accepted
            );
        }
    }
    for (subject, trial) in [
        ("02", "01"),
        ("02", "02"),
        ("05", "01"),
        ("06", "01"),
        ("10", "04"),
    ] {
        let (skeleton, motion) = common::motion(subject, trial);
        let result = identify(&refs, &skeleton, &motion, &options).unwrap();
        assert_eq!(
            result.decision,
            Decision::Unknown,
            "{subject}_{trial}: {result:?}"
        );
        assert_eq!(result.reason, Some(UnknownReason::BelowThreshold));
        assert!(result.candidates[0].score < options.threshold);
        for model in &models {
            assert!(
                !verify(model, &skeleton, &motion, &options)
                    .unwrap()
                    .accepted
            );
        }
    }
}

#[test]
fn a_standing_or_short_probe_fails_the_quality_gate() {
    let models = gallery();
    let refs: Vec<&SubjectModel> = models.iter().take(1).collect();
    let (skeleton, motion) = common::motion("07", "04");
    let short = gaitkeeper::mocap::Motion::from_values(
        motion.layout.clone(),
        motion.angle_unit,
        1,
        motion.values()[..30 * motion.layout.width()].to_vec(),
    )
    .unwrap();
    let result = identify(&refs, &skeleton, &short, &IdentifyOptions::default()).unwrap();
    assert_eq!(result.decision, Decision::Unknown);
    assert_eq!(result.reason, Some(UnknownReason::Quality));
    assert!(result.quality.issues[0].contains("30 frames"));
}
