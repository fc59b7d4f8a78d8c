//! Per-frame conditional log-likelihoods `log p(x_t | x_1..t-1)` from a log-space forward pass.
//!
//! Their sum is the walk's log-likelihood; their distribution shows whether a walk fits a model
//! throughout or only in parts (a stumble or a turn at the end of a capture).

use super::data::frames_as_columns;
use super::logsumexp::logsumexp;
use super::{GaussianHmm, HmmError};
use nalgebra::{DMatrix, DVector};

/// A propagated probability at least this large (relative to the largest forward term) loses no
/// term that matters: a predecessor whose scaled term underflowed to 0 contributed less than 1e-33
/// of it. Below it the state is propagated by an exact logsumexp.
const FAST_MIN: f64 = 1e-290;

/// `log p(x_t | x_1..t-1)` for every frame of `x` (rows = frames, the HMM's feature space), by a
/// log-space forward pass (exact even when every state is hundreds of nats below the best one).
///
/// The log forward variables are propagated as `ln a_j(t) = M + ln(sum_i exp(ln a_i(t-1) - M) A_ij)`
/// with `M = max_i ln a_i(t-1)`: S exps and S logs per frame instead of S logsumexps over S terms
/// (mathematically the same; a state whose scaled sum would underflow takes the exact logsumexp).
pub fn frame_log_likelihoods(hmm: &GaussianHmm, x: &DMatrix<f64>) -> Result<Vec<f64>, HmmError> {
    let xt = frames_as_columns(x, hmm.n_features(), 0)?;
    // S x T (frame t = column t, contiguous): the same values as `emission_log_densities`.
    let log_densities = hmm.log_densities_cols(&xt);
    Ok(forward_conditionals(
        log_densities.as_slice(),
        log_densities.nrows(),
        hmm.startprob(),
        hmm.transmat(),
    ))
}

/// `log p(x_t | x_<t)` from a frames × states matrix of emission log densities.
pub fn conditional_log_likelihoods(
    log_densities: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> Vec<f64> {
    let columns = log_densities.transpose();
    forward_conditionals(columns.as_slice(), columns.nrows(), startprob, transmat)
}

/// The log-space forward pass over `lb`, a states × frames column-major block of log densities.
fn forward_conditionals(
    lb: &[f64],
    states: usize,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> Vec<f64> {
    let frames = lb.len().checked_div(states).unwrap_or(0);
    let log_transmat = transmat.map(f64::ln);
    let mut log_alpha: Vec<f64> = startprob.iter().map(|p| p.ln()).collect();
    let mut terms = vec![0.0; states];
    let mut scaled = vec![0.0; states];
    let mut next = vec![0.0; states];
    let mut out = Vec::with_capacity(frames);
    for t in 0..frames {
        if t > 0 {
            let m = log_alpha.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let fast = m.is_finite();
            if fast {
                for (e, &la) in scaled.iter_mut().zip(&log_alpha) {
                    *e = if la == m { 1.0 } else { (la - m).exp() };
                }
            }
            for (j, slot) in next.iter_mut().enumerate() {
                let p = if fast {
                    let mut p = 0.0;
                    for i in 0..states {
                        p += scaled[i] * transmat[(i, j)];
                    }
                    p
                } else {
                    0.0
                };
                *slot = if p >= FAST_MIN && p.is_finite() {
                    m + p.ln()
                } else {
                    for (i, term) in terms.iter_mut().enumerate() {
                        *term = log_alpha[i] + log_transmat[(i, j)];
                    }
                    logsumexp(&terms)
                };
            }
            log_alpha.copy_from_slice(&next);
        }
        for (j, a) in log_alpha.iter_mut().enumerate() {
            *a += lb[t * states + j];
        }
        let total = logsumexp(&log_alpha);
        out.push(total);
        if total.is_finite() {
            log_alpha.iter_mut().for_each(|a| *a -= total);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::{FitOptions, Topology, fit};
    use rand::SeedableRng;

    /// The original implementation (logsumexp over every predecessor), kept as the oracle.
    fn reference(hmm: &GaussianHmm, x: &DMatrix<f64>) -> Vec<f64> {
        let log_densities = hmm.emission_log_densities(x).unwrap();
        let (frames, states) = log_densities.shape();
        let log_transmat = hmm.transmat().map(f64::ln);
        let mut log_alpha: Vec<f64> = hmm.startprob().iter().map(|p| p.ln()).collect();
        let mut terms = vec![0.0; states];
        let mut next = vec![0.0; states];
        let mut out = Vec::with_capacity(frames);
        for t in 0..frames {
            if t > 0 {
                for (j, slot) in next.iter_mut().enumerate() {
                    for (i, term) in terms.iter_mut().enumerate() {
                        *term = log_alpha[i] + log_transmat[(i, j)];
                    }
                    *slot = logsumexp(&terms);
                }
                log_alpha.copy_from_slice(&next);
            }
            for (j, a) in log_alpha.iter_mut().enumerate() {
                *a += log_densities[(t, j)];
            }
            let total = logsumexp(&log_alpha);
            out.push(total);
            if total.is_finite() {
                log_alpha.iter_mut().for_each(|a| *a -= total);
            }
        }
        out
    }

    #[test]
    fn matches_the_logsumexp_forward_even_far_from_the_model() {
        use crate::hmm::Covariance;
        use nalgebra::DVector;
        let d = 6;
        for (topology, spread, sd) in [
            (Topology::Cyclic, 1.0, 1.0),
            (Topology::Cyclic, 40.0, 0.05),
            (Topology::Ergodic, 40.0, 0.05),
            (Topology::LeftRight, 10.0, 0.2),
        ] {
            let s = 4;
            let means = (0..s)
                .map(|j| DVector::from_fn(d, |k, _| spread * ((j * 3 + k) as f64).sin()))
                .collect();
            let covs = (0..s)
                .map(|j| {
                    Covariance::Diagonal(DVector::from_fn(d, |k, _| {
                        sd * (1.0 + 0.1 * ((j + k) % 3) as f64)
                    }))
                })
                .collect();
            let transmat = DMatrix::from_fn(s, s, |i, j| match topology {
                Topology::Ergodic => {
                    if i == j {
                        0.7
                    } else {
                        0.1
                    }
                }
                Topology::Cyclic => {
                    if i == j {
                        0.9
                    } else if j == (i + 1) % s {
                        0.1
                    } else {
                        0.0
                    }
                }
                _ => {
                    if i == j && i == s - 1 {
                        1.0
                    } else if i == j {
                        0.8
                    } else if j == i + 1 {
                        0.2
                    } else {
                        0.0
                    }
                }
            });
            let mut startprob = DVector::from_element(s, 0.0);
            startprob[0] = 1.0;
            let hmm = GaussianHmm::from_parts(startprob, transmat, topology, means, covs).unwrap();
            // A walk that visits the states out of order and then leaves the model altogether.
            let x = DMatrix::from_fn(80, d, |t, k| {
                let j = [0, 2, 1, 3, 0][(t / 16) % 5];
                spread * ((j * 3 + k) as f64).sin()
                    + 0.3 * ((t * 7 + k) as f64).cos()
                    + if t > 60 { 25.0 } else { 0.0 }
            });
            let got = frame_log_likelihoods(&hmm, &x).unwrap();
            let want = reference(&hmm, &x);
            for (t, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(
                    g == w || (g - w).abs() <= 1e-12 * w.abs().max(1.0),
                    "{topology:?} frame {t}: {g} vs {w}"
                );
            }
        }
    }

    #[test]
    fn contributions_sum_to_the_log_likelihood() {
        let x = DMatrix::from_fn(60, 2, |r, c| ((r as f64) * 0.3 + c as f64).sin());
        let (hmm, _) = fit(
            std::slice::from_ref(&x),
            &FitOptions::new(3).topology(Topology::Cyclic),
        )
        .unwrap();
        let frames = frame_log_likelihoods(&hmm, &x).unwrap();
        let total: f64 = frames.iter().sum();
        let expected = hmm.log_likelihood(&x).unwrap();
        assert!(
            (total - expected).abs() < 1e-8 * expected.abs().max(1.0),
            "{total} vs {expected}"
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let sample = hmm.sample(30, &mut rng).observations;
        let total: f64 = frame_log_likelihoods(&hmm, &sample).unwrap().iter().sum();
        assert!((total - hmm.log_likelihood(&sample).unwrap()).abs() < 1e-8 * total.abs().max(1.0));
    }
}
