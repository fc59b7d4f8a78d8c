//! Prescreening: the first, cheapest stage of identification against a large gallery. Every
//! compact model scores a few evenly spaced frames of the probe by the emission density of its
//! best state, ignoring the transitions, and takes their median; the best models by that score go
//! on to the HMM screen ([`super::screen`]), whose best go on to exact scoring.
//!
//! The per-frame value `max_k e_k(x_t)` bounds the forward recursion's conditional
//! `ln Σ_k p(k | x_<t) exp e_k(x_t)` from above and equals it wherever the model knows its
//! state, so the median over sampled frames follows the screened score closely at about a
//! fourteenth of its work for a 410-frame walk (no recursion, no `exp` or `ln`). It is only a
//! filter: the shortlist it passes on must be wide enough to hold the exact top candidates, which
//! the benchmark `gallery_scale` measures.

use super::compact::{CompactModel, MAX_COMPACT_STATES};
use crate::model::frozen_channels;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Probe frames a prescreen scores.
pub const SAMPLED_FRAMES: usize = 32;

/// Frames the portable kernel handles together, for every state at once.
const FRAMES_PER_BLOCK: usize = 16;

/// Models prescreened per parallel task.
const CHUNK: usize = 1024;

/// When a gallery is prescreened and how many models the prescreen passes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PrescreenPolicy {
    /// Compact models of one layout from which the prescreen runs. Default 8,192.
    pub from: usize,
    /// One model in this many is passed on. Default 128.
    pub keep_one_in: usize,
    /// But at least this many. Default 4,096.
    pub keep_at_least: usize,
    /// And at most this many. Default 16,384.
    pub keep_at_most: usize,
}

impl Default for PrescreenPolicy {
    fn default() -> Self {
        PrescreenPolicy {
            from: 8_192,
            keep_one_in: 128,
            keep_at_least: 4_096,
            keep_at_most: 16_384,
        }
    }
}

impl PrescreenPolicy {
    /// Models passed on to the HMM screen out of `models`, or `None` when `models` are too few
    /// to prescreen.
    pub fn keep(&self, models: usize) -> Option<usize> {
        (models >= self.from.max(1)).then(|| {
            (models / self.keep_one_in.max(1))
                .clamp(self.keep_at_least.min(self.keep_at_most), self.keep_at_most)
                .clamp(1, models)
        })
    }
}

/// A probe reduced to [`SAMPLED_FRAMES`] evenly spaced frames (all of a shorter walk, the last
/// repeated to fill), channel-major `f32`, with the background model's log-likelihood of each.
#[derive(Debug, Clone)]
pub struct SampledProbe {
    dims: usize,
    /// `[d · SAMPLED_FRAMES + f]`.
    data: Vec<f32>,
    /// What each sampled frame's value is measured against (0 without a background).
    background: [f32; SAMPLED_FRAMES],
    /// Channels that hold one value through the walk, and that value.
    frozen: Vec<(usize, f32)>,
}

impl SampledProbe {
    /// From raw features (rows = frames, columns = channels of the models' layout) and, when the
    /// background model scores this layout, its per-frame log-likelihoods of every frame.
    /// `None` for a walk without frames or a background of another length.
    pub fn new(raw: &DMatrix<f64>, background: Option<&[f64]>) -> Option<SampledProbe> {
        let (frames, dims) = raw.shape();
        if frames == 0 || background.is_some_and(|b| b.len() != frames) {
            return None;
        }
        let picked: Vec<usize> = (0..SAMPLED_FRAMES)
            .map(|f| ((2 * f + 1) * frames / (2 * SAMPLED_FRAMES)).min(frames - 1))
            .collect();
        let mut data = vec![0.0f32; dims * SAMPLED_FRAMES];
        for d in 0..dims {
            for (f, &t) in picked.iter().enumerate() {
                data[d * SAMPLED_FRAMES + f] = raw[(t, d)] as f32;
            }
        }
        let mut against = [0.0f32; SAMPLED_FRAMES];
        if let Some(background) = background {
            for (value, &t) in against.iter_mut().zip(&picked) {
                *value = background[t] as f32;
            }
        }
        if data.iter().chain(&against).any(|v| !v.is_finite()) {
            return None;
        }
        Some(SampledProbe {
            dims,
            frozen: frozen_channels(raw)
                .into_iter()
                .map(|d| (d, data[d * SAMPLED_FRAMES]))
                .collect(),
            data,
            background: against,
        })
    }
}

/// Per model, the median over sampled frames of the best state's emission log density less the
/// background's (`None` where a model has another channel count).
pub fn prescreen_medians(models: &[&CompactModel], probe: &SampledProbe) -> Vec<Option<f32>> {
    prescreen_with(models, probe, |_, median| median)
}

/// Per model, `value(model, median)` of its prescreen median ([`prescreen_medians`]): computed
/// while the model is in cache, so that ranking by it does not read every model again.
pub(super) fn prescreen_with<T, F>(
    models: &[&CompactModel],
    probe: &SampledProbe,
    value: F,
) -> Vec<Option<T>>
where
    T: Copy + Send,
    F: Fn(&CompactModel, f32) -> T + Sync,
{
    let mut out = vec![None; models.len()];
    out.par_chunks_mut(CHUNK)
        .zip(models.par_chunks(CHUNK))
        .for_each(|(values, chunk)| score_chunk(chunk, probe, values, &value));
    out
}

fn score_chunk<T, F: Fn(&CompactModel, f32) -> T>(
    models: &[&CompactModel],
    probe: &SampledProbe,
    out: &mut [Option<T>],
    value: &F,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA, checked just above.
            return unsafe { score_chunk_avx2(models, probe, out, value) };
        }
    }
    score_chunk_body::<false, T, F>(models, probe, out, value)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn score_chunk_avx2<T, F: Fn(&CompactModel, f32) -> T>(
    models: &[&CompactModel],
    probe: &SampledProbe,
    out: &mut [Option<T>],
    value: &F,
) {
    score_chunk_body::<true, T, F>(models, probe, out, value)
}

/// `AVX2`: run the AVX2 + FMA kernel (only where the CPU has both).
#[inline(always)]
fn score_chunk_body<const AVX2: bool, T, F: Fn(&CompactModel, f32) -> T>(
    models: &[&CompactModel],
    probe: &SampledProbe,
    out: &mut [Option<T>],
    value: &F,
) {
    for (at, (model, out)) in models.iter().zip(out.iter_mut()).enumerate() {
        if let Some(next) = models.get(at + 1) {
            next.prefetch();
        }
        let median = if model.dims() != probe.dims {
            None
        } else {
            match model.states() {
                1 => model_median::<1, AVX2>(model, probe),
                2 => model_median::<2, AVX2>(model, probe),
                3 => model_median::<3, AVX2>(model, probe),
                4 => model_median::<4, AVX2>(model, probe),
                5 => model_median::<5, AVX2>(model, probe),
                6 => model_median::<6, AVX2>(model, probe),
                7 => model_median::<7, AVX2>(model, probe),
                8 => model_median::<8, AVX2>(model, probe),
                _ => None,
            }
        };
        *out = median.map(|median| value(model, median));
    }
}

/// The median over sampled frames of `max_k (c_k − Σ_d h_kd (x_d − m_kd)²)` less the background.
#[inline(always)]
fn model_median<const K: usize, const AVX2: bool>(
    model: &CompactModel,
    probe: &SampledProbe,
) -> Option<f32> {
    const { assert!(K <= MAX_COMPACT_STATES) };
    let dims = probe.dims;
    let (means, halves) = (model.means(), model.half_precisions());
    let rows = StateRows::<K> {
        means: std::array::from_fn(|k| &means[k * dims..][..dims]),
        halves: std::array::from_fn(|k| &halves[k * dims..][..dims]),
        constants: model.constants_thawed(&probe.frozen),
    };
    #[cfg(target_arch = "x86_64")]
    let mut best = if AVX2 {
        // SAFETY: `AVX2` is only set where the CPU has AVX2 and FMA.
        unsafe { best_states_avx2(&rows, &probe.data) }
    } else {
        best_states(&rows, &probe.data)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let mut best = best_states(&rows, &probe.data);
    for (b, &u) in best.iter_mut().zip(&probe.background) {
        *b -= u;
    }
    let median = lower_median(&best);
    median.is_finite().then_some(median)
}

/// One model's states, each `dims` channels long.
struct StateRows<'a, const K: usize> {
    means: [&'a [f32]; K],
    /// `h_kd`.
    halves: [&'a [f32]; K],
    /// `c_k`, the probe's frozen channels folded in.
    constants: [f32; MAX_COMPACT_STATES],
}

/// `max_k (c_k − Σ_d h_kd (x_df − m_kd)²)` for each sampled frame `f` of `data` (channel-major).
fn best_states<const K: usize>(rows: &StateRows<'_, K>, data: &[f32]) -> [f32; SAMPLED_FRAMES] {
    let mut best = [f32::NEG_INFINITY; SAMPLED_FRAMES];
    for (block, best) in best.chunks_exact_mut(FRAMES_PER_BLOCK).enumerate() {
        let mut acc: [[f32; FRAMES_PER_BLOCK]; K] =
            std::array::from_fn(|k| [rows.constants[k]; FRAMES_PER_BLOCK]);
        for (d, column) in data.chunks_exact(SAMPLED_FRAMES).enumerate() {
            let x = &column[block * FRAMES_PER_BLOCK..][..FRAMES_PER_BLOCK];
            for (k, row) in acc.iter_mut().enumerate() {
                let (m, minus_h) = (rows.means[k][d], -rows.halves[k][d]);
                for (a, &x) in row.iter_mut().zip(x) {
                    let diff = x - m;
                    *a += minus_h * diff * diff;
                }
            }
        }
        for row in &acc {
            for (b, &a) in best.iter_mut().zip(row) {
                *b = b.max(a);
            }
        }
    }
    best
}

/// [`best_states`] in AVX2 registers with fused multiply-adds, one state at a time: its four
/// 8-frame accumulators stay in registers across the channels.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn best_states_avx2<const K: usize>(
    rows: &StateRows<'_, K>,
    data: &[f32],
) -> [f32; SAMPLED_FRAMES] {
    use std::arch::x86_64::{
        _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_max_ps, _mm256_mul_ps, _mm256_set1_ps,
        _mm256_storeu_ps, _mm256_sub_ps,
    };
    const LANES: usize = 8;
    const { assert!(SAMPLED_FRAMES == 4 * LANES) };
    // `max(a, b)` keeps `b` where `a` is NaN, as `f32::max` does.
    let mut best = [_mm256_set1_ps(f32::NEG_INFINITY); 4];
    for k in 0..K {
        let (means, halves) = (rows.means[k], rows.halves[k]);
        let mut acc = [_mm256_set1_ps(rows.constants[k]); 4];
        for ((column, &m), &h) in data.chunks_exact(SAMPLED_FRAMES).zip(means).zip(halves) {
            let (m, minus_h) = (_mm256_set1_ps(m), _mm256_set1_ps(-h));
            for (a, x) in acc.iter_mut().zip(column.chunks_exact(LANES)) {
                // SAFETY: `x` holds 8 values, one register's worth.
                let diff = _mm256_sub_ps(unsafe { _mm256_loadu_ps(x.as_ptr()) }, m);
                *a = _mm256_fmadd_ps(_mm256_mul_ps(minus_h, diff), diff, *a);
            }
        }
        for (b, a) in best.iter_mut().zip(acc) {
            *b = _mm256_max_ps(a, *b);
        }
    }
    let mut out = [0.0f32; SAMPLED_FRAMES];
    for (o, b) in out.chunks_exact_mut(LANES).zip(best) {
        // SAFETY: `o` holds 8 values, one register's worth.
        unsafe { _mm256_storeu_ps(o.as_mut_ptr(), b) };
    }
    out
}

/// The lower median of `values` in `f32::total_cmp` order, without branches: the largest value
/// that at most `(N − 1) / 2` others are below (a quickselect on 32 values mispredicts most of
/// its comparisons, and this runs once per model).
#[inline(always)]
fn lower_median<const N: usize>(values: &[f32; N]) -> f32 {
    // Integers that order as `total_cmp` orders the floats.
    let keys: [i32; N] = std::array::from_fn(|i| {
        let bits = values[i].to_bits() as i32;
        bits ^ (((bits >> 31) as u32) >> 1) as i32
    });
    let mut median = i32::MIN;
    for &key in &keys {
        let below = keys
            .iter()
            .map(|&other| i32::from(other < key))
            .sum::<i32>();
        if below <= ((N - 1) / 2) as i32 {
            median = median.max(key);
        }
    }
    let bits = median ^ (((median >> 31) as u32) >> 1) as i32;
    f32::from_bits(bits as u32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_default_policy_keeps_one_in_128_within_bounds() {
        let policy = PrescreenPolicy::default();
        assert_eq!(policy.keep(8_191), None);
        assert_eq!(policy.keep(10_000), Some(4_096));
        assert_eq!(policy.keep(1_000_000), Some(7_812));
        assert_eq!(policy.keep(10_000_000), Some(16_384));
        let odd = PrescreenPolicy {
            from: 0,
            keep_one_in: 0,
            keep_at_least: 50,
            keep_at_most: 10,
        };
        assert_eq!(odd.keep(0), None);
        assert_eq!(odd.keep(5), Some(5));
        assert_eq!(odd.keep(1_000), Some(10));
    }

    #[test]
    fn a_walk_without_frames_or_with_a_mismatched_background_is_not_sampled() {
        let raw = DMatrix::<f64>::zeros(0, 3);
        assert!(SampledProbe::new(&raw, None).is_none());
        let raw = DMatrix::<f64>::zeros(10, 3);
        assert!(SampledProbe::new(&raw, Some(&[0.0; 9])).is_none());
        assert!(SampledProbe::new(&raw, Some(&[0.0; 10])).is_some());
        let mut bad = raw.clone();
        bad[(5, 1)] = f64::NAN;
        assert!(SampledProbe::new(&bad, None).is_none());
    }

    #[test]
    fn the_kernels_agree_with_a_double_precision_sum() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut uniform = |low: f32, high: f32| rng.random_range(low..high);
        let dims = 56;
        let means: Vec<f32> = (0..4 * dims).map(|_| uniform(-90.0, 90.0)).collect();
        let halves: Vec<f32> = (0..4 * dims).map(|_| uniform(1e-3, 0.05)).collect();
        let data: Vec<f32> = (0..dims * SAMPLED_FRAMES)
            .map(|_| uniform(-90.0, 90.0))
            .collect();
        let mut constants = [0.0f32; MAX_COMPACT_STATES];
        constants[..4].copy_from_slice(&[-40.0, -35.5, -52.25, -47.0]);
        let rows = StateRows::<4> {
            means: std::array::from_fn(|k| &means[k * dims..][..dims]),
            halves: std::array::from_fn(|k| &halves[k * dims..][..dims]),
            constants,
        };
        let exact: Vec<f64> = (0..SAMPLED_FRAMES)
            .map(|f| {
                (0..4)
                    .map(|k| {
                        let sum: f64 = (0..dims)
                            .map(|d| {
                                let diff = f64::from(data[d * SAMPLED_FRAMES + f])
                                    - f64::from(means[k * dims + d]);
                                f64::from(halves[k * dims + d]) * diff * diff
                            })
                            .sum();
                        f64::from(constants[k]) - sum
                    })
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect();
        let close = |got: &[f32; SAMPLED_FRAMES]| {
            got.iter()
                .zip(&exact)
                .all(|(&g, &e)| (f64::from(g) - e).abs() <= 1e-5 * e.abs())
        };
        assert!(close(&best_states(&rows, &data)));
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA, checked just above.
            assert!(close(&unsafe { best_states_avx2(&rows, &data) }));
        }
    }

    #[test]
    fn the_lower_median_is_that_of_a_sort() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for round in 0..500 {
            let values: [f32; SAMPLED_FRAMES] =
                std::array::from_fn(|_| match rng.random_range(0..9) {
                    0 => f32::NEG_INFINITY,
                    1 if round % 7 == 0 => f32::NAN,
                    2 => -0.0,
                    3 => 0.0,
                    // Tenths, so that values repeat and ties are tested.
                    _ => rng.random_range(-1000..1000) as f32 / 10.0,
                });
            let mut sorted = values;
            sorted.sort_by(f32::total_cmp);
            let median = lower_median(&values);
            assert_eq!(
                median.to_bits(),
                sorted[(SAMPLED_FRAMES - 1) / 2].to_bits(),
                "{values:?}"
            );
        }
    }

    #[test]
    fn samples_spread_over_the_walk() {
        let raw = DMatrix::from_fn(320, 1, |t, _| t as f64);
        let probe = SampledProbe::new(&raw, None).expect("sampled");
        let frames: Vec<f32> = probe.data.clone();
        assert_eq!(frames[0], 5.0);
        assert_eq!(frames[SAMPLED_FRAMES - 1], 315.0);
        assert!(frames.windows(2).all(|w| w[1] - w[0] == 10.0));
        // A walk shorter than the sample repeats frames rather than inventing any.
        let short = DMatrix::from_fn(3, 1, |t, _| t as f64);
        let probe = SampledProbe::new(&short, None).expect("sampled");
        assert!(probe.data.iter().all(|&v| [0.0, 1.0, 2.0].contains(&v)));
    }
}
