//! Side-by-side benchmark: gaitkeeper's HMM engine against hmmlearn 0.3.3 on identical data, in one
//! run. `cargo bench --bench hmm_vs_hmmlearn` generates the data (3 sequences x 600 frames x 56 dims
//! from a 4-state cyclic model), writes it to a temp file, runs `python3 scripts/hmmlearn_bench.py
//! FILE` single-threaded, times ours (median of 5) and prints both times and the ratio.

use std::process::Command;
use std::time::Instant;

use gaitkeeper::hmm::{
    Covariance, CovarianceKind, FitOptions, GaussianHmm, Topology, fit, fit_from, score_many,
};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};

const D: usize = 56;
const S: usize = 4;
const T: usize = 600;
const REPEATS: usize = 5;
const FIXED_ITERATIONS: usize = 20;
const MANY_DIAG: usize = 1000;
const MANY_FULL: usize = 100;

fn model(kind: CovarianceKind, topology: Topology, shift: f64, scale: f64) -> GaussianHmm {
    let means = (0..S)
        .map(|j| {
            DVector::from_fn(D, |k, _| {
                3.0 * ((j * 7 + k) as f64 * 0.37).sin() + shift * ((k + j) as f64).cos()
            })
        })
        .collect();
    let covs = (0..S)
        .map(|j| match kind {
            CovarianceKind::Diagonal => Covariance::Diagonal(DVector::from_fn(D, |k, _| {
                scale * (0.5 + ((j + k) % 5) as f64 * 0.2)
            })),
            _ => {
                let a =
                    DMatrix::from_fn(D, D, |r, c| ((r * 13 + c * 7 + j * 3) as f64 * 0.1).sin());
                Covariance::Full(
                    (&a * a.transpose() / D as f64 + DMatrix::identity(D, D) * 0.5) * scale,
                )
            }
        })
        .collect();
    let transmat = match topology {
        Topology::Cyclic => DMatrix::from_fn(S, S, |i, j| {
            if i == j {
                0.9
            } else if j == (i + 1) % S {
                0.1
            } else {
                0.0
            }
        }),
        _ => DMatrix::from_fn(S, S, |i, j| if i == j { 0.7 } else { 0.1 }),
    };
    GaussianHmm::from_parts(
        DVector::from_element(S, 1.0 / S as f64),
        transmat,
        topology,
        means,
        covs,
    )
    .unwrap()
}

fn params(m: &GaussianHmm) -> Value {
    let rows = |x: &DMatrix<f64>| {
        (0..x.nrows())
            .map(|i| x.row(i).iter().copied().collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    let covars: Value = match m.covariance_kind() {
        CovarianceKind::Diagonal => json!(
            (0..S)
                .map(|j| m
                    .covariance(j)
                    .diagonal()
                    .iter()
                    .copied()
                    .collect::<Vec<_>>())
                .collect::<Vec<_>>()
        ),
        _ => json!((0..S).map(|j| rows(&m.covariance(j))).collect::<Vec<_>>()),
    };
    json!({
        "startprob": m.startprob().iter().copied().collect::<Vec<_>>(),
        "transmat": rows(m.transmat()),
        "means": rows(&m.means().transpose()),
        "covars": covars,
    })
}

fn median(repeats: usize, mut f: impl FnMut() -> f64) -> f64 {
    let mut v: Vec<f64> = (0..repeats).map(|_| f()).collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time(mut f: impl FnMut()) -> f64 {
    let t0 = Instant::now();
    f();
    t0.elapsed().as_secs_f64()
}

fn row(what: &str, ours: f64, theirs: Option<f64>) {
    match theirs {
        Some(h) => println!(
            "| {what:<44} | {:>12.4} ms | {:>12.4} ms | {:>9.1}x |",
            h * 1e3,
            ours * 1e3,
            h / ours
        ),
        None => println!(
            "| {what:<44} | {:>15} | {:>12.4} ms | {:>10} |",
            "n/a",
            ours * 1e3,
            "n/a"
        ),
    }
}

fn main() {
    let truth_full = model(CovarianceKind::Full, Topology::Cyclic, 0.0, 1.0);
    let truth_diag = model(CovarianceKind::Diagonal, Topology::Cyclic, 0.0, 1.0);
    let mut rng = ChaCha8Rng::seed_from_u64(2004);
    let data: Vec<DMatrix<f64>> = (0..3)
        .map(|_| truth_full.sample(T, &mut rng).observations)
        .collect();
    let start_diag = model(CovarianceKind::Diagonal, Topology::Ergodic, 0.3, 1.5);
    let start_full = model(CovarianceKind::Full, Topology::Ergodic, 0.3, 1.5);
    let many_diag: Vec<GaussianHmm> = (0..MANY_DIAG)
        .map(|i| {
            model(
                CovarianceKind::Diagonal,
                Topology::Cyclic,
                0.001 * i as f64,
                1.0 + 0.0005 * i as f64,
            )
        })
        .collect();
    let many_full: Vec<GaussianHmm> = (0..MANY_FULL)
        .map(|i| {
            model(
                CovarianceKind::Full,
                Topology::Cyclic,
                0.01 * i as f64,
                1.0 + 0.005 * i as f64,
            )
        })
        .collect();

    let file =
        std::env::temp_dir().join(format!("gaitkeeper_hmm_bench_{}.json", std::process::id()));
    let payload = json!({
        "repeats": REPEATS,
        "fixed_iterations": FIXED_ITERATIONS,
        "sequences": data.iter().map(|x| (0..x.nrows()).map(|i| x.row(i).iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "start_diag": params(&start_diag), "start_full": params(&start_full),
        "planted_diag": params(&truth_diag), "planted_full": params(&truth_full),
        "many_diag": many_diag.iter().map(params).collect::<Vec<_>>(),
        "many_full": many_full.iter().map(params).collect::<Vec<_>>(),
    });
    std::fs::write(&file, serde_json::to_vec(&payload).unwrap()).unwrap();
    eprintln!("running hmmlearn on {} ...", file.display());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/hmmlearn_bench.py");
    let theirs: Option<Value> = Command::new("python3")
        .arg(script)
        .arg(&file)
        .env("OMP_NUM_THREADS", "1")
        .env("OPENBLAS_NUM_THREADS", "1")
        .env("MKL_NUM_THREADS", "1")
        .output()
        .ok()
        .and_then(|o| {
            if !o.status.success() {
                eprintln!(
                    "hmmlearn bench failed: {}",
                    String::from_utf8_lossy(&o.stderr)
                );
                return None;
            }
            serde_json::from_slice(&o.stdout).ok()
        });
    let _ = std::fs::remove_file(&file);
    if theirs.is_none() {
        eprintln!("hmmlearn side missing (no python3/hmmlearn?): timing ours only");
    }
    let h = |k: &str| theirs.as_ref().and_then(|v| v[k].as_f64());

    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let cores = rayon::current_num_threads();
    println!(
        "\nHMM engine vs hmmlearn {} (one thread), {} x {T} frames x {D} dims, {S} states; median of {REPEATS}",
        theirs
            .as_ref()
            .and_then(|v| v["hmmlearn_version"].as_str())
            .unwrap_or("(missing)"),
        data.len()
    );
    println!(
        "| {:<44} | {:>15} | {:>15} | {:>10} |",
        "what", "hmmlearn", "gaitkeeper", "ratio"
    );
    println!("|{:-<46}|{:-<17}|{:-<17}|{:-<12}|", "", "", "", "");
    for (kind, start, name) in [
        (CovarianceKind::Diagonal, &start_diag, "diag"),
        (CovarianceKind::Full, &start_full, "full"),
    ] {
        let o = FitOptions::new(S).max_iter(FIXED_ITERATIONS).tol(1e-300);
        for (label, threads) in [("1 thread", true), ("all cores", false)] {
            let per_iter = median(REPEATS, || {
                let run = || fit_from(start, &data, &o).unwrap().1;
                let r = if threads { one.install(run) } else { run() };
                r.elapsed_ms * 1e-3 / r.iterations.max(1) as f64
            });
            row(
                &format!("EM iteration, {name} ({label})"),
                per_iter,
                h(&format!("em_iteration_{name}_s")),
            );
        }
        let mut iters = 0;
        let opts = FitOptions::new(S).covariance(kind).max_iter(100).tol(1e-7);
        let t = median(REPEATS, || {
            time(|| iters = fit(&data, &opts).unwrap().1.iterations)
        });
        let theirs_iters = theirs
            .as_ref()
            .and_then(|v| v[format!("fit_{name}_iterations")].as_u64())
            .unwrap_or(0);
        row(
            &format!("whole fit, {name} (ours {iters} it, hmmlearn {theirs_iters} it)"),
            t,
            h(&format!("fit_{name}_s")),
        );
    }
    for (name, m) in [("diag", &truth_diag), ("full", &truth_full)] {
        let x = &data[0];
        row(
            &format!("score 600 frames, {name}"),
            median(REPEATS, || {
                time(|| {
                    m.log_likelihood(x).unwrap();
                })
            }),
            h(&format!("score_{name}_s")),
        );
        row(
            &format!("Viterbi 600 frames, {name}"),
            median(REPEATS, || {
                time(|| {
                    m.decode(x).unwrap();
                })
            }),
            h(&format!("viterbi_{name}_s")),
        );
        let mut r = ChaCha8Rng::seed_from_u64(0);
        row(
            &format!("sample 600 frames, {name}"),
            median(REPEATS, || {
                time(|| {
                    m.sample(T, &mut r);
                })
            }),
            h(&format!("sample_{name}_s")),
        );
    }
    for (name, models) in [("diag", &many_diag), ("full", &many_full)] {
        let refs: Vec<&GaussianHmm> = models.iter().collect();
        let x = &data[0];
        let single = median(REPEATS, || {
            one.install(|| {
                time(|| {
                    score_many(&refs, x);
                })
            })
        });
        let all = median(REPEATS, || {
            time(|| {
                score_many(&refs, x);
            })
        });
        row(
            &format!("1 seq vs {} {name} models (1 thread)", refs.len()),
            single,
            h(&format!("score_many_{name}_s")),
        );
        row(
            &format!("1 seq vs {} {name} models ({cores} threads)", refs.len()),
            all,
            h(&format!("score_many_{name}_s")),
        );
    }
}
