//! Side-by-side benchmark: gaitkeeper's HMM engine against hmmlearn 0.3.3 on identical data, in one
//! run. `cargo bench --bench hmm_vs_hmmlearn` loads the normalised joint angles of the first three
//! walks of subject 07 (what `gaitkeeper train` fits) and generates a synthetic set (3 sequences x
//! 600 frames x 56 dims from a 4-state cyclic model), writes them to a temp file, runs
//! `scripts/hmmlearn_bench.py FILE` single-threaded with hmmlearn 0.3.3 (installed with pip into a
//! virtual environment under the target directory if no `HMMLEARN_PYTHON` is given), times ours
//! (median of 5, or 11 for the whole fits) and prints both times and the ratio.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use gaitkeeper::features::{FeatureLayout, Normalisation, extract_features};
use gaitkeeper::hmm::{
    Covariance, CovarianceKind, FitOptions, FitReport, GaussianHmm, Topology, fit, kernels,
    score_many,
};
use gaitkeeper::mocap::{ReadOptions, read_amc_file, read_asf_file};
use gaitkeeper::model::TrainConfig;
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
const FIT_REPEATS: usize = 11;
const HMMLEARN: &str = "hmmlearn==0.3.3";

/// The normalised joint angles of 07_01..07_03, exactly as `gaitkeeper train` hands them to the fit.
fn real_walks() -> Vec<DMatrix<f64>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/cmu/subjects/07");
    let skeleton = read_asf_file(&dir.join("07.asf"), &ReadOptions::default()).unwrap();
    let layout = FeatureLayout::joint_angles(&skeleton);
    let raw: Vec<DMatrix<f64>> = ["01", "02", "03"]
        .iter()
        .map(|t| {
            let path = dir.join(format!("07_{t}.amc.gz"));
            let motion = read_amc_file(&path, &skeleton, &ReadOptions::default()).unwrap();
            extract_features(&motion, &layout).unwrap()
        })
        .collect();
    let config = TrainConfig::default();
    let refs: Vec<&DMatrix<f64>> = raw.iter().collect();
    let normalisation = Normalisation::fit(&refs, config.scaling, config.min_scale_deg).unwrap();
    raw.iter()
        .map(|x| normalisation.apply(x).unwrap())
        .collect()
}

/// A Python with hmmlearn 0.3.3: `HMMLEARN_PYTHON`, else a virtual environment under the target
/// directory, created and filled by pip on first use. `None` if that fails (ours is timed alone).
fn hmmlearn_python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("HMMLEARN_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target"));
    let venv = target.join("hmmlearn-venv");
    let python = venv.join("bin/python");
    let has_it = |py: &Path| {
        Command::new(py)
            .args([
                "-c",
                "import hmmlearn, sys; sys.exit(hmmlearn.__version__ != '0.3.3')",
            ])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if has_it(&python) {
        return Some(python);
    }
    eprintln!("installing {HMMLEARN} into {} ...", venv.display());
    let ok = Command::new("python3")
        .arg("-m")
        .arg("venv")
        .arg(&venv)
        .status()
        .is_ok_and(|s| s.success())
        && Command::new(&python)
            .args(["-m", "pip", "install", "--quiet", HMMLEARN])
            .status()
            .is_ok_and(|s| s.success());
    (ok && has_it(&python)).then_some(python)
}

fn rows_of(x: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..x.nrows())
        .map(|i| x.row(i).iter().copied().collect())
        .collect()
}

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
            "| {what:<58} | {:>12.4} ms | {:>12.4} ms | {:>9.1}x |",
            h * 1e3,
            ours * 1e3,
            h / ours
        ),
        None => println!(
            "| {what:<58} | {:>15} | {:>12.4} ms | {:>10} |",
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
    let real = real_walks();
    let fit_sets = [("real", &real), ("synthetic", &data)];
    let payload = json!({
        "fit_sets": fit_sets.iter().map(|(name, set)| (name.to_string(), json!(set.iter().map(rows_of).collect::<Vec<_>>()))).collect::<serde_json::Map<_, _>>(),
        "repeats": REPEATS,
        "fixed_iterations": FIXED_ITERATIONS,
        "sequences": data.iter().map(rows_of).collect::<Vec<_>>(),
        "start_diag": params(&start_diag), "start_full": params(&start_full),
        "planted_diag": params(&truth_diag), "planted_full": params(&truth_full),
        "many_diag": many_diag.iter().map(params).collect::<Vec<_>>(),
        "many_full": many_full.iter().map(params).collect::<Vec<_>>(),
    });
    std::fs::write(&file, serde_json::to_vec(&payload).unwrap()).unwrap();
    eprintln!("running hmmlearn on {} ...", file.display());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/hmmlearn_bench.py");
    let theirs: Option<Value> = hmmlearn_python().and_then(|python| {
        Command::new(python)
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
            })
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
    let version = theirs
        .as_ref()
        .and_then(|v| v["hmmlearn_version"].as_str())
        .unwrap_or("(missing)")
        .to_string();
    let header = || {
        println!(
            "| {:<58} | {:>15} | {:>15} | {:>10} |",
            "what", "hmmlearn", "gaitkeeper", "ratio"
        );
        println!("|{:-<60}|{:-<17}|{:-<17}|{:-<12}|", "", "", "", "");
    };
    println!(
        "\nWhole fits, hmmlearn {version} (one thread) vs ours, 4 states, median of {REPEATS} / {FIT_REPEATS}: \
         real = 07_01..03 normalised ({} frames x {D}), synthetic = {} x {T} x {D}",
        real.iter().map(|x| x.nrows()).sum::<usize>(),
        data.len()
    );
    header();
    for (name, set) in fit_sets {
        for (kind, label) in [
            (CovarianceKind::Diagonal, "diag"),
            (CovarianceKind::Full, "full"),
        ] {
            let defaults = TrainConfig {
                covariance: kind,
                ..TrainConfig::default()
            }
            .fit_options();
            let fixed = defaults
                .clone()
                .restarts(1)
                .max_iter(FIXED_ITERATIONS)
                .tol(f64::MIN_POSITIVE);
            let theirs_iters = |what: &str| {
                theirs
                    .as_ref()
                    .and_then(|v| v[format!("{what}_fit_{name}_{label}_iterations")].as_u64())
                    .unwrap_or(0)
            };
            let timed = |o: &FitOptions, threads: bool| -> (f64, FitReport) {
                let mut last = None;
                let t = median(FIT_REPEATS, || {
                    let run = || {
                        let t0 = Instant::now();
                        let report = fit(set, o).unwrap().1;
                        (t0.elapsed().as_secs_f64(), report)
                    };
                    let (t, report) = if threads { one.install(run) } else { run() };
                    last = Some(report);
                    t
                });
                (t, last.unwrap())
            };
            for (threads, tag) in [(true, "1 thread"), (false, "default threads")] {
                let (t, r) = timed(&defaults, threads);
                let ours_iters: usize = r.restarts.iter().map(|x| x.iterations).sum();
                row(
                    &format!(
                        "default fit, {name} {label}, {tag} (ours {}x{}, {ours_iters} it; {})",
                        r.restarts.len(),
                        defaults.kmeans_restarts,
                        theirs_iters("default")
                    ),
                    t,
                    h(&format!("default_fit_{name}_{label}_s")),
                );
            }
            let (t, r) = timed(&fixed, true);
            row(
                &format!(
                    "1 restart + {FIXED_ITERATIONS} EM steps, {name} {label}, 1 thread (ours {} it; {})",
                    r.iterations,
                    theirs_iters("fixed")
                ),
                t,
                h(&format!("fixed_fit_{name}_{label}_s")),
            );
        }
    }
    println!(
        "\nKernels, hmmlearn {version} (one thread) vs ours, {} x {T} frames x {D} dims, {S} states; median of {REPEATS}",
        data.len()
    );
    header();
    for (start, name) in [(&start_diag, "diag"), (&start_full, "full")] {
        // Exactly FIXED_ITERATIONS E+M steps, like hmmlearn's `n_iter=20, tol=-inf`. (`fit_from`
        // with a tiny tolerance stops after 2 iterations on this data: EM reaches its fixed point,
        // so its elapsed time / iterations mostly measured the set-up and the final E-step.)
        let o = FitOptions::new(S);
        for (label, threads) in [("1 thread", true), ("all cores", false)] {
            let per_iter = median(REPEATS, || {
                let run = || {
                    time(|| {
                        kernels::em_iterations(start, &data, &o, FIXED_ITERATIONS).unwrap();
                    })
                };
                let t = if threads { one.install(run) } else { run() };
                t / FIXED_ITERATIONS as f64
            });
            row(
                &format!("EM iteration, {name} ({label})"),
                per_iter,
                h(&format!("em_iteration_{name}_s")),
            );
        }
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
