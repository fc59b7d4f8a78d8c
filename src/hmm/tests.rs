//! Cross-module unit tests of the HMM engine: recovery, adversarial inputs, monotone EM, determinism.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::*;

/// A well-separated planted model with `s` states and `d` features.
pub(crate) fn planted(kind: CovarianceKind, topology: Topology, s: usize, d: usize) -> GaussianHmm {
    let means = (0..s)
        .map(|j| DVector::from_fn(d, |k, _| 4.0 * ((j * 3 + k) as f64).sin()))
        .collect();
    let covs = (0..s)
        .map(|j| match kind {
            CovarianceKind::Spherical => Covariance::Spherical(0.3 + 0.1 * j as f64),
            CovarianceKind::Diagonal => Covariance::Diagonal(DVector::from_fn(d, |k, _| {
                0.2 + 0.05 * ((j + k) % 4) as f64
            })),
            CovarianceKind::Full => {
                let a = DMatrix::from_fn(d, d, |r, c| 0.3 * ((r * 5 + c * 3 + j) as f64).cos());
                Covariance::Full(&a * a.transpose() + DMatrix::identity(d, d) * 0.2)
            }
            CovarianceKind::Ppca { latent_dims } => Covariance::Ppca {
                w: DMatrix::from_fn(d, latent_dims, |r, c| 0.6 * ((r + 2 * c + j) as f64).sin()),
                noise_var: 0.1,
            },
        })
        .collect();
    let mut a = DMatrix::zeros(s, s);
    for i in 0..s {
        for j in 0..s {
            if topology.allows(s, i, j) {
                a[(i, j)] = if i == j { 0.8 } else { 1.0 };
            }
        }
    }
    let transmat = Topology::Ergodic.mask_and_normalise(&a);
    let startprob = topology.default_startprob(s);
    GaussianHmm::from_parts(startprob, transmat, topology, means, covs).unwrap()
}

fn samples(m: &GaussianHmm, n: usize, len: usize, seed: u64) -> Vec<DMatrix<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| m.sample(len, &mut rng).observations)
        .collect()
}

/// Match fitted states to planted ones by nearest mean.
fn assert_recovered(truth: &GaussianHmm, fitted: &GaussianHmm, mean_tol: f64, trans_tol: f64) {
    let s = truth.n_states();
    let mut map = vec![0; s];
    for j in 0..s {
        let mut best = f64::INFINITY;
        for i in 0..s {
            let dist = (fitted.mean(i) - truth.mean(j)).amax();
            if dist < best {
                best = dist;
                map[j] = i;
            }
        }
        assert!(best < mean_tol, "state {j}: mean off by {best}");
    }
    for i in 0..s {
        for j in 0..s {
            let diff = (fitted.transmat()[(map[i], map[j])] - truth.transmat()[(i, j)]).abs();
            assert!(diff < trans_tol, "transmat ({i},{j}) off by {diff}");
        }
    }
}

#[test]
fn planted_diag_and_full_models_are_recovered() {
    for kind in [CovarianceKind::Diagonal, CovarianceKind::Full] {
        let truth = planted(kind, Topology::Ergodic, 3, 4);
        let data = samples(&truth, 4, 500, 11);
        let (m, report) = fit(&data, &FitOptions::new(3).covariance(kind).seed(3)).unwrap();
        assert_recovered(&truth, &m, 0.15, 0.08);
        assert!(report.converged, "{kind}: {:?}", report.stop_reason);
        for i in 0..3 {
            let err = (m.covariance(i) - truth.covariance(i)).amax();
            assert!(err < 0.5, "{kind} covariance error {err}");
        }
    }
}

#[test]
fn fit_reports_rising_progress_up_to_one() {
    let truth = planted(CovarianceKind::Diagonal, Topology::Cyclic, 3, 4);
    let data = samples(&truth, 3, 200, 5);
    let seen = std::cell::RefCell::new(Vec::new());
    let options = FitOptions::new(3)
        .topology(Topology::Cyclic)
        .restarts(2)
        .seed(1);
    fit_with_progress(&data, &options, &|p| seen.borrow_mut().push(p)).unwrap();
    let seen = seen.into_inner();
    assert!(seen.len() > 4, "{seen:?}");
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
    assert!(seen[0] > 0.0 && seen[0] < 0.5);
    assert_eq!(seen.last().copied(), Some(1.0));
}

#[test]
fn em_objective_never_decreases_for_every_kind() {
    for kind in [
        CovarianceKind::Spherical,
        CovarianceKind::Diagonal,
        CovarianceKind::Full,
        CovarianceKind::Ppca { latent_dims: 2 },
    ] {
        for topology in [Topology::Ergodic, Topology::Cyclic] {
            let truth = planted(kind, topology, 3, 5);
            let data = samples(&truth, 3, 200, 5);
            let o = FitOptions::new(3)
                .covariance(kind)
                .topology(topology)
                .tol(1e-12)
                .max_iter(30);
            let (_, r) = fit(&data, &o.clone().init(InitMethod::Paper)).unwrap();
            let h = &r.log_likelihood_history;
            for w in h.windows(2) {
                assert!(
                    w[1] >= w[0] - 1e-9 * w[0].abs(),
                    "{kind} {topology}: {} -> {}",
                    w[0],
                    w[1]
                );
            }
            assert!(r.decreases.is_empty());
        }
    }
}

#[test]
fn masks_are_preserved_by_training() {
    for topology in [Topology::LeftRight, Topology::Cyclic] {
        let truth = planted(CovarianceKind::Diagonal, topology, 4, 3);
        let data = samples(&truth, 3, 120, 2);
        for init in [InitMethod::Paper, InitMethod::Default] {
            let (m, _) = fit(&data, &FitOptions::new(4).topology(topology).init(init)).unwrap();
            for i in 0..4 {
                for j in 0..4 {
                    if !topology.allows(4, i, j) {
                        assert_eq!(m.transmat()[(i, j)], 0.0);
                    }
                }
                assert!((m.transmat().row(i).sum() - 1.0).abs() < 1e-12);
            }
            if topology == Topology::LeftRight {
                assert_eq!(m.startprob()[0], 1.0);
            }
        }
    }
}

#[test]
fn same_seed_gives_bit_identical_models() {
    let truth = planted(CovarianceKind::Full, Topology::Cyclic, 3, 4);
    let data = samples(&truth, 4, 150, 9);
    let o = FitOptions::new(3)
        .covariance(CovarianceKind::Full)
        .topology(Topology::Cyclic)
        .seed(42)
        .restarts(2);
    let (a, ra) = fit(&data, &o).unwrap();
    let (b, rb) = fit(&data, &o.clone().parallel(false)).unwrap();
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    assert_eq!(ra.log_likelihood_history, rb.log_likelihood_history);
    assert_eq!(ra.restarts.len(), 2);
}

#[test]
fn adversarial_inputs_stay_finite_and_clear() {
    let truth = planted(CovarianceKind::Diagonal, Topology::Ergodic, 2, 3);
    let mut data = samples(&truth, 2, 100, 4);
    // A constant feature.
    for x in data.iter_mut() {
        x.column_mut(1).fill(7.0);
    }
    let (m, _) = fit(&data, &FitOptions::new(2)).unwrap();
    assert!(m.log_likelihood(&data[0]).unwrap().is_finite());
    // One-frame sequences: fine for ergodic, an error for cyclic.
    let one = DMatrix::from_row_slice(1, 3, &[0.0, 7.0, 1.0]);
    assert!(fit(&[data[0].clone(), one.clone()], &FitOptions::new(2)).is_ok());
    let err = fit(
        &[data[0].clone(), one.clone()],
        &FitOptions::new(2).topology(Topology::Cyclic),
    )
    .unwrap_err();
    assert!(
        matches!(err, HmmError::SequenceTooShort { sequence: 1, .. }),
        "{err}"
    );
    assert!(m.log_likelihood(&one).unwrap().is_finite());
    // Far from the model: about -1e6 nats per frame or worse, still finite.
    let far = DMatrix::from_element(20, 3, 3000.0);
    let ll = m.log_likelihood_per_frame(&far).unwrap();
    assert!(ll.is_finite() && ll < -1e5, "{ll}");
    let p = m.posteriors(&far).unwrap();
    assert!(p.iter().all(|v| v.is_finite()));
    assert!(m.decode(&far).unwrap().log_likelihood.is_finite());
    // Non-finite and mis-shaped input.
    let mut nan = data[0].clone();
    nan[(5, 2)] = f64::NAN;
    assert!(matches!(
        m.log_likelihood(&nan),
        Err(HmmError::NonFinite {
            frame: 5,
            feature: 2,
            ..
        })
    ));
    assert!(matches!(
        fit(&[nan], &FitOptions::new(2)),
        Err(HmmError::NonFinite { .. })
    ));
    assert!(matches!(
        m.log_likelihood(&DMatrix::zeros(4, 2)),
        Err(HmmError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        m.log_likelihood(&DMatrix::zeros(0, 3)),
        Err(HmmError::EmptySequence { .. })
    ));
    assert!(matches!(
        fit(&[], &FitOptions::new(2)),
        Err(HmmError::NoSequences)
    ));
    assert!(matches!(
        fit(&data, &FitOptions::new(0)),
        Err(HmmError::InvalidOption { .. })
    ));
}

#[test]
fn full_covariance_with_too_few_frames_falls_back() {
    let d = 12;
    let truth = planted(CovarianceKind::Diagonal, Topology::Ergodic, 3, d);
    let data = samples(&truth, 1, 24, 8);
    let (m, r) = fit(
        &data,
        &FitOptions::new(3)
            .covariance(CovarianceKind::Full)
            .max_iter(5),
    )
    .unwrap();
    assert!(!r.fallbacks.is_empty(), "expected fall-backs");
    assert!(r.fallbacks.iter().any(|f| matches!(
        f.action,
        FallbackAction::FullToPpca { .. } | FallbackAction::ToDiagonal
    )));
    let held_out = samples(&truth, 1, 50, 99);
    let ll = m.log_likelihood_per_frame(&held_out[0]).unwrap();
    assert!(ll.is_finite() && ll > -1e3, "held-out per-frame {ll}");
}

#[test]
fn posteriors_decode_and_sampling_agree() {
    let truth = planted(
        CovarianceKind::Ppca { latent_dims: 2 },
        Topology::Cyclic,
        4,
        6,
    );
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let s = truth.sample(200, &mut rng);
    assert_eq!(s.observations.shape(), (200, 6));
    let p = truth.posteriors(&s.observations).unwrap();
    for t in 0..200 {
        assert!((p.row(t).sum() - 1.0).abs() < 1e-10);
    }
    let v = truth.decode(&s.observations).unwrap();
    let agree = v
        .states
        .iter()
        .zip(&s.states)
        .filter(|(a, b)| a == b)
        .count();
    assert!(agree > 190, "Viterbi agrees on {agree}/200");
    let e = truth.emission_log_densities(&s.observations).unwrap();
    assert_eq!(e.shape(), (200, 4));
    let ll = truth.log_likelihood(&s.observations).unwrap();
    assert!(v.log_likelihood <= ll + 1e-9);
    let many = score_many(&[&truth, &truth], &s.observations);
    assert_eq!(many[0].as_ref().unwrap(), &ll);
    let other = planted(CovarianceKind::Diagonal, Topology::Ergodic, 2, 5);
    assert!(score_many(&[&other], &s.observations)[0].is_err());
}

#[test]
fn information_criteria_count_free_parameters() {
    let m = planted(
        CovarianceKind::Ppca { latent_dims: 2 },
        Topology::Cyclic,
        4,
        6,
    );
    // start 3 + cyclic rows 4 * 1 + means 24 + PPCA 4 * (12 - 1 + 1)
    assert_eq!(m.n_parameters(), 3 + 4 + 24 + 4 * 12);
    let x = samples(&m, 2, 50, 3);
    let ll = m.log_likelihood_many(&x).unwrap();
    let k = m.n_parameters() as f64;
    assert!((m.aic(&x).unwrap() - (-2.0 * ll + 2.0 * k)).abs() < 1e-9);
    assert!((m.bic(&x).unwrap() - (-2.0 * ll + k * 100f64.ln())).abs() < 1e-9);
}

#[test]
fn serde_round_trip_and_corruption() {
    for kind in [
        CovarianceKind::Spherical,
        CovarianceKind::Full,
        CovarianceKind::Ppca { latent_dims: 1 },
    ] {
        let m = planted(kind, Topology::LeftRight, 3, 4);
        let json = serde_json::to_string(&m).unwrap();
        let back: GaussianHmm = serde_json::from_str(&json).unwrap();
        let x = samples(&m, 1, 30, 1);
        // serde_json's default float parser is not always correctly rounded (its
        // `float_roundtrip` feature is off), so means and full covariances can come back an ulp
        // off: compare scores to rounding, not bit for bit.
        let (a, b) = (
            m.log_likelihood(&x[0]).unwrap(),
            back.log_likelihood(&x[0]).unwrap(),
        );
        assert!((a - b).abs() <= 1e-12 * a.abs(), "{kind}: {a} vs {b}");
    }
    let m = planted(CovarianceKind::Diagonal, Topology::Cyclic, 3, 4);
    let json = serde_json::to_string(&m).unwrap();
    for corrupt in [
        json.replacen("\"cyclic\"", "\"left-right\"", 1),
        json.replacen("\"diag\"", "\"full\"", 1),
        json.replacen("[", "[0.5,", 2),
        json.replacen("variances\":[", "variances\":[-1.0,", 1),
        json[..json.len() / 2].to_string(),
        "{}".to_string(),
    ] {
        let r: Result<GaussianHmm, _> = serde_json::from_str(&corrupt);
        assert!(r.is_err(), "accepted: {corrupt}");
    }
}

#[test]
fn restarts_from_the_same_start_report_the_same_run() {
    // Well-separated states: every k-means restart lands on the same clustering, so the restarts
    // start from the same parameters and share one EM run.
    let truth = planted(CovarianceKind::Diagonal, Topology::Cyclic, 3, 4);
    let data = samples(&truth, 3, 200, 21);
    let o = FitOptions::new(3).topology(Topology::Cyclic).restarts(3);
    let (m, r) = fit(&data, &o).unwrap();
    assert_eq!(r.restarts.len(), 3);
    for rr in &r.restarts[1..] {
        assert_eq!(rr.final_objective, r.restarts[0].final_objective);
        assert_eq!(rr.iterations, r.restarts[0].iterations);
        assert_ne!(rr.seed, r.restarts[0].seed);
    }
    assert_eq!(r.chosen_restart, 0);
    let (one, _) = fit(&data, &o.clone().restarts(1)).unwrap();
    assert_eq!(
        serde_json::to_string(&m).unwrap(),
        serde_json::to_string(&one).unwrap()
    );
}
