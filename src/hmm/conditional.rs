//! Per-frame conditional log-likelihoods `log p(x_t | x_1..t-1)` from a log-space forward pass.
//!
//! Their sum is the walk's log-likelihood; their distribution shows whether a walk fits a model
//! throughout or only in parts (a stumble or a turn at the end of a capture).

use super::weighted::conditional_log_likelihoods;
use super::{GaussianHmm, HmmError};
use nalgebra::DMatrix;

/// `log p(x_t | x_1..t-1)` for every frame of `x` (rows = frames, the HMM's feature space), by a
/// log-space forward pass (exact even when every state is hundreds of nats below the best one).
pub fn frame_log_likelihoods(hmm: &GaussianHmm, x: &DMatrix<f64>) -> Result<Vec<f64>, HmmError> {
    let log_densities = hmm.emission_log_densities(x)?;
    Ok(conditional_log_likelihoods(
        &log_densities,
        hmm.startprob(),
        hmm.transmat(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::{FitOptions, Topology, fit};
    use rand::SeedableRng;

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
