//! Squared Euclidean distances (k-means, the initialisers, spherical densities): one frame against
//! one or several centres. AVX-512 or AVX2 when the CPU has them, bit-identical to the portable
//! loop: the same lane-wise operations in the same order (no FMA), reduced as
//! `((a0 + a4) + (a1 + a5)) + ((a2 + a6) + (a3 + a7)) + tail`.

/// The instruction set the kernels use, detected once per pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Isa {
    Avx512,
    Avx2,
    Portable,
}

impl Isa {
    pub(crate) fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }
}

/// Sum of `(x - m)^2` with eight independent accumulators kept as two 4-lane halves (`lo[l]` =
/// lane `l`, `hi[l]` = lane `l + 4`), so they map onto two 256-bit or one 512-bit register.
#[inline(always)]
pub(crate) fn sq_dist(x: &[f64], m: &[f64]) -> f64 {
    let mut lo = [0.0f64; 4];
    let mut hi = [0.0f64; 4];
    let n = x.len().min(m.len());
    let (x, m) = (&x[..n], &m[..n]);
    let xc = x.chunks_exact(8);
    let mc = m.chunks_exact(8);
    let (xr, mr) = (xc.remainder(), mc.remainder());
    for (xs, ms) in xc.zip(mc) {
        for l in 0..4 {
            let r = xs[l] - ms[l];
            lo[l] += r * r;
        }
        for l in 0..4 {
            let r = xs[l + 4] - ms[l + 4];
            hi[l] += r * r;
        }
    }
    let mut tail = 0.0;
    for (a, b) in xr.iter().zip(mr) {
        let r = a - b;
        tail += r * r;
    }
    let c = [lo[0] + hi[0], lo[1] + hi[1], lo[2] + hi[2], lo[3] + hi[3]];
    ((c[0] + c[1]) + (c[2] + c[3])) + tail
}

/// Squared distance between two frames with the fastest kernel of `isa`.
#[inline]
pub(crate) fn sq_dist_with(isa: Isa, x: &[f64], m: &[f64]) -> f64 {
    match isa {
        // SAFETY: `Isa::detect` returned this variant, so the CPU has the feature.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { avx512::sq_dist(x, m) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { avx2::sq_dist(x, m) },
        _ => sq_dist(x, m),
    }
}

/// Squared distance between two frames (detects the instruction set on every call).
pub(crate) fn squared_distance(x: &[f64], m: &[f64]) -> f64 {
    sq_dist_with(Isa::detect(), x, m)
}

/// Squared distances from frame `x` (d values) to every centre of `centres` (d x k, column-major):
/// `out[c]` is bit-identical to `squared_distance(x, centre c)`; four centres share each load of
/// the frame.
#[inline]
pub(crate) fn sq_dists_with(isa: Isa, x: &[f64], centres: &[f64], out: &mut [f64]) {
    let d = x.len();
    match isa {
        // SAFETY: `Isa::detect` returned this variant, so the CPU has the feature.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { avx512::sq_dists(x, centres, out) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { avx2::sq_dists(x, centres, out) },
        _ => {
            for (o, c) in out.iter_mut().zip(centres.chunks_exact(d.max(1))) {
                *o = sq_dist(x, c);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx2")]
    #[inline]
    fn reduce(lo: __m256d, hi: __m256d) -> f64 {
        let c = _mm256_add_pd(lo, hi);
        let mut a = [0.0f64; 4];
        // SAFETY: `a` holds four f64.
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), c) };
        (a[0] + a[1]) + (a[2] + a[3])
    }

    /// [`super::sq_dist`] on 256-bit registers.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn sq_dist(x: &[f64], m: &[f64]) -> f64 {
        let n = x.len().min(m.len());
        let body = n - n % 8;
        let mut lo = _mm256_setzero_pd();
        let mut hi = _mm256_setzero_pd();
        let (xp, mp) = (x.as_ptr(), m.as_ptr());
        let mut i = 0;
        while i < body {
            // SAFETY: i + 8 <= n <= len of each slice.
            unsafe {
                let r0 = _mm256_sub_pd(_mm256_loadu_pd(xp.add(i)), _mm256_loadu_pd(mp.add(i)));
                let r1 = _mm256_sub_pd(
                    _mm256_loadu_pd(xp.add(i + 4)),
                    _mm256_loadu_pd(mp.add(i + 4)),
                );
                lo = _mm256_add_pd(lo, _mm256_mul_pd(r0, r0));
                hi = _mm256_add_pd(hi, _mm256_mul_pd(r1, r1));
            }
            i += 8;
        }
        let mut tail = 0.0;
        for k in body..n {
            let r = x[k] - m[k];
            tail += r * r;
        }
        reduce(lo, hi) + tail
    }

    /// [`super::sq_dists_with`]: four centres at a time, each with its own accumulators.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn sq_dists(x: &[f64], centres: &[f64], out: &mut [f64]) {
        let d = x.len();
        let k = out.len();
        assert!(centres.len() >= k * d);
        let body = d - d % 8;
        let mut c = 0;
        while c + 4 <= k {
            let mut lo = [_mm256_setzero_pd(); 4];
            let mut hi = [_mm256_setzero_pd(); 4];
            let mut i = 0;
            while i < body {
                // SAFETY: i + 8 <= d; (c + g) * d + i + 8 <= k * d <= centres.len().
                unsafe {
                    let x0 = _mm256_loadu_pd(x.as_ptr().add(i));
                    let x1 = _mm256_loadu_pd(x.as_ptr().add(i + 4));
                    for g in 0..4 {
                        let m = centres.as_ptr().add((c + g) * d + i);
                        let r0 = _mm256_sub_pd(x0, _mm256_loadu_pd(m));
                        let r1 = _mm256_sub_pd(x1, _mm256_loadu_pd(m.add(4)));
                        lo[g] = _mm256_add_pd(lo[g], _mm256_mul_pd(r0, r0));
                        hi[g] = _mm256_add_pd(hi[g], _mm256_mul_pd(r1, r1));
                    }
                }
                i += 8;
            }
            for g in 0..4 {
                let m = &centres[(c + g) * d..(c + g + 1) * d];
                let mut tail = 0.0;
                for j in body..d {
                    let r = x[j] - m[j];
                    tail += r * r;
                }
                out[c + g] = reduce(lo[g], hi[g]) + tail;
            }
            c += 4;
        }
        for cc in c..k {
            out[cc] = sq_dist(x, &centres[cc * d..(cc + 1) * d]);
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512 {
    use std::arch::x86_64::*;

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

    /// [`super::sq_dist`]: the eight accumulator lanes are one 512-bit register.
    #[target_feature(enable = "avx512f")]
    #[inline]
    pub(crate) fn sq_dist(x: &[f64], m: &[f64]) -> f64 {
        let n = x.len().min(m.len());
        let body = n - n % 8;
        let mut acc = _mm512_setzero_pd();
        let (xp, mp) = (x.as_ptr(), m.as_ptr());
        let mut i = 0;
        while i < body {
            // SAFETY: i + 8 <= n <= len of each slice.
            unsafe {
                let r = _mm512_sub_pd(_mm512_loadu_pd(xp.add(i)), _mm512_loadu_pd(mp.add(i)));
                acc = _mm512_add_pd(acc, _mm512_mul_pd(r, r));
            }
            i += 8;
        }
        let mut tail = 0.0;
        for k in body..n {
            let r = x[k] - m[k];
            tail += r * r;
        }
        reduce(acc) + tail
    }

    /// [`super::sq_dists_with`]: four centres at a time, one accumulator register each.
    #[target_feature(enable = "avx512f")]
    #[inline]
    pub(crate) fn sq_dists(x: &[f64], centres: &[f64], out: &mut [f64]) {
        let d = x.len();
        let k = out.len();
        assert!(centres.len() >= k * d);
        let body = d - d % 8;
        let mut c = 0;
        while c + 4 <= k {
            let mut acc = [_mm512_setzero_pd(); 4];
            let mut i = 0;
            while i < body {
                // SAFETY: i + 8 <= d; (c + g) * d + i + 8 <= k * d <= centres.len().
                unsafe {
                    let xv = _mm512_loadu_pd(x.as_ptr().add(i));
                    for g in 0..4 {
                        let m = centres.as_ptr().add((c + g) * d + i);
                        let r = _mm512_sub_pd(xv, _mm512_loadu_pd(m));
                        acc[g] = _mm512_add_pd(acc[g], _mm512_mul_pd(r, r));
                    }
                }
                i += 8;
            }
            for g in 0..4 {
                let m = &centres[(c + g) * d..(c + g + 1) * d];
                let mut tail = 0.0;
                for j in body..d {
                    let r = x[j] - m[j];
                    tail += r * r;
                }
                out[c + g] = reduce(acc[g]) + tail;
            }
            c += 4;
        }
        for cc in c..k {
            out[cc] = sq_dist(x, &centres[cc * d..(cc + 1) * d]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kernel_gives_the_same_bits() {
        for d in [1, 3, 8, 13, 56, 61] {
            let x: Vec<f64> = (0..d).map(|i| (i as f64 * 0.37).sin() * 3.0).collect();
            let centres: Vec<f64> = (0..6 * d)
                .map(|i| (i as f64 * 0.11).cos() * 2.0 + 0.5)
                .collect();
            let want: Vec<f64> = centres.chunks_exact(d).map(|c| sq_dist(&x, c)).collect();
            for isa in [Isa::detect(), Isa::Portable] {
                let mut got = vec![0.0; 6];
                sq_dists_with(isa, &x, &centres, &mut got);
                assert_eq!(got, want, "{isa:?} d={d}");
                for (c, w) in centres.chunks_exact(d).zip(&want) {
                    assert_eq!(sq_dist_with(isa, &x, c).to_bits(), w.to_bits());
                }
            }
        }
    }
}
