//! Identification against large galleries, in process: `cargo bench --bench gallery_scale`.
//!
//! Four real models (07, 16, 35, 39 from three walks each) and synthetic subjects around them
//! (`support::member`) make galleries of 1,000, 10,000 and 100,000 subjects
//! (`GK_GALLERY_SIZES=1000,10000` overrides). For each: time to build the compact models, their
//! memory, and the latency of identifying a 410-frame walk (39_04): screening every compact model,
//! then exact scoring of the shortlist. The exhaustive exact ranking is computed once per gallery
//! to check that the shortlist finds the same top candidates.

#[path = "support/mod.rs"]
mod support;

use gaitkeeper::model::SubjectModel;
use gaitkeeper::recognition::{CompactModel, Layouts, Probe, score_gallery, shortlist};
use std::time::Instant;

const TOP_K: usize = 5;
const SHORTLIST: usize = TOP_K + 16;

fn main() {
    let sizes = support::sizes("GK_GALLERY_SIZES", &[1_000, 10_000, 100_000]);
    let real = support::real_models();
    let layouts = Layouts::default();
    let (_, probe_motion) = support::load("39", "04");
    println!(
        "| subjects | build s | compact MiB | process RSS MiB | identify p50 ms | p99 ms | screen p50 ms | exact p50 ms | same top-{TOP_K} as exhaustive |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|:---:|");
    for &size in &sizes {
        let build = Instant::now();
        let compact: Vec<CompactModel> = (0..size)
            .map(|i| {
                let model = support::member(&real, i);
                CompactModel::from_model(&model, layouts.intern(&model.layout)).expect("diagonal")
            })
            .collect();
        let build_s = build.elapsed().as_secs_f64();
        let compact_mib =
            compact.iter().map(|c| c.memory_bytes()).sum::<usize>() as f64 / 1048576.0;
        let rss = support::rss_mib();
        let refs: Vec<&CompactModel> = compact.iter().collect();
        let runs = if size >= 100_000 { 20 } else { 50 };
        let (mut total, mut screen, mut exact) = (Vec::new(), Vec::new(), Vec::new());
        let mut ranked = Vec::new();
        for _ in 0..runs {
            let t0 = Instant::now();
            let raw = real[0].raw_features(&probe_motion).expect("features");
            let (best, unscreened) = shortlist(&refs, &Probe::new(&raw), SHORTLIST);
            assert!(unscreened.is_empty());
            let t1 = Instant::now();
            let models: Vec<SubjectModel> = best
                .iter()
                .map(|s| support::member(&real, s.index))
                .collect();
            let model_refs: Vec<&SubjectModel> = models.iter().collect();
            ranked = score_gallery(&model_refs, &probe_motion).expect("score");
            ranked.truncate(TOP_K);
            let t2 = Instant::now();
            screen.push((t1 - t0).as_secs_f64() * 1e3);
            exact.push((t2 - t1).as_secs_f64() * 1e3);
            total.push((t2 - t0).as_secs_f64() * 1e3);
        }
        let mut exhaustive: Vec<(f64, String)> = Vec::new();
        for start in (0..size).step_by(4096) {
            let models: Vec<SubjectModel> = (start..(start + 4096).min(size))
                .map(|i| support::member(&real, i))
                .collect();
            let model_refs: Vec<&SubjectModel> = models.iter().collect();
            for c in score_gallery(&model_refs, &probe_motion).expect("score") {
                exhaustive.push((c.score, c.subject));
            }
            exhaustive.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
            exhaustive.truncate(TOP_K);
        }
        let same = ranked
            .iter()
            .map(|c| (c.score, c.subject.clone()))
            .eq(exhaustive.iter().cloned());
        for v in [&mut total, &mut screen, &mut exact] {
            v.sort_by(f64::total_cmp);
        }
        println!(
            "| {size} | {build_s:.2} | {compact_mib:.0} | {rss:.0} | {:.1} | {:.1} | {:.1} | {:.1} | {} |",
            support::percentile(&total, 0.5),
            support::percentile(&total, 0.99),
            support::percentile(&screen, 0.5),
            support::percentile(&exact, 0.5),
            if same { "yes" } else { "NO" }
        );
    }
}
