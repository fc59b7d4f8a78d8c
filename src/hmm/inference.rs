//! Scoring, decoding and posteriors of a fitted model, and one sequence against many models.

use nalgebra::DMatrix;
use rayon::prelude::*;

use super::HmmError;
use super::data::{all_frames_as_columns, frames_as_columns};
use super::emission::log_densities;
use super::forward_backward::{forward_backward, forward_loglik};
use super::model::GaussianHmm;
use super::viterbi::{Viterbi, viterbi};

impl GaussianHmm {
    /// S x T log densities of frames given as columns (already validated).
    pub(crate) fn log_densities_cols(&self, xt: &DMatrix<f64>) -> DMatrix<f64> {
        log_densities(&self.means, &self.factors, xt)
    }

    /// Log-likelihood of frames given as columns (already validated).
    pub(crate) fn score_cols(&self, xt: &DMatrix<f64>, sequence: usize) -> Result<f64, HmmError> {
        let ll = forward_loglik(
            &self.log_densities_cols(xt),
            &self.startprob,
            &self.transmat,
        );
        if ll.is_finite() {
            Ok(ll)
        } else {
            Err(HmmError::NoFiniteLikelihood {
                sequence,
                value: ll,
            })
        }
    }

    /// `ln p(x | model)` of one sequence (T x d, one row per frame).
    pub fn log_likelihood(&self, x: &DMatrix<f64>) -> Result<f64, HmmError> {
        let xt = frames_as_columns(x, self.n_features(), 0)?;
        self.score_cols(&xt, 0)
    }

    /// `ln p(x | model) / T`.
    pub fn log_likelihood_per_frame(&self, x: &DMatrix<f64>) -> Result<f64, HmmError> {
        Ok(self.log_likelihood(x)? / x.nrows() as f64)
    }

    /// Total log-likelihood of several independent sequences.
    pub fn log_likelihood_many(&self, sequences: &[DMatrix<f64>]) -> Result<f64, HmmError> {
        let cols = all_frames_as_columns(sequences, Some(self.n_features()))?;
        let mut total = 0.0;
        for (i, xt) in cols.iter().enumerate() {
            total += self.score_cols(xt, i)?;
        }
        Ok(total)
    }

    /// Per-frame, per-state emission log densities `ln N(x_t; m_j, C_j)`, T x S.
    pub fn emission_log_densities(&self, x: &DMatrix<f64>) -> Result<DMatrix<f64>, HmmError> {
        let xt = frames_as_columns(x, self.n_features(), 0)?;
        Ok(self.log_densities_cols(&xt).transpose())
    }

    /// Most likely state path (Viterbi).
    pub fn decode(&self, x: &DMatrix<f64>) -> Result<Viterbi, HmmError> {
        let xt = frames_as_columns(x, self.n_features(), 0)?;
        let v = viterbi(
            &self.log_densities_cols(&xt),
            &self.startprob,
            &self.transmat,
        );
        if v.log_likelihood.is_finite() {
            Ok(v)
        } else {
            Err(HmmError::NoFiniteLikelihood {
                sequence: 0,
                value: v.log_likelihood,
            })
        }
    }

    /// State posteriors `p(q_t = j | x)`, T x S; every row sums to 1.
    pub fn posteriors(&self, x: &DMatrix<f64>) -> Result<DMatrix<f64>, HmmError> {
        let xt = frames_as_columns(x, self.n_features(), 0)?;
        let p = forward_backward(
            &self.log_densities_cols(&xt),
            &self.startprob,
            &self.transmat,
        )
        .ok_or(HmmError::NoFiniteLikelihood {
            sequence: 0,
            value: f64::NEG_INFINITY,
        })?;
        Ok(p.gamma.transpose())
    }

    /// Akaike information criterion `-2 ln L + 2 k` over the given sequences.
    pub fn aic(&self, sequences: &[DMatrix<f64>]) -> Result<f64, HmmError> {
        Ok(-2.0 * self.log_likelihood_many(sequences)? + 2.0 * self.n_parameters() as f64)
    }

    /// Bayesian information criterion `-2 ln L + k ln N` (N = total frames).
    pub fn bic(&self, sequences: &[DMatrix<f64>]) -> Result<f64, HmmError> {
        let n: usize = sequences.iter().map(|x| x.nrows()).sum();
        Ok(-2.0 * self.log_likelihood_many(sequences)?
            + self.n_parameters() as f64 * (n as f64).ln())
    }
}

/// Score one sequence (T x d) against many models at once, in parallel over models (rayon); results
/// come back in the order of `models`. The sequence is validated and transposed once per feature
/// count.
pub fn score_many(models: &[&GaussianHmm], x: &DMatrix<f64>) -> Vec<Result<f64, HmmError>> {
    let xt = match frames_as_columns(x, x.ncols(), 0) {
        Ok(xt) => xt,
        Err(e) => return vec![Err(e); models.len()],
    };
    models
        .par_iter()
        .map(|m| {
            if m.n_features() != x.ncols() {
                Err(HmmError::DimensionMismatch {
                    sequence: 0,
                    expected: m.n_features(),
                    found: x.ncols(),
                })
            } else {
                m.score_cols(&xt, 0)
            }
        })
        .collect()
}
