//! Builds the shipped impostor cohort (every person) and universal background models (everyone but
//! the four people the walk-through and tests enroll; one of joint angles, one of segment
//! directions) from `data/cmu`: `cargo run --example build_cohort` writes
//! `data/cohort/cohort.bin.gz`, `data/cohort/ubm.json.gz` and `data/cohort/ubm_segments.json.gz`.

use anyhow::{Context, Result, ensure};
use gaitkeeper::features::{FeatureLayout, extract_features, segment_features, segment_layout};
use gaitkeeper::mocap::{ReadOptions, read_amc_file, read_asf_file};
use gaitkeeper::model::{TrainConfig, train_from_features};
use gaitkeeper::recognition::Cohort;
use std::io::Write;
use std::path::PathBuf;

/// Hidden states of the background model (twice a person's: it covers many gaits).
const UBM_STATES: usize = 8;

/// People left out of the background model: the four the README walk-through and the tests
/// enroll. A background must not hold the people it is compared with (a deployment's enrolled
/// people are never in it); the Z-norm cohort keeps everyone and leaves out a model's own person.
const NOT_IN_BACKGROUND: [&str; 4] = ["07", "16", "35", "39"];

fn main() -> Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let data = root.join("data/cmu");
    let index = std::fs::read_to_string(data.join("index.tsv")).context("index.tsv")?;
    let mut layout: Option<FeatureLayout> = None;
    let mut walks = Vec::new();
    let mut segment_walks = Vec::new();
    for line in index.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let cols: Vec<&str> = line.split('\t').collect();
        let (person, trial) = (cols[0], cols[1]);
        let asf = data.join(format!("subjects/{person}/{person}.asf"));
        let amc = data.join(format!("subjects/{person}/{person}_{trial}.amc.gz"));
        let skeleton = read_asf_file(&asf, &ReadOptions::default())?;
        let motion = read_amc_file(&amc, &skeleton, &ReadOptions::default())?;
        let own = FeatureLayout::joint_angles(&skeleton);
        let layout = layout.get_or_insert_with(|| own.clone());
        ensure!(*layout == own, "{person}: another joint layout");
        let raw = extract_features(&motion, layout)?;
        walks.push((person.to_string(), format!("{person}_{trial}"), raw));
        if !NOT_IN_BACKGROUND.contains(&person) {
            let segments = segment_features(&skeleton, &motion)?;
            segment_walks.push((person.to_string(), format!("{person}_{trial}"), segments));
        }
    }
    let layout = layout.context("no walks")?;
    let cohort = Cohort::from_walks(layout.clone(), &walks);
    let bytes = cohort.to_gzip();
    let back = Cohort::from_gzip(&bytes)?;
    ensure!(
        back.walks.len() == cohort.walks.len(),
        "round trip lost walks"
    );
    for (a, b) in cohort.walks.iter().zip(&back.walks) {
        let error = (&a.raw - &b.raw).abs().max();
        ensure!(error <= 0.0051, "{}: quantisation error {error}", a.name);
    }
    let out = root.join("data/cohort");
    std::fs::create_dir_all(&out)?;
    std::fs::write(out.join("cohort.bin.gz"), &bytes)?;
    println!(
        "cohort: {} windows of {} people, {} bytes",
        back.walks.len(),
        back.people().len(),
        bytes.len()
    );
    let config = TrainConfig {
        n_states: UBM_STATES,
        ..TrainConfig::default()
    };
    let background = back.without(&NOT_IN_BACKGROUND);
    let names = background.walks.iter().map(|w| w.name.clone()).collect();
    let raw: Vec<_> = background.walks.iter().map(|w| w.raw.clone()).collect();
    let ubm = train_from_features("ubm", layout, names, &raw, &config)?;
    write_model(&out.join("ubm.json.gz"), &ubm)?;
    println!(
        "ubm: {UBM_STATES} states, {} windows of {}",
        background.walks.len(),
        background.people().join(" "),
    );
    // The same people's windows in the segment layout (cut as the cohort cuts them).
    let segments = Cohort::from_walks(segment_layout(), &segment_walks);
    let names = segments.walks.iter().map(|w| w.name.clone()).collect();
    let raw: Vec<_> = segments.walks.iter().map(|w| w.raw.clone()).collect();
    let ubm = train_from_features("ubm", segment_layout(), names, &raw, &config)?;
    write_model(&out.join("ubm_segments.json.gz"), &ubm)?;
    println!(
        "segment ubm: {UBM_STATES} states, {} windows of {}",
        segments.walks.len(),
        segments.people().join(" "),
    );
    Ok(())
}

/// Writes a model as gzip-compressed JSON.
fn write_model(path: &std::path::Path, model: &gaitkeeper::model::SubjectModel) -> Result<()> {
    let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    encoder.write_all(model.to_json().as_bytes())?;
    let gzip = encoder.finish()?;
    std::fs::write(path, &gzip)?;
    println!("{}: {} bytes", path.display(), gzip.len());
    Ok(())
}
