//! Diagonal E-step moments about each state's mean, `f_j = sum_t g_jt (x_t - m_j)` and
//! `q_j = sum_t g_jt (x_t - m_j)^2`: a portable loop and AVX2 / AVX-512 kernels that perform the
//! same operations in the same order for every entry (no FMA), so all give the same bits.

/// First and second moments about each state's mean, `f_j = sum_t g_jt (x_t - m_j)` and
/// `q_j = sum_t g_jt (x_t - m_j)^2` (d x S, column-major like `means`), summed over frames in order.
/// Frames with `g_jt == 0` are skipped: they would add exact zeros (x and m are finite).
pub(crate) fn diag_moments(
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
        if s == 4 {
            four_states(xs, d, gamma, means, f, q);
            return;
        }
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

    /// [`super::avx512`]'s four-state kernel on 256-bit registers (blocks of 4 features).
    #[target_feature(enable = "avx2")]
    fn four_states(
        xs: &[f64],
        d: usize,
        gamma: &[f64],
        means: &[f64],
        f: &mut [f64],
        q: &mut [f64],
    ) {
        const S: usize = 4;
        let t_len = gamma.len() / S;
        assert!(xs.len() >= t_len * d && means.len() >= S * d);
        assert!(f.len() >= S * d && q.len() >= S * d);
        let body4 = d - d % 4;
        let mut t0 = 0;
        while t0 < t_len {
            let t1 = (t0 + TILE).min(t_len);
            let mut kb = 0;
            while kb < body4 {
                // SAFETY: kb + 4 <= d; j * d + kb + 4 <= S * d <= len of means, f and q; every
                // frame offset t * d + kb + 4 <= t_len * d <= xs.len(); t * S + j < gamma.len()
                // (all asserted above).
                unsafe {
                    let mut m = [_mm256_setzero_pd(); S];
                    let mut fa = [_mm256_setzero_pd(); S];
                    let mut qa = [_mm256_setzero_pd(); S];
                    for j in 0..S {
                        m[j] = _mm256_loadu_pd(means.as_ptr().add(j * d + kb));
                        fa[j] = _mm256_loadu_pd(f.as_ptr().add(j * d + kb));
                        qa[j] = _mm256_loadu_pd(q.as_ptr().add(j * d + kb));
                    }
                    for t in t0..t1 {
                        let x = _mm256_loadu_pd(xs.as_ptr().add(t * d + kb));
                        for j in 0..S {
                            let w = *gamma.get_unchecked(t * S + j);
                            if w == 0.0 {
                                continue;
                            }
                            let r = _mm256_sub_pd(x, m[j]);
                            let wr = _mm256_mul_pd(_mm256_set1_pd(w), r);
                            fa[j] = _mm256_add_pd(fa[j], wr);
                            qa[j] = _mm256_add_pd(qa[j], _mm256_mul_pd(wr, r));
                        }
                    }
                    for j in 0..S {
                        _mm256_storeu_pd(f.as_mut_ptr().add(j * d + kb), fa[j]);
                        _mm256_storeu_pd(q.as_mut_ptr().add(j * d + kb), qa[j]);
                    }
                }
                kb += 4;
            }
            t0 = t1;
        }
        if body4 < d {
            super::diag_moments_range(xs, d, gamma, S, means, f, q, body4..d);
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
        if s == 4 {
            four_states(xs, d, gamma, means, f, q);
            return;
        }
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

    /// Four states side by side: for each block of 8 features, the eight accumulators (first and
    /// second moments of each state) stay in registers while the frames of an L1-sized tile pass
    /// once, each frame block loaded once for all four states. Every entry still adds its frames in
    /// order with the same operations, so the bits are those of the portable loop.
    #[target_feature(enable = "avx512f")]
    fn four_states(
        xs: &[f64],
        d: usize,
        gamma: &[f64],
        means: &[f64],
        f: &mut [f64],
        q: &mut [f64],
    ) {
        const S: usize = 4;
        let t_len = gamma.len() / S;
        assert!(xs.len() >= t_len * d && means.len() >= S * d);
        assert!(f.len() >= S * d && q.len() >= S * d);
        let body8 = d - d % 8;
        let mut t0 = 0;
        while t0 < t_len {
            let t1 = (t0 + super::avx2::TILE).min(t_len);
            let mut kb = 0;
            while kb < body8 {
                // SAFETY: kb + 8 <= d; j * d + kb + 8 <= S * d <= len of means, f and q; every
                // frame offset t * d + kb + 8 <= t_len * d <= xs.len(); t * S + j < gamma.len()
                // (all asserted above).
                unsafe {
                    let mut m = [_mm512_setzero_pd(); S];
                    let mut fa = [_mm512_setzero_pd(); S];
                    let mut qa = [_mm512_setzero_pd(); S];
                    for j in 0..S {
                        m[j] = _mm512_loadu_pd(means.as_ptr().add(j * d + kb));
                        fa[j] = _mm512_loadu_pd(f.as_ptr().add(j * d + kb));
                        qa[j] = _mm512_loadu_pd(q.as_ptr().add(j * d + kb));
                    }
                    for t in t0..t1 {
                        let x = _mm512_loadu_pd(xs.as_ptr().add(t * d + kb));
                        for j in 0..S {
                            let w = *gamma.get_unchecked(t * S + j);
                            if w == 0.0 {
                                continue;
                            }
                            let r = _mm512_sub_pd(x, m[j]);
                            let wr = _mm512_mul_pd(_mm512_set1_pd(w), r);
                            fa[j] = _mm512_add_pd(fa[j], wr);
                            qa[j] = _mm512_add_pd(qa[j], _mm512_mul_pd(wr, r));
                        }
                    }
                    for j in 0..S {
                        _mm512_storeu_pd(f.as_mut_ptr().add(j * d + kb), fa[j]);
                        _mm512_storeu_pd(q.as_mut_ptr().add(j * d + kb), qa[j]);
                    }
                }
                kb += 8;
            }
            t0 = t1;
        }
        if body8 < d {
            super::diag_moments_range(xs, d, gamma, S, means, f, q, body8..d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels_match_the_portable_loop_bit_for_bit() {
        for (d, s) in [(56, 4), (13, 4), (7, 3), (56, 5), (20, 1)] {
            let t_len = 131;
            let xs: Vec<f64> = (0..d * t_len)
                .map(|i| (i as f64 * 0.731).sin() * 3.0)
                .collect();
            let gamma: Vec<f64> = (0..s * t_len)
                .map(|i| {
                    if i % 7 == 3 {
                        0.0
                    } else {
                        ((i as f64) * 0.37).cos().abs()
                    }
                })
                .collect();
            let means: Vec<f64> = (0..d * s).map(|i| (i as f64 * 0.19).cos()).collect();
            let (mut f, mut q) = (vec![0.5; d * s], vec![0.25; d * s]);
            diag_moments(&xs, d, &gamma, s, &means, &mut f, &mut q);
            let (mut f0, mut q0) = (vec![0.5; d * s], vec![0.25; d * s]);
            diag_moments_range(&xs, d, &gamma, s, &means, &mut f0, &mut q0, 0..d);
            assert_eq!(f, f0, "d {d} s {s}");
            assert_eq!(q, q0, "d {d} s {s}");
        }
    }
}
