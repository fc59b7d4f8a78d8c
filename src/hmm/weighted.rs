//! Stream-weighted scoring: each feature's log density counts `w_d` times (HTK stream weights), so
//! informative joints can weigh more than noisy ones. Diagonal and spherical models only.

use super::logsumexp::logsumexp;
use super::{Covariance, GaussianHmm, HmmError};
use nalgebra::{DMatrix, DVector};

/// `Σ_d w_d log N(x_d; μ_jd, σ²_jd)` for every frame (rows of `x`) and state (columns of the result).
pub fn weighted_emission_log_densities(
    hmm: &GaussianHmm,
    x: &DMatrix<f64>,
    weights: &DVector<f64>,
) -> Result<DMatrix<f64>, HmmError> {
    let d = hmm.n_features();
    if x.ncols() != d || weights.len() != d {
        return Err(HmmError::DimensionMismatch {
            sequence: 0,
            expected: d,
            found: if x.ncols() != d {
                x.ncols()
            } else {
                weights.len()
            },
        });
    }
    let ln_2pi = (2.0 * std::f64::consts::PI).ln();
    let mut out = DMatrix::zeros(x.nrows(), hmm.n_states());
    for state in 0..hmm.n_states() {
        let variances: DVector<f64> = match hmm.covariance_params(state) {
            Covariance::Spherical(v) => DVector::from_element(d, *v),
            Covariance::Diagonal(v) => v.clone(),
            other => {
                return Err(HmmError::InvalidOption {
                    name: "weights",
                    reason: format!(
                        "stream weights need diagonal or spherical covariance, not {}",
                        other.kind()
                    ),
                });
            }
        };
        let mean = hmm.mean(state);
        let constant: f64 = (0..d)
            .map(|k| -0.5 * weights[k] * (ln_2pi + variances[k].ln()))
            .sum();
        let scale: Vec<f64> = (0..d).map(|k| 0.5 * weights[k] / variances[k]).collect();
        for t in 0..x.nrows() {
            let mut quadratic = 0.0;
            for k in 0..d {
                let diff = x[(t, k)] - mean[k];
                quadratic += scale[k] * diff * diff;
            }
            out[(t, state)] = constant - quadratic;
        }
    }
    Ok(out)
}

/// `log p(x_t | x_<t)` from a frames × states matrix of emission log densities (log-space forward).
pub fn conditional_log_likelihoods(
    log_densities: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> Vec<f64> {
    let (frames, states) = log_densities.shape();
    let log_transmat = transmat.map(f64::ln);
    let mut log_alpha: Vec<f64> = startprob.iter().map(|p| p.ln()).collect();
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::{FitOptions, fit};

    #[test]
    fn unit_weights_give_the_plain_densities() {
        let x = DMatrix::from_fn(40, 3, |r, c| ((r * (c + 1)) as f64 * 0.2).sin());
        let (hmm, _) = fit(std::slice::from_ref(&x), &FitOptions::new(2)).unwrap();
        let plain = hmm.emission_log_densities(&x).unwrap();
        let weighted =
            weighted_emission_log_densities(&hmm, &x, &DVector::from_element(3, 1.0)).unwrap();
        assert!((plain - &weighted).abs().max() < 1e-9);
        let total: f64 = conditional_log_likelihoods(&weighted, hmm.startprob(), hmm.transmat())
            .iter()
            .sum();
        assert!((total - hmm.log_likelihood(&x).unwrap()).abs() < 1e-8 * total.abs());
    }

    #[test]
    fn zero_weight_ignores_a_feature() {
        let x = DMatrix::from_fn(
            40,
            2,
            |r, c| if c == 0 { (r as f64 * 0.3).sin() } else { 0.0 },
        );
        let (hmm, _) = fit(std::slice::from_ref(&x), &FitOptions::new(2)).unwrap();
        let weights = DVector::from_vec(vec![1.0, 0.0]);
        let mut far = x.clone();
        far.column_mut(1).fill(1e6);
        let a = weighted_emission_log_densities(&hmm, &x, &weights).unwrap();
        let b = weighted_emission_log_densities(&hmm, &far, &weights).unwrap();
        assert!((a - b).abs().max() < 1e-9);
    }
}
