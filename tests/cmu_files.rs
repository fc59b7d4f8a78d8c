//! Every shipped CMU trial parses, has the frames `index.tsv` lists, and round-trips through the writer.

mod common;

use gaitkeeper::mocap::{ReadOptions, parse_amc, read_amc_file, write_amc};

#[test]
fn every_trial_parses_with_the_indexed_frames() {
    let trials = common::trials();
    assert_eq!(trials.len(), 36);
    for trial in &trials {
        let skeleton = common::skeleton(&trial.subject);
        assert_eq!(skeleton.bones.len(), 30, "{}", trial.name());
        let motion = read_amc_file(&trial.amc_path(), &skeleton, &ReadOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(motion.frames(), trial.frames, "{}", trial.name());
        assert_eq!(motion.first_frame, trial.first_frame, "{}", trial.name());
        assert_eq!(motion.last_frame(), trial.last_frame, "{}", trial.name());
        assert_eq!(motion.layout.segments.len(), 29, "{}", trial.name());
        assert_eq!(motion.layout.width(), 62, "{}", trial.name());
        assert!(motion.warnings.is_empty());
        assert!(motion.values().iter().all(|v| v.is_finite()));
    }
}

#[test]
fn write_then_read_gives_identical_values() {
    for trial in common::trials() {
        let skeleton = common::skeleton(&trial.subject);
        let motion = read_amc_file(&trial.amc_path(), &skeleton, &ReadOptions::default()).unwrap();
        let text = write_amc(&motion, Vec::new()).unwrap();
        let again = parse_amc(text.as_slice(), &skeleton, &ReadOptions::default()).unwrap();
        assert_eq!(again.first_frame, motion.first_frame, "{}", trial.name());
        assert_eq!(again.layout, motion.layout, "{}", trial.name());
        assert_eq!(again.comments, motion.comments, "{}", trial.name());
        let same_bits = motion
            .values()
            .iter()
            .zip(again.values())
            .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(
            same_bits && again.values().len() == motion.values().len(),
            "{}",
            trial.name()
        );
    }
}

#[test]
fn crlf_trial_reads_like_lf() {
    let (skeleton, motion) = common::motion("35", "01");
    let lf = write_amc(&motion, Vec::new()).unwrap();
    let crlf = String::from_utf8(lf).unwrap().replace('\n', "\r\n");
    let again = parse_amc(crlf.as_bytes(), &skeleton, &ReadOptions::default()).unwrap();
    assert_eq!(again.values(), motion.values());
}
