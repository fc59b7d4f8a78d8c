//! E-step sufficient statistics, accumulated per sequence (in parallel) and reduced in a fixed order.
//!
//! Moments are taken about the current means (`r = x - m_old`), so the new covariance
//! `E[r r^T] - delta delta^T` (with `delta = m_new - m_old`) does not cancel catastrophically.
//! Full moments are one weighted product `R diag(gamma) R^T` per state, its lower blocks only.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::HmmError;
use super::blocked::symmetric_product;
use super::diag_moments::diag_moments;
use super::emission::centre_into;
use super::forward_backward::forward_backward;
use super::model::GaussianHmm;

/// Sufficient statistics over one or more sequences.
#[derive(Debug, Clone)]
pub(crate) struct Stats {
    pub log_likelihood: f64,
    pub start: DVector<f64>,
    pub trans: DMatrix<f64>,
    pub occupancy: DVector<f64>,
    /// d x S: sum gamma (x - m_old).
    pub first: DMatrix<f64>,
    /// d x S: sum gamma (x - m_old)^2.
    pub second_diag: DMatrix<f64>,
    /// Per state d x d: sum gamma (x - m_old)(x - m_old)^T (only for full / PPCA).
    pub second_full: Vec<DMatrix<f64>>,
}

impl Stats {
    fn zeros(s: usize, d: usize, full: bool) -> Self {
        Stats {
            log_likelihood: 0.0,
            start: DVector::zeros(s),
            trans: DMatrix::zeros(s, s),
            occupancy: DVector::zeros(s),
            first: DMatrix::zeros(d, s),
            second_diag: DMatrix::zeros(d, s),
            second_full: if full {
                vec![DMatrix::zeros(d, d); s]
            } else {
                Vec::new()
            },
        }
    }

    fn add(&mut self, o: &Stats) {
        self.log_likelihood += o.log_likelihood;
        self.start += &o.start;
        self.trans += &o.trans;
        self.occupancy += &o.occupancy;
        self.first += &o.first;
        self.second_diag += &o.second_diag;
        for (a, b) in self.second_full.iter_mut().zip(&o.second_full) {
            *a += b;
        }
    }
}

/// Statistics of one sequence (frames as columns).
fn sequence_stats(
    model: &GaussianHmm,
    xt: &DMatrix<f64>,
    index: usize,
    full: bool,
) -> Result<Stats, HmmError> {
    let d = xt.nrows();
    let s = model.n_states();
    let logb = model.log_densities_cols(xt);
    let post = forward_backward(&logb, &model.startprob, &model.transmat).ok_or(
        HmmError::NoFiniteLikelihood {
            sequence: index,
            value: f64::NEG_INFINITY,
        },
    )?;
    let mut st = Stats::zeros(s, d, full);
    st.log_likelihood = post.log_likelihood;
    st.start.copy_from(&post.gamma.column(0));
    st.trans = post.xi_sum;
    let g = &post.gamma;
    for j in 0..s {
        st.occupancy[j] = g.row(j).sum();
    }
    let means = model.means.as_slice();
    if full {
        let mut resid = DMatrix::zeros(0, 0);
        for j in 0..s {
            let mu = &means[j * d..(j + 1) * d];
            centre_into(&mut resid, xt, mu);
            let gj: DVector<f64> = g.row(j).transpose();
            st.first.set_column(j, &(&resid * &gj));
            for (t, col) in resid.as_mut_slice().chunks_exact_mut(d).enumerate() {
                let w = gj[t].max(0.0).sqrt();
                for v in col.iter_mut() {
                    *v *= w;
                }
            }
            let rt = resid.transpose();
            st.second_full[j] = symmetric_product(&resid, &rt);
            for k in 0..d {
                st.second_diag[(k, j)] = st.second_full[j][(k, k)];
            }
        }
    } else {
        let mut f = vec![0.0; d * s];
        let mut q = vec![0.0; d * s];
        diag_moments(xt.as_slice(), d, g.as_slice(), s, means, &mut f, &mut q);
        st.first.copy_from_slice(&f);
        st.second_diag.copy_from_slice(&q);
    }
    Ok(st)
}

/// E-step over all sequences; parallel over sequences when asked, reduced in sequence order.
pub(crate) fn e_step(
    model: &GaussianHmm,
    cols: &[DMatrix<f64>],
    parallel: bool,
) -> Result<Stats, HmmError> {
    let full = model.kind.needs_full_scatter();
    let per_seq: Vec<Result<Stats, HmmError>> = if parallel && cols.len() > 1 {
        cols.par_iter()
            .enumerate()
            .map(|(i, xt)| sequence_stats(model, xt, i, full))
            .collect()
    } else {
        cols.iter()
            .enumerate()
            .map(|(i, xt)| sequence_stats(model, xt, i, full))
            .collect()
    };
    let mut total = Stats::zeros(model.n_states(), model.n_features(), full);
    for st in per_seq {
        total.add(&st?);
    }
    Ok(total)
}
