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

/// Frames handled together by the kernel (two 8-lane registers per state).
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
    let mut out = vec![None; models.len()];
    out.par_chunks_mut(CHUNK)
        .zip(models.par_chunks(CHUNK))
        .for_each(|(medians, chunk)| score_chunk(chunk, probe, medians));
    out
}

fn score_chunk(models: &[&CompactModel], probe: &SampledProbe, out: &mut [Option<f32>]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA, checked just above.
            return unsafe { score_chunk_avx2(models, probe, out) };
        }
    }
    score_chunk_body::<false>(models, probe, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn score_chunk_avx2(models: &[&CompactModel], probe: &SampledProbe, out: &mut [Option<f32>]) {
    score_chunk_body::<true>(models, probe, out)
}

/// `FMA`: fuse the multiply-adds (only where the CPU has FMA: elsewhere a fused one is a slow
/// library call).
#[inline(always)]
fn score_chunk_body<const FMA: bool>(
    models: &[&CompactModel],
    probe: &SampledProbe,
    out: &mut [Option<f32>],
) {
    for (model, median) in models.iter().zip(out.iter_mut()) {
        *median = if model.dims() != probe.dims {
            None
        } else {
            match model.states() {
                1 => model_median::<1, FMA>(model, probe),
                2 => model_median::<2, FMA>(model, probe),
                3 => model_median::<3, FMA>(model, probe),
                4 => model_median::<4, FMA>(model, probe),
                5 => model_median::<5, FMA>(model, probe),
                6 => model_median::<6, FMA>(model, probe),
                7 => model_median::<7, FMA>(model, probe),
                8 => model_median::<8, FMA>(model, probe),
                _ => None,
            }
        };
    }
}

/// The median over sampled frames of `max_k (c_k − Σ_d h_kd (x_d − m_kd)²)` less the background.
#[inline(always)]
fn model_median<const K: usize, const FMA: bool>(
    model: &CompactModel,
    probe: &SampledProbe,
) -> Option<f32> {
    const { assert!(K <= MAX_COMPACT_STATES) };
    let dims = probe.dims;
    let (means, halves) = (model.means(), model.half_precisions());
    let constants = model.constants_thawed(&probe.frozen);
    let mut best = [f32::NEG_INFINITY; SAMPLED_FRAMES];
    for base in (0..SAMPLED_FRAMES).step_by(FRAMES_PER_BLOCK) {
        let mut acc = [[0.0f32; FRAMES_PER_BLOCK]; K];
        for (k, row) in acc.iter_mut().enumerate() {
            *row = [constants[k]; FRAMES_PER_BLOCK];
        }
        for d in 0..dims {
            let at = d * SAMPLED_FRAMES + base;
            let x = &probe.data[at..at + FRAMES_PER_BLOCK];
            for (k, row) in acc.iter_mut().enumerate() {
                let (m, minus_h) = (means[k * dims + d], -halves[k * dims + d]);
                for (a, &x) in row.iter_mut().zip(x) {
                    let diff = x - m;
                    *a = if FMA {
                        (minus_h * diff).mul_add(diff, *a)
                    } else {
                        minus_h * diff * diff + *a
                    };
                }
            }
        }
        let block = &mut best[base..base + FRAMES_PER_BLOCK];
        for row in &acc {
            for (b, &a) in block.iter_mut().zip(row) {
                *b = b.max(a);
            }
        }
    }
    for (b, &u) in best.iter_mut().zip(&probe.background) {
        *b -= u;
    }
    let (_, median, _) = best.select_nth_unstable_by((SAMPLED_FRAMES - 1) / 2, f32::total_cmp);
    median.is_finite().then_some(*median)
}

#[cfg(test)]
mod tests {
    use super::*;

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
