//! E-step sufficient statistics, accumulated per sequence (in parallel) and reduced in a fixed order.
//!
//! Moments are taken about the current means (`r = x - m_old`), so the new covariance
//! `E[r r^T] - delta delta^T` (with `delta = m_new - m_old`) does not cancel catastrophically.
//! Full moments are one weighted product `R diag(gamma) R^T` per state.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::HmmError;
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
            st.second_full[j].gemm(1.0, &resid, &rt, 0.0);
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

/// First and second moments about each state's mean, `f_j = sum_t g_jt (x_t - m_j)` and
/// `q_j = sum_t g_jt (x_t - m_j)^2` (d x S, column-major like `means`), summed over frames in order.
/// Frames with `g_jt == 0` are skipped: they would add exact zeros (x and m are finite).
fn diag_moments(
    xs: &[f64],
    d: usize,
    gamma: &[f64],
    s: usize,
    means: &[f64],
    f: &mut [f64],
    q: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked above). No FMA: bit-identical to the
            // portable loop.
            unsafe { avx512::diag_moments(xs, d, gamma, s, means, f, q) };
            return;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked above). No FMA: bit-identical to the
            // portable loop.
            unsafe { avx2::diag_moments(xs, d, gamma, s, means, f, q) };
            return;
        }
    }
    diag_moments_range(xs, d, gamma, s, means, f, q, 0..d);
}

/// The portable kernel over the feature range `ks`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn diag_moments_range(
    xs: &[f64],
    d: usize,
    gamma: &[f64],
    s: usize,
    means: &[f64],
    f: &mut [f64],
    q: &mut [f64],
    ks: std::ops::Range<usize>,
) {
    let t_len = gamma.len() / s.max(1);
    for j in 0..s {
        let mu = &means[j * d..(j + 1) * d];
        let fj = &mut f[j * d..(j + 1) * d];
        let qj = &mut q[j * d..(j + 1) * d];
        for t in 0..t_len {
            let w = gamma[t * s + j];
            if w == 0.0 {
                continue;
            }
            let col = &xs[t * d..(t + 1) * d];
            for k in ks.clone() {
                let r = col[k] - mu[k];
                let wr = w * r;
                fj[k] += wr;
                qj[k] += wr * r;
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    /// Frames per tile: a tile of 56-dimensional frames (~21 KB) stays in L1 while every state and
    /// every block of features passes over it.
    pub(super) const TILE: usize = 48;

    /// [`super::diag_moments_range`] with the accumulators of 8 (then 4) features in registers
    /// while looping over the frames of an L1-sized tile (reloaded from `f`, `q` between tiles):
    /// the same operations in the same order per entry, so bit-identical to the portable loop.
    #[target_feature(enable = "avx2")]
    pub(super) fn diag_moments(
        xs: &[f64],
        d: usize,
        gamma: &[f64],
        s: usize,
        means: &[f64],
        f: &mut [f64],
        q: &mut [f64],
    ) {
        let t_len = gamma.len() / s.max(1);
        assert!(xs.len() >= t_len * d && means.len() >= s * d);
        assert!(f.len() >= s * d && q.len() >= s * d);
        let body8 = d - d % 8;
        let body4 = d - d % 4;
        let mut t0 = 0;
        while t0 < t_len {
            let t1 = (t0 + TILE).min(t_len);
            for j in 0..s {
                let mu = means[j * d..].as_ptr();
                let fp = f[j * d..].as_mut_ptr();
                let qp = q[j * d..].as_mut_ptr();
                let mut kb = 0;
                while kb < body8 {
                    // SAFETY: kb + 8 <= d; every frame offset t * d + kb + 8 <= t_len * d <=
                    // xs.len(); j * d + kb + 8 <= s * d <= len of means, f and q (asserted).
                    unsafe {
                        let m0 = _mm256_loadu_pd(mu.add(kb));
                        let m1 = _mm256_loadu_pd(mu.add(kb + 4));
                        let mut f0 = _mm256_loadu_pd(fp.add(kb));
                        let mut f1 = _mm256_loadu_pd(fp.add(kb + 4));
                        let mut q0 = _mm256_loadu_pd(qp.add(kb));
                        let mut q1 = _mm256_loadu_pd(qp.add(kb + 4));
                        for t in t0..t1 {
                            let w = *gamma.get_unchecked(t * s + j);
                            if w == 0.0 {
                                continue;
                            }
                            let wv = _mm256_set1_pd(w);
                            let x = xs.as_ptr().add(t * d + kb);
                            let r0 = _mm256_sub_pd(_mm256_loadu_pd(x), m0);
                            let r1 = _mm256_sub_pd(_mm256_loadu_pd(x.add(4)), m1);
                            let wr0 = _mm256_mul_pd(wv, r0);
                            let wr1 = _mm256_mul_pd(wv, r1);
                            f0 = _mm256_add_pd(f0, wr0);
                            f1 = _mm256_add_pd(f1, wr1);
                            q0 = _mm256_add_pd(q0, _mm256_mul_pd(wr0, r0));
                            q1 = _mm256_add_pd(q1, _mm256_mul_pd(wr1, r1));
                        }
                        _mm256_storeu_pd(fp.add(kb), f0);
                        _mm256_storeu_pd(fp.add(kb + 4), f1);
                        _mm256_storeu_pd(qp.add(kb), q0);
                        _mm256_storeu_pd(qp.add(kb + 4), q1);
                    }
                    kb += 8;
                }
                if kb < body4 {
                    // SAFETY: as above with kb + 4 <= d.
                    unsafe {
                        let m0 = _mm256_loadu_pd(mu.add(kb));
                        let mut f0 = _mm256_loadu_pd(fp.add(kb));
                        let mut q0 = _mm256_loadu_pd(qp.add(kb));
                        for t in t0..t1 {
                            let w = *gamma.get_unchecked(t * s + j);
                            if w == 0.0 {
                                continue;
                            }
                            let wv = _mm256_set1_pd(w);
                            let x = xs.as_ptr().add(t * d + kb);
                            let r0 = _mm256_sub_pd(_mm256_loadu_pd(x), m0);
                            let wr0 = _mm256_mul_pd(wv, r0);
                            f0 = _mm256_add_pd(f0, wr0);
                            q0 = _mm256_add_pd(q0, _mm256_mul_pd(wr0, r0));
                        }
                        _mm256_storeu_pd(fp.add(kb), f0);
                        _mm256_storeu_pd(qp.add(kb), q0);
                    }
                }
            }
            t0 = t1;
        }
        if body4 < d {
            super::diag_moments_range(xs, d, gamma, s, means, f, q, body4..d);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    /// [`super::avx2::diag_moments`] with 512-bit registers: blocks of 16 then 8 features (the
    /// last `d % 8` by the AVX2/portable code), the same operations per entry.
    #[target_feature(enable = "avx512f")]
    pub(super) fn diag_moments(
        xs: &[f64],
        d: usize,
        gamma: &[f64],
        s: usize,
        means: &[f64],
        f: &mut [f64],
        q: &mut [f64],
    ) {
        let t_len = gamma.len() / s.max(1);
        assert!(xs.len() >= t_len * d && means.len() >= s * d);
        assert!(f.len() >= s * d && q.len() >= s * d);
        let body16 = d - d % 16;
        let body8 = d - d % 8;
        let mut t0 = 0;
        while t0 < t_len {
            let t1 = (t0 + super::avx2::TILE).min(t_len);
            for j in 0..s {
                let mu = means[j * d..].as_ptr();
                let fp = f[j * d..].as_mut_ptr();
                let qp = q[j * d..].as_mut_ptr();
                let mut kb = 0;
                while kb < body16 {
                    // SAFETY: kb + 16 <= d; every frame offset t * d + kb + 16 <= t_len * d <=
                    // xs.len(); j * d + kb + 16 <= s * d <= len of means, f and q (asserted).
                    unsafe {
                        let m0 = _mm512_loadu_pd(mu.add(kb));
                        let m1 = _mm512_loadu_pd(mu.add(kb + 8));
                        let mut f0 = _mm512_loadu_pd(fp.add(kb));
                        let mut f1 = _mm512_loadu_pd(fp.add(kb + 8));
                        let mut q0 = _mm512_loadu_pd(qp.add(kb));
                        let mut q1 = _mm512_loadu_pd(qp.add(kb + 8));
                        for t in t0..t1 {
                            let w = *gamma.get_unchecked(t * s + j);
                            if w == 0.0 {
                                continue;
                            }
                            let wv = _mm512_set1_pd(w);
                            let x = xs.as_ptr().add(t * d + kb);
                            let r0 = _mm512_sub_pd(_mm512_loadu_pd(x), m0);
                            let r1 = _mm512_sub_pd(_mm512_loadu_pd(x.add(8)), m1);
                            let wr0 = _mm512_mul_pd(wv, r0);
                            let wr1 = _mm512_mul_pd(wv, r1);
                            f0 = _mm512_add_pd(f0, wr0);
                            f1 = _mm512_add_pd(f1, wr1);
                            q0 = _mm512_add_pd(q0, _mm512_mul_pd(wr0, r0));
                            q1 = _mm512_add_pd(q1, _mm512_mul_pd(wr1, r1));
                        }
                        _mm512_storeu_pd(fp.add(kb), f0);
                        _mm512_storeu_pd(fp.add(kb + 8), f1);
                        _mm512_storeu_pd(qp.add(kb), q0);
                        _mm512_storeu_pd(qp.add(kb + 8), q1);
                    }
                    kb += 16;
                }
                if kb < body8 {
                    // SAFETY: as above with kb + 8 <= d.
                    unsafe {
                        let m0 = _mm512_loadu_pd(mu.add(kb));
                        let mut f0 = _mm512_loadu_pd(fp.add(kb));
                        let mut q0 = _mm512_loadu_pd(qp.add(kb));
                        for t in t0..t1 {
                            let w = *gamma.get_unchecked(t * s + j);
                            if w == 0.0 {
                                continue;
                            }
                            let wv = _mm512_set1_pd(w);
                            let r0 =
                                _mm512_sub_pd(_mm512_loadu_pd(xs.as_ptr().add(t * d + kb)), m0);
                            let wr0 = _mm512_mul_pd(wv, r0);
                            f0 = _mm512_add_pd(f0, wr0);
                            q0 = _mm512_add_pd(q0, _mm512_mul_pd(wr0, r0));
                        }
                        _mm512_storeu_pd(fp.add(kb), f0);
                        _mm512_storeu_pd(qp.add(kb), q0);
                    }
                }
            }
            t0 = t1;
        }
        if body8 < d {
            super::diag_moments_range(xs, d, gamma, s, means, f, q, body8..d);
        }
    }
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
