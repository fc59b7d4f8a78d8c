//! The one EM loop: initialise, iterate E and M steps, keep the best parameters, restart.

use std::sync::OnceLock;
use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::data::all_frames_as_columns;
use super::estimate::Regularisation;
use super::init::{KmeansFrames, Pooled, initialise};
use super::model::GaussianHmm;
use super::mstep::{MStepSettings, log_prior, m_step};
use super::report::{Decrease, Fallback, FitReport, Objective, RestartReport, StopReason};
use super::stats::e_step;
use super::{CovarianceKind, FitOptions, HmmError};

/// Consecutive decreases after which EM gives up.
const MAX_DECREASES: usize = 3;
/// Share of the progress reported for the initialisations (they run first, for every restart).
const INIT_SHARE: f64 = 0.1;
/// A decrease smaller than this (relative to the objective) is rounding, not a decrease.
const DECREASE_TOL: f64 = 1e-9;

#[derive(Clone)]
struct Run {
    model: GaussianHmm,
    best: f64,
    occupancy: Vec<f64>,
    history: Vec<f64>,
    iterations: usize,
    stop: StopReason,
    fallbacks: Vec<Fallback>,
    decreases: Vec<Decrease>,
}

struct Checked {
    cols: Vec<DMatrix<f64>>,
    pooled: Pooled,
    n_frames: usize,
    settings: MStepSettings,
}

fn check(
    sequences: &[DMatrix<f64>],
    o: &FitOptions,
    d: Option<usize>,
) -> Result<Checked, HmmError> {
    o.validate()?;
    let cols = all_frames_as_columns(sequences, d)?;
    let d = cols[0].nrows();
    if let CovarianceKind::Ppca { latent_dims } = o.covariance
        && latent_dims >= d
    {
        return Err(HmmError::InvalidOption {
            name: "covariance",
            reason: format!(
                "PPCA with {latent_dims} latent dimensions needs more than {d} features"
            ),
        });
    }
    if o.topology.needs_frame_per_state() {
        for (i, c) in cols.iter().enumerate() {
            if c.ncols() < o.n_states {
                return Err(HmmError::SequenceTooShort {
                    sequence: i,
                    frames: c.ncols(),
                    n_states: o.n_states,
                    topology: o.topology.to_string(),
                });
            }
        }
    }
    let n_frames: usize = cols.iter().map(|c| c.ncols()).sum();
    if n_frames < o.n_states {
        return Err(HmmError::TooFewFrames {
            frames: n_frames,
            n_states: o.n_states,
        });
    }
    let pooled = Pooled::new(&cols).with_sample(o.n_states);
    let floors = if o.plain_ml {
        DVector::zeros(d)
    } else {
        pooled
            .global_var
            .map(|v| o.variance_floor * v + o.variance_floor_abs)
    };
    let settings = MStepSettings {
        reg: Regularisation {
            floors,
            shrinkage: if o.plain_ml { 0.0 } else { o.shrinkage },
            fallbacks: !o.plain_ml,
        },
        transmat_prior: if o.plain_ml { 1.0 } else { o.transmat_prior },
        startprob_prior: if o.plain_ml { 1.0 } else { o.startprob_prior },
        min_occupancy: if o.plain_ml { 0.0 } else { o.min_occupancy },
    };
    Ok(Checked {
        cols,
        pooled,
        n_frames,
        settings,
    })
}

fn objective(model: &GaussianHmm, ll: f64, set: &MStepSettings) -> f64 {
    ll + log_prior(model, set)
}

fn run_em(
    init: GaussianHmm,
    c: &Checked,
    o: &FitOptions,
    restart: usize,
    iterated: &dyn Fn(usize),
) -> Result<Run, HmmError> {
    let mut model = init;
    let mut run = Run {
        model: model.clone(),
        best: f64::NEG_INFINITY,
        occupancy: Vec::new(),
        history: Vec::new(),
        iterations: 0,
        stop: StopReason::MaxIter,
        fallbacks: Vec::new(),
        decreases: Vec::new(),
    };
    let per_frame = |v: f64| v / c.n_frames as f64;
    let mut consecutive = 0;
    for iter in 0..=o.max_iter {
        let stats = match e_step(&model, &c.cols, o.parallel) {
            Ok(s) => s,
            Err(e) if iter == 0 => return Err(e),
            Err(_) => {
                run.history.push(f64::NEG_INFINITY);
                run.stop = StopReason::NonFinite;
                break;
            }
        };
        let obj = objective(&model, stats.log_likelihood, &c.settings);
        run.history.push(obj);
        if !obj.is_finite() {
            if iter == 0 {
                return Err(HmmError::NoFiniteLikelihood {
                    sequence: 0,
                    value: obj,
                });
            }
            run.stop = StopReason::NonFinite;
            break;
        }
        if obj > run.best {
            run.best = obj;
            run.model = model.clone();
            run.occupancy = stats.occupancy.iter().copied().collect();
        }
        if iter > 0 {
            let prev = run.history[iter - 1];
            let change = per_frame(obj - prev);
            let scale = per_frame(prev).abs().max(1.0);
            if obj - prev < -DECREASE_TOL * prev.abs().max(1.0) {
                run.decreases.push(Decrease {
                    iteration: iter,
                    previous: prev,
                    current: obj,
                });
                consecutive += 1;
                if consecutive >= MAX_DECREASES {
                    run.stop = StopReason::Diverging;
                    break;
                }
            } else {
                consecutive = 0;
                if change < o.tol * scale {
                    run.stop = StopReason::Converged;
                    break;
                }
            }
        }
        if iter == o.max_iter {
            run.stop = StopReason::MaxIter;
            break;
        }
        let (next, notes) = m_step(&model, &stats, &c.settings)?;
        run.iterations = iter + 1;
        iterated(iter + 1);
        for (state, (action, reason)) in notes {
            run.fallbacks.push(Fallback {
                restart,
                iteration: iter + 1,
                state,
                action,
                reason,
            });
        }
        model = next;
    }
    Ok(run)
}

/// Seed of restart `r`: a fixed mix of the user seed, identical on every machine.
fn restart_seed(seed: u64, r: usize) -> u64 {
    seed ^ (r as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

fn assemble(
    runs: Vec<(u64, Run)>,
    c: &Checked,
    o: &FitOptions,
    start: Instant,
) -> (GaussianHmm, FitReport) {
    let mut chosen = 0;
    for (i, (_, r)) in runs.iter().enumerate() {
        if r.best > runs[chosen].1.best {
            chosen = i;
        }
    }
    let restarts = runs
        .iter()
        .enumerate()
        .map(|(i, (seed, r))| RestartReport {
            restart: i,
            seed: *seed,
            final_objective: r.best,
            iterations: r.iterations,
            converged: r.stop == StopReason::Converged,
            stop_reason: r.stop,
        })
        .collect();
    let fallbacks = runs
        .iter()
        .flat_map(|(_, r)| r.fallbacks.iter().cloned())
        .collect();
    let mut runs = runs;
    let (_, best) = runs.swap_remove(chosen);
    let report = FitReport {
        objective: if o.has_priors() {
            Objective::LogPosterior
        } else {
            Objective::LogLikelihood
        },
        log_likelihood_history: best.history,
        iterations: best.iterations,
        converged: best.stop == StopReason::Converged,
        stop_reason: best.stop,
        best_objective: best.best,
        state_occupancy: best.occupancy,
        fallbacks,
        decreases: best.decreases,
        restarts,
        chosen_restart: chosen,
        elapsed_ms: start.elapsed().as_secs_f64() * 1e3,
        n_frames: c.n_frames,
        n_sequences: c.cols.len(),
    };
    (best.model, report)
}

/// Fit a Gaussian HMM to `sequences` (each T_i x d, one row per frame): `options.restarts` times
/// initialise (seeded) and run EM; return the parameters with the best objective and a report.
pub fn fit(
    sequences: &[DMatrix<f64>],
    options: &FitOptions,
) -> Result<(GaussianHmm, FitReport), HmmError> {
    fit_with_progress(sequences, options, &|_| {})
}

/// [`fit`], reporting the fraction done (0 to 1, rising) after each initialisation, each EM
/// iteration of the first restart and each finished restart.
///
/// Restarts share their work where it is the same: the data are checked, pooled and prepared for
/// k-means once; a restart whose initial parameters equal an earlier one's (k-means often lands on
/// the same clustering) reuses that run, which EM would repeat bit for bit. With
/// `options.parallel` the distinct runs go to the rayon pool while the calling thread runs the
/// first; each run is deterministic, so the result does not depend on the scheduling.
pub fn fit_with_progress(
    sequences: &[DMatrix<f64>],
    options: &FitOptions,
    progress: &dyn Fn(f64),
) -> Result<(GaussianHmm, FitReport), HmmError> {
    let start = Instant::now();
    let c = check(sequences, options, None)?;
    let frames = KmeansFrames::new(&c.pooled);
    let restarts = options.restarts.max(1) as f64;
    let mut inits: Vec<(u64, GaussianHmm)> = Vec::with_capacity(options.restarts);
    for r in 0..options.restarts {
        let seed = restart_seed(options.seed, r);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        inits.push((
            seed,
            initialise(&c.pooled, &frames, options, &c.settings.reg, &mut rng)?,
        ));
        progress(INIT_SHARE * (r + 1) as f64 / restarts);
    }
    // `owner[r]`: the first restart with the same initial parameters as restart `r`.
    let owner: Vec<usize> = (0..inits.len())
        .map(|r| {
            (0..r)
                .find(|&q| same_parameters(&inits[q].1, &inits[r].1))
                .unwrap_or(r)
        })
        .collect();
    let distinct: Vec<usize> = (0..inits.len()).filter(|&r| owner[r] == r).collect();
    let iterations = (options.max_iter + 1) as f64;
    let first = distinct[0];
    let em_share = (1.0 - INIT_SHARE) / restarts;
    let iterated = |i: usize| progress(INIT_SHARE + em_share * i as f64 / iterations);
    let slots: Vec<OnceLock<Result<Run, HmmError>>> =
        (0..inits.len()).map(|_| OnceLock::new()).collect();
    let run = |r: usize, iterated: &dyn Fn(usize)| {
        let _ = slots[r].set(run_em(inits[r].1.clone(), &c, options, r, iterated));
    };
    if options.parallel && distinct.len() > 1 {
        rayon::in_place_scope(|scope| {
            for &r in &distinct[1..] {
                scope.spawn(move |_| run(r, &|_| {}));
            }
            run(first, &iterated);
        });
    } else {
        run(first, &iterated);
        for &r in &distinct[1..] {
            run(r, &|_| {});
        }
    }
    let mut runs: Vec<(u64, Run)> = Vec::with_capacity(inits.len());
    for (r, slot) in slots.into_iter().enumerate() {
        let run = match slot.into_inner() {
            Some(result) => result?,
            None => {
                let mut twin = runs[owner[r]].1.clone();
                twin.fallbacks.iter_mut().for_each(|f| f.restart = r);
                twin
            }
        };
        runs.push((inits[r].0, run));
        progress(if r + 1 == inits.len() {
            1.0
        } else {
            INIT_SHARE + em_share * (r + 1) as f64
        });
    }
    Ok(assemble(runs, &c, options, start))
}

/// Whether two models have exactly the same parameters (so EM from either gives the same bits).
fn same_parameters(a: &GaussianHmm, b: &GaussianHmm) -> bool {
    a.startprob == b.startprob
        && a.transmat == b.transmat
        && a.means == b.means
        && a.covariances == b.covariances
}

/// Run EM from given parameters (no initialiser, one run; `n_states`, `covariance` and `topology`
/// of `options` are ignored in favour of the model's).
pub fn fit_from(
    model: &GaussianHmm,
    sequences: &[DMatrix<f64>],
    options: &FitOptions,
) -> Result<(GaussianHmm, FitReport), HmmError> {
    let start = Instant::now();
    let o = options
        .clone()
        .covariance(model.covariance_kind())
        .topology(model.topology());
    let o = FitOptions {
        n_states: model.n_states(),
        ..o
    };
    let c = check(sequences, &o, Some(model.n_features()))?;
    let run = run_em(model.clone(), &c, &o, 0, &|_| {})?;
    Ok(assemble(vec![(o.seed, run)], &c, &o, start))
}

/// One EM step from `model`: returns the re-estimated model and the objective of the input model
/// (log-likelihood, plus log prior if priors are set). With `options.plain_ml` this is the textbook
/// maximum-likelihood step.
pub fn em_step(
    model: &GaussianHmm,
    sequences: &[DMatrix<f64>],
    options: &FitOptions,
) -> Result<(GaussianHmm, f64), HmmError> {
    let o = FitOptions {
        n_states: model.n_states(),
        ..options.clone()
    }
    .covariance(model.covariance_kind())
    .topology(model.topology());
    let c = check(sequences, &o, Some(model.n_features()))?;
    let stats = e_step(model, &c.cols, o.parallel)?;
    let obj = objective(model, stats.log_likelihood, &c.settings);
    let (next, _) = m_step(model, &stats, &c.settings)?;
    Ok((next, obj))
}

/// Exactly `n` EM iterations (E-step then M-step) from `model`, after one input check: no
/// convergence test, no best-model bookkeeping. Returns the final model and the objective of the
/// last E-step (i.e. of the model before the last M-step). Used by the benchmark to time one EM
/// iteration on data where EM reaches its fixed point in two iterations.
pub(crate) fn fixed_iterations(
    model: &GaussianHmm,
    sequences: &[DMatrix<f64>],
    options: &FitOptions,
    n: usize,
) -> Result<(GaussianHmm, f64), HmmError> {
    let o = FitOptions {
        n_states: model.n_states(),
        ..options.clone()
    }
    .covariance(model.covariance_kind())
    .topology(model.topology());
    let c = check(sequences, &o, Some(model.n_features()))?;
    let mut model = model.clone();
    let mut obj = f64::NAN;
    for _ in 0..n {
        let stats = e_step(&model, &c.cols, o.parallel)?;
        obj = objective(&model, stats.log_likelihood, &c.settings);
        model = m_step(&model, &stats, &c.settings)?.0;
    }
    Ok((model, obj))
}
