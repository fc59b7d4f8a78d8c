//! Robustness of the default generator: subjects 07, 16, 35 and 39, ten seeds each; every value is
//! finite, the walk writes as AMC that reads back with the subject's ASF, nothing panics.

mod common;

use gaitkeeper::generation::{GenerateOptions, Method, generate};
use gaitkeeper::mocap::{parse_amc_str, write_amc};
use gaitkeeper::model::{TrainConfig, TrainingWalk, train_subject};

const SEEDS: u64 = 10;

#[test]
fn ten_seeds_per_subject_give_finite_walks_that_read_back_as_amc() {
    for (subject, trials) in [
        ("07", ["01", "02"]),
        ("16", ["15", "16"]),
        ("35", ["01", "02"]),
        ("39", ["01", "02"]),
    ] {
        let skeleton = common::skeleton(subject);
        let motions: Vec<_> = trials
            .iter()
            .map(|t| common::motion(subject, t).1)
            .collect();
        let walks: Vec<TrainingWalk<'_>> = motions
            .iter()
            .map(|motion| TrainingWalk {
                name: subject,
                skeleton: &skeleton,
                motion,
            })
            .collect();
        let config = TrainConfig {
            restarts: 1,
            max_iter: 15,
            ..TrainConfig::default()
        };
        let model = train_subject(subject, &walks, &config).unwrap();
        let input = model.generation_input(&skeleton).unwrap();
        for seed in 0..SEEDS {
            let walk = generate(input, &GenerateOptions::new(2, seed, Method::Default))
                .unwrap_or_else(|e| panic!("subject {subject} seed {seed}: {e}"));
            let motion = walk.into_motion().unwrap();
            assert!(
                motion.values().iter().all(|v| v.is_finite()),
                "subject {subject} seed {seed}: non-finite value"
            );
            let amc = String::from_utf8(write_amc(&motion, Vec::new()).unwrap()).unwrap();
            let back = parse_amc_str(&amc, &skeleton)
                .unwrap_or_else(|e| panic!("subject {subject} seed {seed}: {e}"));
            assert_eq!(back.frames(), motion.frames());
            assert!(back.frames() > 100, "subject {subject} seed {seed}");
        }
    }
}
