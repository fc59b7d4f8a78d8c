//! Shared by the gallery benchmarks: the four real models and synthetic subjects around them.

use gaitkeeper::mocap::{Motion, ReadOptions, Skeleton, read_amc_file, read_asf_file};
use gaitkeeper::model::{SubjectModel, TrainConfig, TrainingWalk, train_subject};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::path::{Path, PathBuf};

/// A trial's ASF and (gzip) AMC paths.
pub fn paths(subject: &str, trial: &str) -> (PathBuf, PathBuf) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/cmu/subjects")
        .join(subject);
    (
        dir.join(format!("{subject}.asf")),
        dir.join(format!("{subject}_{trial}.amc.gz")),
    )
}

/// A trial, read.
pub fn load(subject: &str, trial: &str) -> (Skeleton, Motion) {
    let (asf, amc) = paths(subject, trial);
    let skeleton = read_asf_file(&asf, &ReadOptions::default()).expect("asf");
    let motion = read_amc_file(&amc, &skeleton, &ReadOptions::default()).expect("amc");
    (skeleton, motion)
}

/// Models of 07, 16, 35 and 39 from three walks each (no generation style: smaller).
pub fn real_models() -> Vec<SubjectModel> {
    let mut models = four_models();
    for model in &mut models {
        model.style = None;
    }
    models
}

/// Models of 07, 16, 35 and 39 from three walks each as the service stores them: generation
/// style included (real-sized, about 88 KB of JSON each) and calibrated on the cohort.
#[allow(dead_code)]
pub fn trained_models() -> Vec<SubjectModel> {
    let mut models = four_models();
    for model in &mut models {
        gaitkeeper::recognition::calibrate(model);
        model.validate().expect("a trained model passes its checks");
    }
    models
}

fn four_models() -> Vec<SubjectModel> {
    [
        ("07", ["01", "02", "03"]),
        ("16", ["15", "16", "21"]),
        ("35", ["01", "02", "05"]),
        ("39", ["01", "02", "03"]),
    ]
    .iter()
    .map(|(subject, trials)| {
        let data: Vec<_> = trials.iter().map(|t| load(subject, t)).collect();
        let walks: Vec<TrainingWalk<'_>> = data
            .iter()
            .zip(trials)
            .map(|((skeleton, motion), name)| TrainingWalk {
                name,
                skeleton,
                motion,
            })
            .collect();
        train_subject(subject, &walks, &TrainConfig::default()).expect("train")
    })
    .collect()
}

/// Gallery member `index`: the real models first, then synthetic subjects, each a copy of a real
/// model with its mean pose shifted by half a within-subject standard deviation per channel and
/// its spreads widened by up to 20 % (deterministic; narrower would go under the scale floor),
/// and its cross-rig model likewise.
pub fn member(real: &[SubjectModel], index: usize) -> SubjectModel {
    if index < real.len() {
        return real[index].clone();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(index as u64);
    let mut model = real[index % real.len()].clone();
    model.rename(&format!("syn{index:06}"));
    let shift = Normal::new(0.0, 0.5).expect("normal");
    let mut perturb = |normalisation: &mut gaitkeeper::features::Normalisation| {
        for d in 0..normalisation.dims() {
            let scale = normalisation.scale[d];
            normalisation.mean[d] += shift.sample(&mut rng) * scale;
            normalisation.scale[d] = scale * rng.random_range(1.0..1.2);
        }
    };
    perturb(&mut model.normalisation);
    if let Some(cross_rig) = model.cross_rig.as_deref_mut() {
        perturb(&mut cross_rig.normalisation);
    }
    model
}

/// Resident memory of this process, MiB.
pub fn rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// The `p` quantile of sorted values (nearest rank).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// Sizes from `variable` (comma separated), else `default`.
pub fn sizes(variable: &str, default: &[usize]) -> Vec<usize> {
    std::env::var(variable)
        .ok()
        .map(|s| s.split(',').filter_map(|n| n.trim().parse().ok()).collect())
        .unwrap_or_else(|| default.to_vec())
}

/// Drops a file's pages from the page cache (`dd iflag=nocache`, i.e. `posix_fadvise(DONTNEED)`
/// on the whole file), so the next read comes from the disk. Without root, the only way to get a
/// cold file; writes are synced first so every page is clean and can go.
#[allow(dead_code)]
pub fn drop_from_page_cache(path: &Path) {
    let synced = std::process::Command::new("sync").status();
    let dropped = std::process::Command::new("dd")
        .arg(format!("if={}", path.display()))
        .args(["iflag=nocache", "count=0", "status=none"])
        .status();
    if !(synced.is_ok_and(|s| s.success()) && dropped.is_ok_and(|s| s.success())) {
        eprintln!("warning: {} may still be in the page cache", path.display());
    }
}
