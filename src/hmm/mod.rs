//! Gaussian hidden Markov models on nalgebra: pure maths, no motion-capture types.
//!
//! Observation matrices are T x d (one row per frame, like hmmlearn's `X`); internally frames are
//! stored as columns (d x T). Entry points: [`fit`], [`GaussianHmm`] (score, decode, posteriors,
//! sample) and [`score_many`].

// Index loops over states and features read better than iterator chains in these kernels.
#![allow(clippy::needless_range_loop)]

mod blocked;
mod conditional;
mod covariance;
mod data;
mod diag_moments;
mod distance;
mod emission;
mod error;
mod estimate;
mod fit;
mod forward_backward;
mod inference;
mod init;
mod kmeans;
pub mod logsumexp;
mod model;
mod mstep;
mod options;
mod report;
mod repr;
mod sample;
mod stats;
mod topology;
mod viterbi;
mod weighted;

pub use conditional::{conditional_log_likelihoods, frame_log_likelihoods};
pub use covariance::{Covariance, CovarianceKind};
pub use error::HmmError;
pub use fit::{em_step, fit, fit_from, fit_with_progress};
pub use inference::score_many;
pub use model::GaussianHmm;
pub use options::{FitOptions, InitMethod};
pub use report::{
    Decrease, Fallback, FallbackAction, FitReport, Objective, RestartReport, StopReason,
};
pub use sample::Sample;
pub use topology::Topology;
pub use viterbi::Viterbi;
pub use weighted::weighted_emission_log_densities;

/// Oracles and kernels exposed for tests and benchmarks.
pub mod kernels {
    use nalgebra::{DMatrix, DVector};

    /// Pure log-space forward algorithm over an S x T log-density matrix (frames as columns).
    pub fn log_forward(
        logb: &DMatrix<f64>,
        startprob: &DVector<f64>,
        transmat: &DMatrix<f64>,
    ) -> f64 {
        super::forward_backward::log_forward(logb, startprob, transmat)
    }

    /// Scaled forward algorithm (the production path) over an S x T log-density matrix.
    pub fn forward_loglik(
        logb: &DMatrix<f64>,
        startprob: &DVector<f64>,
        transmat: &DMatrix<f64>,
    ) -> f64 {
        super::forward_backward::forward_loglik(logb, startprob, transmat)
    }

    /// Exactly `n` EM iterations (E-step + M-step, no convergence test) from `model`; returns the
    /// final model and the objective of the last E-step. For timing one EM iteration.
    pub fn em_iterations(
        model: &super::GaussianHmm,
        sequences: &[DMatrix<f64>],
        options: &super::FitOptions,
        n: usize,
    ) -> Result<(super::GaussianHmm, f64), super::HmmError> {
        super::fit::fixed_iterations(model, sequences, options, n)
    }
}

#[cfg(test)]
mod tests;
