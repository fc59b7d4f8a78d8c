//! Cached emission factors and log-domain Gaussian densities (never `inv()` or `det()` of a covariance).
//!
//! Diagonal and spherical states keep inverse variances and log-normalisers; full states keep the
//! Cholesky factor `L` and `L^-1` (from a triangular solve), so `|L^-1 (x - m)|^2` is one matrix
//! product per block of frames; PPCA states use the Woodbury identity and the determinant lemma with
//! `M = W^T W + s^2 I`: `(x-m)^T C^-1 (x-m) = (|r|^2 - |L_M^-1 W^T r|^2) / s^2`,
//! `ln|C| = (d - q) ln s^2 + ln|M|`.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn};

use super::HmmError;
use super::blocked::lower_triangular_times;
use super::covariance::Covariance;
use super::distance::sq_dist;

const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Factors of one state's covariance, rebuilt whenever the covariance changes.
#[derive(Debug, Clone)]
pub(crate) enum Factor {
    Spherical {
        inv_var: f64,
        sd: f64,
        log_norm: f64,
    },
    Diagonal {
        inv_var: DVector<f64>,
        sd: DVector<f64>,
        log_norm: f64,
    },
    Full {
        chol: DMatrix<f64>,
        chol_inv: DMatrix<f64>,
        log_norm: f64,
    },
    Ppca {
        w: DMatrix<f64>,
        proj: DMatrix<f64>,
        inv_noise: f64,
        sd_noise: f64,
        log_norm: f64,
    },
}

/// Cholesky of a symmetric matrix, adding `jitter * mean|diag| * I` with escalating jitter
/// (0, 1e-10, 1e-9, ..., 1e-1) until it succeeds. Returns the factor and the absolute jitter added.
pub(crate) fn cholesky_with_jitter(m: &DMatrix<f64>) -> Option<(Cholesky<f64, Dyn>, f64)> {
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let d = m.nrows();
    let scale = (m.diagonal().iter().map(|v| v.abs()).sum::<f64>() / d.max(1) as f64).max(1e-300);
    let mut rel = 0.0;
    for _ in 0..11 {
        let mut a = m.clone();
        let jitter = rel * scale;
        for i in 0..d {
            a[(i, i)] += jitter;
        }
        if let Some(c) = Cholesky::new(a) {
            return Some((c, jitter));
        }
        rel = if rel == 0.0 { 1e-10 } else { rel * 10.0 };
    }
    None
}

impl Factor {
    /// Factorise a validated covariance. Fails (no jitter here) if a full or PPCA matrix is not
    /// positive definite.
    pub(crate) fn new(cov: &Covariance, d: usize, state: usize) -> Result<Self, HmmError> {
        let npd = |reason: &str| HmmError::NotPositiveDefinite {
            state,
            reason: reason.to_string(),
        };
        match cov {
            Covariance::Spherical(v) => Ok(Factor::Spherical {
                inv_var: 1.0 / v,
                sd: v.sqrt(),
                log_norm: -0.5 * d as f64 * (LN_2PI + v.ln()),
            }),
            Covariance::Diagonal(v) => {
                let d = v.len() as f64;
                let log_det: f64 = v.iter().map(|x| x.ln()).sum();
                Ok(Factor::Diagonal {
                    inv_var: v.map(|x| 1.0 / x),
                    sd: v.map(f64::sqrt),
                    log_norm: -0.5 * (d * LN_2PI + log_det),
                })
            }
            Covariance::Full(m) => {
                let d = m.nrows();
                let chol = Cholesky::new(m.clone()).ok_or_else(|| npd("Cholesky failed"))?;
                let l = chol.l();
                let log_det: f64 = 2.0 * l.diagonal().iter().map(|x| x.ln()).sum::<f64>();
                let chol_inv = l
                    .solve_lower_triangular(&DMatrix::identity(d, d))
                    .ok_or_else(|| npd("singular Cholesky factor"))?;
                if !log_det.is_finite() || !chol_inv.iter().all(|x| x.is_finite()) {
                    return Err(npd("non-finite factor"));
                }
                Ok(Factor::Full {
                    chol: l,
                    chol_inv,
                    log_norm: -0.5 * (d as f64 * LN_2PI + log_det),
                })
            }
            Covariance::Ppca { w, noise_var } => {
                let (d, q) = w.shape();
                let mut m = w.transpose() * w;
                for i in 0..q {
                    m[(i, i)] += noise_var;
                }
                let chol =
                    Cholesky::new(m).ok_or_else(|| npd("PPCA M matrix not positive definite"))?;
                let l = chol.l();
                let log_det_m: f64 = 2.0 * l.diagonal().iter().map(|x| x.ln()).sum::<f64>();
                let proj = l
                    .solve_lower_triangular(&w.transpose())
                    .ok_or_else(|| npd("singular PPCA factor"))?;
                let log_det = (d - q) as f64 * noise_var.ln() + log_det_m;
                if !log_det.is_finite() || !proj.iter().all(|x| x.is_finite()) {
                    return Err(npd("non-finite PPCA factor"));
                }
                Ok(Factor::Ppca {
                    w: w.clone(),
                    proj,
                    inv_noise: 1.0 / noise_var,
                    sd_noise: noise_var.sqrt(),
                    log_norm: -0.5 * (d as f64 * LN_2PI + log_det),
                })
            }
        }
    }
}

/// Sum of `(x - m)^2 * w` with eight independent accumulators (vectorisable, fixed order). The
/// accumulators are kept as two 4-lane halves (`lo[l]` = lane `l`, `hi[l]` = lane `l + 4`) so they
/// map onto two 256-bit registers; the reduction is `((c0 + c1) + (c2 + c3)) + tail` with
/// `c = lo + hi`, i.e. `((a0 + a4) + (a1 + a5)) + ((a2 + a6) + (a3 + a7)) + tail`.
#[inline(always)]
fn weighted_sq(x: &[f64], m: &[f64], w: &[f64]) -> f64 {
    let mut lo = [0.0f64; 4];
    let mut hi = [0.0f64; 4];
    let n = x.len().min(m.len()).min(w.len());
    let (x, m, w) = (&x[..n], &m[..n], &w[..n]);
    let xc = x.chunks_exact(8);
    let mc = m.chunks_exact(8);
    let wc = w.chunks_exact(8);
    let (xr, mr, wr) = (xc.remainder(), mc.remainder(), wc.remainder());
    for ((xs, ms), ws) in xc.zip(mc).zip(wc) {
        for l in 0..4 {
            let r = xs[l] - ms[l];
            lo[l] += r * r * ws[l];
        }
        for l in 0..4 {
            let r = xs[l + 4] - ms[l + 4];
            hi[l] += r * r * ws[l + 4];
        }
    }
    let mut tail = 0.0;
    for ((a, b), c) in xr.iter().zip(mr).zip(wr) {
        let r = a - b;
        tail += r * r * c;
    }
    let c = [lo[0] + hi[0], lo[1] + hi[1], lo[2] + hi[2], lo[3] + hi[3]];
    ((c[0] + c[1]) + (c[2] + c[3])) + tail
}

#[inline(always)]
fn diag_rows_generic(
    means: &DMatrix<f64>,
    factors: &[Factor],
    xt: &DMatrix<f64>,
    out: &mut DMatrix<f64>,
) {
    let d = xt.nrows();
    let s = factors.len();
    let xs = xt.as_slice();
    let ms = means.as_slice();
    let os = out.as_mut_slice();
    for (t, col) in xs.chunks_exact(d.max(1)).enumerate() {
        for (j, f) in factors.iter().enumerate() {
            let mu = &ms[j * d..(j + 1) * d];
            let v = match f {
                Factor::Diagonal {
                    inv_var, log_norm, ..
                } => log_norm - 0.5 * weighted_sq(col, mu, inv_var.as_slice()),
                Factor::Spherical {
                    inv_var, log_norm, ..
                } => log_norm - 0.5 * sq_dist(col, mu) * inv_var,
                _ => continue,
            };
            os[t * s + j] = v;
        }
    }
}

/// AVX2 (no FMA) versions of [`weighted_sq`]: the same lane-wise operations in the
/// same order, so the results are bit-identical to the portable code.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use crate::hmm::distance::avx2::sq_dist;

    #[target_feature(enable = "avx2")]
    #[inline]
    fn reduce(lo: __m256d, hi: __m256d) -> f64 {
        let c = _mm256_add_pd(lo, hi);
        let mut a = [0.0f64; 4];
        // SAFETY: `a` holds four f64.
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), c) };
        (a[0] + a[1]) + (a[2] + a[3])
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn weighted_sq(x: &[f64], m: &[f64], w: &[f64]) -> f64 {
        let n = x.len().min(m.len()).min(w.len());
        let body = n - n % 8;
        let mut lo = _mm256_setzero_pd();
        let mut hi = _mm256_setzero_pd();
        let (xp, mp, wp) = (x.as_ptr(), m.as_ptr(), w.as_ptr());
        let mut i = 0;
        while i < body {
            // SAFETY: i + 8 <= n <= len of each slice.
            unsafe {
                let r0 = _mm256_sub_pd(_mm256_loadu_pd(xp.add(i)), _mm256_loadu_pd(mp.add(i)));
                let r1 = _mm256_sub_pd(
                    _mm256_loadu_pd(xp.add(i + 4)),
                    _mm256_loadu_pd(mp.add(i + 4)),
                );
                lo = _mm256_add_pd(
                    lo,
                    _mm256_mul_pd(_mm256_mul_pd(r0, r0), _mm256_loadu_pd(wp.add(i))),
                );
                hi = _mm256_add_pd(
                    hi,
                    _mm256_mul_pd(_mm256_mul_pd(r1, r1), _mm256_loadu_pd(wp.add(i + 4))),
                );
            }
            i += 8;
        }
        let mut tail = 0.0;
        for k in body..n {
            let r = x[k] - m[k];
            tail += r * r * w[k];
        }
        reduce(lo, hi) + tail
    }

    /// [`super::diag_rows_generic`] with the AVX2 kernels.
    #[target_feature(enable = "avx2")]
    pub(super) fn diag_rows(
        means: &nalgebra::DMatrix<f64>,
        factors: &[super::Factor],
        xt: &nalgebra::DMatrix<f64>,
        out: &mut nalgebra::DMatrix<f64>,
    ) {
        use super::Factor;
        let d = xt.nrows();
        let s = factors.len();
        let xs = xt.as_slice();
        let ms = means.as_slice();
        let os = out.as_mut_slice();
        for (t, col) in xs.chunks_exact(d.max(1)).enumerate() {
            let o = &mut os[t * s..(t + 1) * s];
            for (j, f) in factors.iter().enumerate() {
                let mu = &ms[j * d..(j + 1) * d];
                o[j] = match f {
                    Factor::Diagonal {
                        inv_var, log_norm, ..
                    } => log_norm - 0.5 * weighted_sq(col, mu, inv_var.as_slice()),
                    Factor::Spherical {
                        inv_var, log_norm, ..
                    } => log_norm - 0.5 * sq_dist(col, mu) * inv_var,
                    _ => continue,
                };
            }
        }
    }
}

/// AVX-512 versions: the eight accumulator lanes of [`weighted_sq`] are one 512-bit register; same
/// lane-wise operations and reduction order, so bit-identical to the portable code.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    use crate::hmm::distance::avx512::sq_dist;

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn reduce(acc: __m512d) -> f64 {
        let c = _mm256_add_pd(
            _mm512_castpd512_pd256(acc),
            _mm512_extractf64x4_pd::<1>(acc),
        );
        let mut a = [0.0f64; 4];
        // SAFETY: `a` holds four f64.
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), c) };
        (a[0] + a[1]) + (a[2] + a[3])
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn weighted_sq(x: &[f64], m: &[f64], w: &[f64]) -> f64 {
        let n = x.len().min(m.len()).min(w.len());
        let body = n - n % 8;
        let mut acc = _mm512_setzero_pd();
        let (xp, mp, wp) = (x.as_ptr(), m.as_ptr(), w.as_ptr());
        let mut i = 0;
        while i < body {
            // SAFETY: i + 8 <= n <= len of each slice.
            unsafe {
                let r = _mm512_sub_pd(_mm512_loadu_pd(xp.add(i)), _mm512_loadu_pd(mp.add(i)));
                acc = _mm512_add_pd(
                    acc,
                    _mm512_mul_pd(_mm512_mul_pd(r, r), _mm512_loadu_pd(wp.add(i))),
                );
            }
            i += 8;
        }
        let mut tail = 0.0;
        for k in body..n {
            let r = x[k] - m[k];
            tail += r * r * w[k];
        }
        reduce(acc) + tail
    }

    /// `ln N` of one frame under four diagonal states at once: four independent accumulators
    /// (one 512-bit register each, the eight lanes of [`weighted_sq`]) share each load of the
    /// frame; the four reductions `((c0 + c1) + (c2 + c3)) + tail` run side by side. Bit-identical
    /// to four calls of [`weighted_sq`].
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn four_states(x: &[f64], mu: [&[f64]; 4], iv: [&[f64]; 4], log_norm: [f64; 4]) -> [f64; 4] {
        let n = x.len();
        assert!(mu.iter().chain(iv.iter()).all(|v| v.len() >= n));
        let body = n - n % 8;
        let mut a0 = _mm512_setzero_pd();
        let mut a1 = _mm512_setzero_pd();
        let mut a2 = _mm512_setzero_pd();
        let mut a3 = _mm512_setzero_pd();
        let mut i = 0;
        while i < body {
            // SAFETY: i + 8 <= n <= the length of every slice (asserted above).
            unsafe {
                let xv = _mm512_loadu_pd(x.as_ptr().add(i));
                let r0 = _mm512_sub_pd(xv, _mm512_loadu_pd(mu[0].as_ptr().add(i)));
                let r1 = _mm512_sub_pd(xv, _mm512_loadu_pd(mu[1].as_ptr().add(i)));
                let r2 = _mm512_sub_pd(xv, _mm512_loadu_pd(mu[2].as_ptr().add(i)));
                let r3 = _mm512_sub_pd(xv, _mm512_loadu_pd(mu[3].as_ptr().add(i)));
                a0 = _mm512_add_pd(
                    a0,
                    _mm512_mul_pd(
                        _mm512_mul_pd(r0, r0),
                        _mm512_loadu_pd(iv[0].as_ptr().add(i)),
                    ),
                );
                a1 = _mm512_add_pd(
                    a1,
                    _mm512_mul_pd(
                        _mm512_mul_pd(r1, r1),
                        _mm512_loadu_pd(iv[1].as_ptr().add(i)),
                    ),
                );
                a2 = _mm512_add_pd(
                    a2,
                    _mm512_mul_pd(
                        _mm512_mul_pd(r2, r2),
                        _mm512_loadu_pd(iv[2].as_ptr().add(i)),
                    ),
                );
                a3 = _mm512_add_pd(
                    a3,
                    _mm512_mul_pd(
                        _mm512_mul_pd(r3, r3),
                        _mm512_loadu_pd(iv[3].as_ptr().add(i)),
                    ),
                );
            }
            i += 8;
        }
        let half =
            |a: __m512d| _mm256_add_pd(_mm512_castpd512_pd256(a), _mm512_extractf64x4_pd::<1>(a));
        let (c0, c1, c2, c3) = (half(a0), half(a1), half(a2), half(a3));
        // [c0_01, c1_01, c0_23, c1_23] and [c2_01, c3_01, c2_23, c3_23] (x_ij = x[i] + x[j]).
        let ha = _mm256_hadd_pd(c0, c1);
        let hb = _mm256_hadd_pd(c2, c3);
        let r = _mm256_add_pd(
            _mm256_permute2f128_pd::<0x20>(ha, hb),
            _mm256_permute2f128_pd::<0x31>(ha, hb),
        );
        let mut q = [0.0f64; 4];
        // SAFETY: `q` holds four f64.
        unsafe { _mm256_storeu_pd(q.as_mut_ptr(), r) };
        let mut out = [0.0f64; 4];
        for g in 0..4 {
            let mut tail = 0.0;
            for k in body..n {
                let r = x[k] - mu[g][k];
                tail += r * r * iv[g][k];
            }
            out[g] = log_norm[g] - 0.5 * (q[g] + tail);
        }
        out
    }

    /// [`super::diag_rows_generic`] with the AVX-512 kernels (four diagonal states per pass).
    #[target_feature(enable = "avx512f")]
    pub(super) fn diag_rows(
        means: &nalgebra::DMatrix<f64>,
        factors: &[super::Factor],
        xt: &nalgebra::DMatrix<f64>,
        out: &mut nalgebra::DMatrix<f64>,
    ) {
        use super::Factor;
        let d = xt.nrows();
        let s = factors.len();
        let xs = xt.as_slice();
        let ms = means.as_slice();
        let os = out.as_mut_slice();
        let diag: Vec<Option<(&[f64], f64)>> = factors
            .iter()
            .map(|f| match f {
                Factor::Diagonal {
                    inv_var, log_norm, ..
                } => Some((inv_var.as_slice(), *log_norm)),
                _ => None,
            })
            .collect();
        for (t, col) in xs.chunks_exact(d.max(1)).enumerate() {
            let o = &mut os[t * s..(t + 1) * s];
            let mut j = 0;
            while j + 4 <= s {
                if let (Some(f0), Some(f1), Some(f2), Some(f3)) =
                    (diag[j], diag[j + 1], diag[j + 2], diag[j + 3])
                {
                    let mu = |g: usize| &ms[(j + g) * d..(j + g + 1) * d];
                    let v = four_states(
                        col,
                        [mu(0), mu(1), mu(2), mu(3)],
                        [f0.0, f1.0, f2.0, f3.0],
                        [f0.1, f1.1, f2.1, f3.1],
                    );
                    o[j..j + 4].copy_from_slice(&v);
                    j += 4;
                } else {
                    break;
                }
            }
            for (jj, f) in factors.iter().enumerate().skip(j) {
                let mu = &ms[jj * d..(jj + 1) * d];
                o[jj] = match f {
                    Factor::Diagonal {
                        inv_var, log_norm, ..
                    } => log_norm - 0.5 * weighted_sq(col, mu, inv_var.as_slice()),
                    Factor::Spherical {
                        inv_var, log_norm, ..
                    } => log_norm - 0.5 * sq_dist(col, mu) * inv_var,
                    _ => continue,
                };
            }
        }
    }
}

fn diag_rows(means: &DMatrix<f64>, factors: &[Factor], xt: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked above). No FMA is used, so results are
            // bit-identical to the generic path.
            unsafe { avx512::diag_rows(means, factors, xt, out) };
            return;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked above). No FMA is used, so results are
            // bit-identical to the generic path.
            unsafe { avx2::diag_rows(means, factors, xt, out) };
            return;
        }
    }
    diag_rows_generic(means, factors, xt, out)
}

/// Log densities of every frame under every state: an S x T matrix (frame t is column t).
/// `means` is d x S, `xt` is d x T (frames as columns).
pub(crate) fn log_densities(
    means: &DMatrix<f64>,
    factors: &[Factor],
    xt: &DMatrix<f64>,
) -> DMatrix<f64> {
    let (d, t_len) = xt.shape();
    let s = factors.len();
    let mut out = DMatrix::zeros(s, t_len);
    if factors
        .iter()
        .any(|f| matches!(f, Factor::Diagonal { .. } | Factor::Spherical { .. }))
    {
        diag_rows(means, factors, xt, &mut out);
    }
    let mut resid = DMatrix::zeros(0, 0);
    for (j, f) in factors.iter().enumerate() {
        match f {
            Factor::Full {
                chol_inv, log_norm, ..
            } => {
                centre_into(&mut resid, xt, means.column(j).as_slice());
                let y = lower_triangular_times(chol_inv, &resid);
                for t in 0..t_len {
                    let c = &y.as_slice()[t * d..(t + 1) * d];
                    out[(j, t)] = log_norm - 0.5 * sum_sq(c);
                }
            }
            Factor::Ppca {
                proj,
                inv_noise,
                log_norm,
                ..
            } => {
                centre_into(&mut resid, xt, means.column(j).as_slice());
                let z = proj * &resid;
                let q = z.nrows();
                for t in 0..t_len {
                    let r2 = sum_sq(&resid.as_slice()[t * d..(t + 1) * d]);
                    let z2 = sum_sq(&z.as_slice()[t * q..(t + 1) * q]);
                    out[(j, t)] = log_norm - 0.5 * (r2 - z2).max(0.0) * inv_noise;
                }
            }
            _ => {}
        }
    }
    out
}

/// `resid = xt - mean 1^T`, reusing the buffer.
pub(crate) fn centre_into(resid: &mut DMatrix<f64>, xt: &DMatrix<f64>, mean: &[f64]) {
    let d = xt.nrows();
    if resid.shape() != xt.shape() {
        *resid = DMatrix::zeros(xt.nrows(), xt.ncols());
    }
    for (rc, xc) in resid
        .as_mut_slice()
        .chunks_exact_mut(d.max(1))
        .zip(xt.as_slice().chunks_exact(d.max(1)))
    {
        for ((r, x), m) in rc.iter_mut().zip(xc).zip(mean) {
            *r = x - m;
        }
    }
}

fn sum_sq(v: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let c = v.chunks_exact(4);
    let r = c.remainder();
    for x in c {
        for l in 0..4 {
            acc[l] += x[l] * x[l];
        }
    }
    let tail: f64 = r.iter().map(|x| x * x).sum();
    (acc[0] + acc[2]) + (acc[1] + acc[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    fn direct(mean: &DVector<f64>, cov: &DMatrix<f64>, x: &DVector<f64>) -> f64 {
        // Reference through an explicit eigen-decomposition (test only).
        let e = cov.clone().symmetric_eigen();
        let r = x - mean;
        let mut quad = 0.0;
        let mut log_det = 0.0;
        for k in 0..e.eigenvalues.len() {
            let p = e.eigenvectors.column(k).dot(&r);
            quad += p * p / e.eigenvalues[k];
            log_det += e.eigenvalues[k].ln();
        }
        -0.5 * (x.len() as f64 * LN_2PI + log_det + quad)
    }

    #[test]
    fn every_kind_matches_the_dense_density() {
        let d = 11;
        let mean = DVector::from_fn(d, |i, _| (i as f64 * 0.7).sin());
        let w = DMatrix::from_fn(d, 2, |i, j| ((i * 3 + j) as f64).cos());
        let a = DMatrix::from_fn(d, d, |i, j| ((i * 7 + j * 5) as f64).sin());
        let full = &a * a.transpose() + DMatrix::identity(d, d) * 0.3;
        let covs = [
            Covariance::Spherical(0.8),
            Covariance::Diagonal(DVector::from_fn(d, |i, _| 0.5 + i as f64 * 0.1)),
            Covariance::Full(full),
            Covariance::Ppca { w, noise_var: 0.2 },
        ];
        let xt = DMatrix::from_fn(d, 3, |i, t| (i as f64 + 2.0 * t as f64).cos() * 2.0);
        for (j, cov) in covs.iter().enumerate() {
            let f = Factor::new(cov, d, j).unwrap();
            let means = DMatrix::from_columns(std::slice::from_ref(&mean));
            let got = log_densities(&means, std::slice::from_ref(&f), &xt);
            for t in 0..3 {
                let want = direct(&mean, &cov.to_full(d), &xt.column(t).into_owned());
                assert!(
                    (got[(0, t)] - want).abs() < 1e-9 * want.abs().max(1.0),
                    "{j} {t}"
                );
            }
        }
    }

    #[test]
    fn jitter_rescues_a_singular_matrix() {
        let v = DVector::from_vec(vec![1.0, 1.0, 1.0]);
        let m = &v * v.transpose();
        let (_, jitter) = cholesky_with_jitter(&m).unwrap();
        assert!(jitter > 0.0);
    }
}
