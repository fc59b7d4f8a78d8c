//! Identification against large galleries, in process: `cargo bench --bench gallery_scale`.
//!
//! Four real models (07, 16, 35, 39 from three walks each) and synthetic subjects around them
//! (each a copy of one real model with its mean pose shifted by half a within-subject standard
//! deviation per channel and its spreads scaled by up to ±10 %) make galleries of 1,000, 10,000
//! and 100,000 subjects. For each: time to build the compact models, their memory, the process's
//! resident memory, and the latency of identifying a 410-frame walk (39_04): screening every
//! compact model, then exact scoring of the shortlist. The exhaustive exact ranking is computed
//! once per gallery to check that the shortlist finds the same top candidates with the same scores.
//! `GK_GALLERY_SIZES=1000,10000` overrides the sizes.

use gaitkeeper::features::FeatureLayout;
use gaitkeeper::mocap::{ReadOptions, read_amc_file, read_asf_file};
use gaitkeeper::model::{SubjectModel, TrainConfig, TrainingWalk, train_subject};
use gaitkeeper::recognition::{CompactModel, Probe, score_gallery, shortlist};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

const TOP_K: usize = 5;
const SHORTLIST: usize = TOP_K + 16;

fn load(subject: &str, trial: &str) -> (gaitkeeper::mocap::Skeleton, gaitkeeper::mocap::Motion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/cmu/subjects")
        .join(subject);
    let skeleton =
        read_asf_file(&dir.join(format!("{subject}.asf")), &ReadOptions::default()).expect("asf");
    let motion = read_amc_file(
        &dir.join(format!("{subject}_{trial}.amc.gz")),
        &skeleton,
        &ReadOptions::default(),
    )
    .expect("amc");
    (skeleton, motion)
}

fn real_models() -> Vec<SubjectModel> {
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
        let mut model = train_subject(subject, &walks, &TrainConfig::default()).expect("train");
        model.style = None;
        model
    })
    .collect()
}

/// Synthetic subject `index` around one of the real models (deterministic).
fn synthetic(real: &[SubjectModel], index: usize) -> SubjectModel {
    let mut rng = ChaCha8Rng::seed_from_u64(index as u64);
    let mut model = real[index % real.len()].clone();
    model.subject = format!("syn{index:06}");
    let shift = Normal::new(0.0, 0.5).expect("normal");
    for d in 0..model.normalisation.dims() {
        let scale = model.normalisation.scale[d];
        model.normalisation.mean[d] += shift.sample(&mut rng) * scale;
        model.normalisation.scale[d] = scale * rng.random_range(0.9..1.1);
    }
    model
}

fn rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let sizes: Vec<usize> = std::env::var("GK_GALLERY_SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|n| n.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![1_000, 10_000, 100_000]);
    let started = Instant::now();
    let real = real_models();
    println!(
        "trained 4 real models in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    let layout = Arc::new(real[0].layout.clone());
    let (probe_skeleton, probe_motion) = load("39", "04");
    let _ = &probe_skeleton;
    println!(
        "| subjects | build s | compact MiB | RSS MiB | identify p50 ms | p99 ms | screen ms | exact ms | same top-{TOP_K} |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|:---:|");
    for &size in &sizes {
        let rss_before = rss_mib();
        let build = Instant::now();
        let compact: Vec<CompactModel> = (0..size)
            .map(|i| {
                let model = if i < real.len() {
                    real[i].clone()
                } else {
                    synthetic(&real, i)
                };
                CompactModel::from_model(&model, Arc::clone(&layout)).expect("diagonal model")
            })
            .collect();
        let build_s = build.elapsed().as_secs_f64();
        let compact_mib =
            compact.iter().map(|c| c.memory_bytes()).sum::<usize>() as f64 / 1048576.0;
        let rss = rss_mib() - rss_before;
        let refs: Vec<&CompactModel> = compact.iter().collect();
        let runs = if size >= 100_000 { 15 } else { 40 };
        let mut total = Vec::new();
        let mut screen_ms = Vec::new();
        let mut exact_ms = Vec::new();
        let mut last = Vec::new();
        for _ in 0..runs {
            let t0 = Instant::now();
            let raw = real[0].raw_features(&probe_motion).expect("features");
            let probe = Probe::new(&raw);
            let (short, unscreened) = shortlist(&refs, &probe, SHORTLIST);
            assert!(unscreened.is_empty());
            let t1 = Instant::now();
            let models: Vec<SubjectModel> = short
                .iter()
                .map(|s| {
                    if s.index < real.len() {
                        real[s.index].clone()
                    } else {
                        synthetic(&real, s.index)
                    }
                })
                .collect();
            let model_refs: Vec<&SubjectModel> = models.iter().collect();
            let mut ranked = score_gallery(&model_refs, &probe_motion).expect("score");
            ranked.truncate(TOP_K);
            let t2 = Instant::now();
            screen_ms.push((t1 - t0).as_secs_f64() * 1e3);
            exact_ms.push((t2 - t1).as_secs_f64() * 1e3);
            total.push((t2 - t0).as_secs_f64() * 1e3);
            last = ranked;
        }
        // The exhaustive exact ranking, for the check.
        let exhaustive_top: Vec<String> = {
            let mut best: Vec<(f64, String)> = Vec::new();
            for start in (0..size).step_by(4096) {
                let models: Vec<SubjectModel> = (start..(start + 4096).min(size))
                    .map(|i| {
                        if i < real.len() {
                            real[i].clone()
                        } else {
                            synthetic(&real, i)
                        }
                    })
                    .collect();
                let model_refs: Vec<&SubjectModel> = models.iter().collect();
                for c in score_gallery(&model_refs, &probe_motion).expect("score") {
                    best.push((c.score, c.subject));
                }
                best.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
                best.truncate(TOP_K);
            }
            best.into_iter().map(|(_, s)| s).collect()
        };
        let same = last.iter().map(|c| c.subject.clone()).collect::<Vec<_>>() == exhaustive_top;
        for v in [&mut total, &mut screen_ms, &mut exact_ms] {
            v.sort_by(f64::total_cmp);
        }
        println!(
            "| {size} | {build_s:.2} | {compact_mib:.0} | {rss:.0} | {:.1} | {:.1} | {:.1} | {:.1} | {} |",
            percentile(&total, 0.5),
            percentile(&total, 0.99),
            percentile(&screen_ms, 0.5),
            percentile(&exact_ms, 0.5),
            if same { "yes" } else { "NO" }
        );
        if !same {
            println!(
                "  shortlist top: {:?}\n  exhaustive top: {exhaustive_top:?}",
                last.iter()
                    .map(|c| (&c.subject, c.score))
                    .collect::<Vec<_>>()
            );
        }
        drop(refs);
        drop(compact);
    }
    let _ = FeatureLayout::columns(0);
}
