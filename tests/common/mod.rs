//! Shared helpers for integration tests: the shipped CMU trials and their index.
#![allow(dead_code)]

use gaitkeeper::mocap::{Motion, ReadOptions, Skeleton, read_amc_file, read_asf_file};
use gaitkeeper::model::{SubjectModel, TrainConfig, TrainingWalk, train_subject};
use std::path::PathBuf;

/// One row of `data/cmu/index.tsv`.
pub struct Trial {
    pub subject: String,
    pub trial: String,
    pub frames: usize,
    pub first_frame: u64,
    pub last_frame: u64,
}

impl Trial {
    pub fn amc_path(&self) -> PathBuf {
        data_dir().join(format!(
            "subjects/{0}/{0}_{1}.amc.gz",
            self.subject, self.trial
        ))
    }

    pub fn asf_path(&self) -> PathBuf {
        asf_path(&self.subject)
    }

    pub fn name(&self) -> String {
        format!("{}_{}", self.subject, self.trial)
    }
}

pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/cmu")
}

pub fn asf_path(subject: &str) -> PathBuf {
    data_dir().join(format!("subjects/{subject}/{subject}.asf"))
}

pub fn amc_path(subject: &str, trial: &str) -> PathBuf {
    data_dir().join(format!("subjects/{subject}/{subject}_{trial}.amc.gz"))
}

pub fn trials() -> Vec<Trial> {
    let text = std::fs::read_to_string(data_dir().join("index.tsv")).expect("index.tsv");
    text.lines()
        .skip(1)
        .filter(|line| !line.trim().is_empty())
        .map(|line| {
            let cols: Vec<&str> = line.split('\t').collect();
            Trial {
                subject: cols[0].to_string(),
                trial: cols[1].to_string(),
                frames: cols[3].parse().expect("frames"),
                first_frame: cols[5].parse().expect("first_frame"),
                last_frame: cols[6].parse().expect("last_frame"),
            }
        })
        .collect()
}

pub fn skeleton(subject: &str) -> Skeleton {
    read_asf_file(&asf_path(subject), &ReadOptions::default()).expect("skeleton")
}

pub fn motion(subject: &str, trial: &str) -> (Skeleton, Motion) {
    let skeleton = skeleton(subject);
    let motion = read_amc_file(
        &amc_path(subject, trial),
        &skeleton,
        &ReadOptions::default(),
    )
    .expect("motion");
    (skeleton, motion)
}

/// `subject`'s model trained on the given trials of its own.
pub fn train(subject: &str, trials: &[&str], config: &TrainConfig) -> SubjectModel {
    let data: Vec<_> = trials.iter().map(|t| motion(subject, t)).collect();
    let walks: Vec<TrainingWalk<'_>> = data
        .iter()
        .zip(trials)
        .map(|((skeleton, motion), name)| TrainingWalk {
            name,
            skeleton,
            motion,
        })
        .collect();
    train_subject(subject, &walks, config).expect("training")
}

/// `data/cmu-bvh/SS/SS_TT.bvh.gz`: Hahne's BVH conversion of the same trial.
pub fn bvh_path(subject: &str, trial: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("data/cmu-bvh/{subject}/{subject}_{trial}.bvh.gz"))
}

/// The rig and motion of a shipped BVH conversion.
pub fn bvh_capture(subject: &str, trial: &str) -> gaitkeeper::mocap::bvh::BvhCapture {
    gaitkeeper::mocap::read_bvh_file(&bvh_path(subject, trial), &ReadOptions::default())
        .expect("bvh")
}

/// Runs the `gaitkeeper` binary with `args`; fails the test (with its stderr) unless it succeeds.
pub fn gaitkeeper(args: &[&std::ffi::OsStr]) -> std::process::Output {
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_gaitkeeper"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}
