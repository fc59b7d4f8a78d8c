//! Identification against large galleries, in process: `cargo bench --bench gallery_scale`.
//!
//! Four real models (07, 16, 35, 39 from three walks each) and synthetic subjects around them
//! (`support::member`) make galleries of 1,000 to 1,000,000 subjects (`GK_GALLERY_SIZES`
//! overrides; each gallery is the first N members of the largest). Eight real probes: a walk of
//! each enrolled subject that no model was trained on, and walks of four people never enrolled.
//! For each size: time to build the compact models, their bytes per model, the process's resident
//! memory with them, and the latency of identify under the default normalisation (the pipeline
//! the service runs: features, prescreen, HMM screen, exact scoring of the shortlist, decision),
//! p50/p99 over every probe's runs. Every probe is also scored exactly under every model of the
//! largest gallery (computed once, kept in `target/gallery_scale/`, re-checked on a sample at
//! load), and the answer is compared with that exhaustive ranking: the prescreen's recall (probes
//! whose exhaustive top 5 are all inside what it passes on), the worst prescreen rank of an
//! exhaustive top-5 model, and whether the top 5 (subjects and scores) and the decision are the
//! exhaustive ones for every probe. `GK_GALLERY_PROBES=39_04,10_04` keeps some of the probes;
//! `GK_GALLERY_UNCHECKED=1` times without the exhaustive comparison (reported as not measured).

#[path = "support/mod.rs"]
mod support;

use gaitkeeper::mocap::{Motion, Skeleton};
use gaitkeeper::model::SubjectModel;
use gaitkeeper::recognition::{
    CompactModel, Decision, GalleryEntry, IdentifyOptions, Layouts, PrescreenPolicy, ProbeFeatures,
    SampledProbe, assess_quality, finish, prescreen_medians, shipped_ubm, shortlist_gallery,
    ubm_ratio,
};
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

const TOP_K: usize = 5;
const PROBES: [(&str, &str); 8] = [
    ("07", "04"),
    ("16", "22"),
    ("35", "07"),
    ("39", "04"),
    ("02", "01"),
    ("05", "01"),
    ("06", "01"),
    ("10", "04"),
];

struct TestProbe {
    name: String,
    skeleton: Skeleton,
    motion: Motion,
    /// Exact normalised score under every member of the largest gallery.
    exact: Vec<f64>,
}

fn main() {
    let sizes = support::sizes("GK_GALLERY_SIZES", &[1_000, 10_000, 100_000, 1_000_000]);
    let largest = sizes.iter().copied().max().unwrap_or(0);
    let real = support::real_models();
    let options = IdentifyOptions::default();
    let chosen = std::env::var("GK_GALLERY_PROBES").unwrap_or_default();
    let probes: Vec<TestProbe> = PROBES
        .iter()
        .filter(|(subject, trial)| {
            chosen.is_empty()
                || chosen
                    .split(',')
                    .any(|p| p.trim() == format!("{subject}_{trial}"))
        })
        .map(|(subject, trial)| {
            let (skeleton, motion) = support::load(subject, trial);
            let name = format!("{subject}_{trial}");
            let exact = if std::env::var_os("GK_GALLERY_UNCHECKED").is_some() {
                Vec::new()
            } else {
                exhaustive(&real, &name, &motion, largest)
            };
            TestProbe {
                name,
                skeleton,
                motion,
                exact,
            }
        })
        .collect();
    let layouts = Layouts::default();
    println!(
        "| subjects | build s | bytes/model | RSS MiB | identify p50 ms | p99 ms | CPU ms per identify | prescreen keeps | prescreen recall | worst rank of a top-5 | same top-{TOP_K} and decision |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|");
    for &size in &sizes {
        let build = Instant::now();
        let one_pass = std::env::var_os("GK_GALLERY_ONE_PASS").is_some();
        let mut compact: Vec<CompactModel> = (0..size)
            .into_par_iter()
            .map(|i| {
                let model = support::member(&real, i);
                if one_pass {
                    CompactModel::of_model(&model, &layouts)
                } else {
                    CompactModel::from_model(&model, layouts.intern(&model.layout))
                }
                .expect("diagonal")
            })
            .collect();
        if !one_pass && std::env::var_os("GK_GALLERY_PRIMARY_ONLY").is_none() {
            compact
                .par_iter_mut()
                .enumerate()
                .for_each(|(i, c)| c.attach_cross_rig(&support::member(&real, i), &layouts));
        }
        let build_s = build.elapsed().as_secs_f64();
        let bytes = compact.iter().map(|c| c.memory_bytes()).sum::<usize>() / size.max(1);
        let rss = support::rss_mib();
        let entries: Vec<GalleryEntry<'_>> = compact.iter().map(GalleryEntry::Compact).collect();
        let runs = match size {
            s if s >= 1_000_000 => 5,
            s if s >= 100_000 => 10,
            _ => 25,
        };
        let mut times = Vec::new();
        let mut all_same = true;
        let cpu_before = cpu_s();
        for probe in &probes {
            let checked = !probe.exact.is_empty();
            let truth = if checked {
                top(&probe.exact[..size], TOP_K)
            } else {
                Vec::new()
            };
            for _ in 0..runs {
                let t0 = Instant::now();
                let quality = assess_quality(&probe.skeleton, &probe.motion, &options.quality);
                let mut features = ProbeFeatures::new(probe.motion.clone());
                let kept = shortlist_gallery(
                    &entries,
                    &mut features,
                    TOP_K + gaitkeeper::recognition::SHORTLIST_EXTRA,
                    options.normalisation,
                )
                .expect("shortlist");
                let models: Vec<SubjectModel> =
                    kept.iter().map(|&i| support::member(&real, i)).collect();
                let refs: Vec<&SubjectModel> = models.iter().collect();
                let answer = finish(&refs, &mut features, quality, &options).expect("finish");
                times.push(t0.elapsed().as_secs_f64() * 1e3);
                if !checked {
                    continue;
                }
                let subjects: Vec<String> = truth.iter().map(|&i| subject_of(&real, i)).collect();
                let same_top = answer.candidates.len() == truth.len()
                    && answer
                        .candidates
                        .iter()
                        .zip(&truth)
                        .zip(&subjects)
                        .all(|((c, &i), s)| c.subject == *s && c.score == probe.exact[i]);
                let expected =
                    if answer.quality.passed && probe.exact[truth[0]] >= options.threshold {
                        Decision::Match
                    } else {
                        Decision::Unknown
                    };
                if !(same_top && answer.decision == expected) {
                    all_same = false;
                    eprintln!(
                        "{} at {size}: got {:?} {:?}, exhaustive {:?} {:?}",
                        probe.name,
                        answer.decision,
                        answer
                            .candidates
                            .iter()
                            .map(|c| &c.subject)
                            .collect::<Vec<_>>(),
                        expected,
                        subjects
                    );
                }
            }
        }
        let cpu_ms = (cpu_s() - cpu_before) * 1e3 / times.len().max(1) as f64;
        let (keeps, recall, worst) = if probes.iter().all(|p| !p.exact.is_empty()) {
            prescreen_recall(&compact, &probes, size)
        } else {
            let keep = PrescreenPolicy::default().keep(size);
            all_same = false;
            (keep, "not measured".to_string(), 0)
        };
        times.sort_by(f64::total_cmp);
        println!(
            "| {size} | {build_s:.1} | {bytes} | {rss:.0} | {:.1} | {:.1} | {cpu_ms:.0} | {} | {} | {} | {} |",
            support::percentile(&times, 0.5),
            support::percentile(&times, 0.99),
            keeps.map_or("none".to_string(), |k| k.to_string()),
            recall,
            worst,
            if all_same { "yes" } else { "NO" }
        );
    }
}

/// The prescreen's shortlist size at `size` (`None` where it does not run), the fraction of
/// probes whose exhaustive top 5 it holds, and the worst prescreen rank (1-based) of an exhaustive
/// top-5 model over the probes.
fn prescreen_recall(
    compact: &[CompactModel],
    probes: &[TestProbe],
    size: usize,
) -> (Option<usize>, String, usize) {
    let refs: Vec<&CompactModel> = compact.iter().collect();
    let ubm = shipped_ubm().expect("background");
    let keep = PrescreenPolicy::default().keep(size);
    let (mut held, mut worst) = (0, 0);
    for probe in probes {
        let raw = ubm.raw_features(&probe.motion).expect("features");
        let background = ubm.frame_log_likelihoods(&raw).expect("background");
        let sampled = SampledProbe::new(&raw, Some(&background)).expect("sampled");
        let keys: Vec<f64> = prescreen_medians(&refs, &sampled)
            .into_iter()
            .zip(&refs)
            .map(|(m, c)| m.map_or(f64::NEG_INFINITY, |m| f64::from(m) / c.dims() as f64))
            .collect();
        let truth = top(&probe.exact[..size], TOP_K);
        let rank = truth
            .iter()
            .map(|&i| 1 + keys.iter().filter(|&&k| k > keys[i]).count())
            .max()
            .unwrap_or(0);
        worst = worst.max(rank);
        if rank <= keep.unwrap_or(size) {
            held += 1;
        }
    }
    (keep, format!("{held}/{}", probes.len()), worst)
}

/// Indices of the `n` highest scores, best first (ties by index).
fn top(scores: &[f64], n: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..scores.len()).collect();
    let cmp = |a: &usize, b: &usize| scores[*b].total_cmp(&scores[*a]).then(a.cmp(b));
    if order.len() > n {
        order.select_nth_unstable_by(n - 1, cmp);
        order.truncate(n);
    }
    order.sort_by(cmp);
    order
}

fn subject_of(real: &[SubjectModel], index: usize) -> String {
    if index < real.len() {
        real[index].subject.clone()
    } else {
        support::member(real, index).subject
    }
}

/// The exact normalised score (the default, the ratio against the background model) of a probe
/// under members `0..size`: from the cache when it holds them (after re-checking 64 of them),
/// else computed and cached.
fn exhaustive(real: &[SubjectModel], name: &str, motion: &Motion, size: usize) -> Vec<f64> {
    let ubm = shipped_ubm().expect("background");
    let raw = ubm.raw_features(motion).expect("features");
    let background = ubm.frame_log_likelihoods(&raw).expect("background");
    let score = |i: usize| -> f64 {
        let model = support::member(real, i);
        assert!(model.layout == ubm.layout);
        let frames = model.probe_log_likelihoods(&raw).expect("score");
        ubm_ratio(&frames, &background, model.layout.len()).expect("ratio")
    };
    let path = cache_dir().join(format!("exhaustive-{name}.f64"));
    let mut scores: Vec<f64> = std::fs::read(&path)
        .unwrap_or_default()
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    let step = (scores.len().min(size) / 64).max(1);
    for i in (0..scores.len().min(size)).step_by(step) {
        assert_eq!(scores[i], score(i), "stale cache {}", path.display());
    }
    if scores.len() >= size {
        scores.truncate(size);
        return scores;
    }
    let started = Instant::now();
    let more: Vec<f64> = (scores.len()..size).into_par_iter().map(score).collect();
    scores.extend(more);
    eprintln!(
        "exhaustive exact scoring of {name} under {size} models: {:.0} s",
        started.elapsed().as_secs_f64()
    );
    std::fs::create_dir_all(cache_dir()).expect("cache dir");
    let bytes: Vec<u8> = scores.iter().flat_map(|s| s.to_le_bytes()).collect();
    std::fs::write(&path, bytes).expect("cache");
    scores
}

fn cache_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/gallery_scale")
}

/// CPU seconds this process has used (user + system, all threads; 10 ms resolution).
pub fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<f64> = stat
        .rsplit(')')
        .next()
        .unwrap_or_default()
        .split_whitespace()
        .filter_map(|f| f.parse().ok())
        .collect();
    // After the command name: state is not a number, so utime and stime are entries 10 and 11.
    fields
        .get(10)
        .zip(fields.get(11))
        .map_or(f64::NAN, |(u, s)| (u + s) / 100.0)
}
