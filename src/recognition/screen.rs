//! Screening: every compact model in a gallery scores the probe in `f32`, streamed in chunks over
//! the CPU threads with one scratch buffer per chunk, and the best few are kept for exact scoring.
//!
//! Per model: emission log densities in `f32` for 16 frames at a time with all states'
//! accumulators in registers; then the forward recursion in `f64` with the emissions kept in the
//! log domain (as the exact path does, so a state hundreds of nats behind in one frame still
//! counts), run for [`MODELS_PER_GROUP`] models at once, one model per SIMD lane, with branch-free
//! polynomial `exp` and `ln`; then the median. The kernels are compiled for AVX-512 and for
//! AVX2 + FMA and chosen at run time, with a portable fallback.

use super::compact::{CompactModel, MAX_COMPACT_STATES};
use crate::model::frozen_channels;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Frames handled together by the emission kernel.
const FRAMES_PER_BLOCK: usize = 16;

/// Models screened per parallel task.
const CHUNK: usize = 128;

/// Models whose forward recursions run side by side, one per SIMD lane.
const MODELS_PER_GROUP: usize = 8;

/// Predicted state probabilities are at least this (a state far behind keeps a trace).
const TINY: f64 = 1e-300;

/// State weights relative to the frame's best are at least `exp(EXP_FLOOR)`.
const EXP_FLOOR: f64 = -690.0;

/// A probe walk's raw features for screening: `f32`, frames padded to a multiple of
/// `FRAMES_PER_BLOCK` (16) and stored block by block, each block channel-major, so that the
/// emission kernel reads the probe front to back; optionally what each frame is measured against.
#[derive(Debug, Clone)]
pub struct Probe {
    frames: usize,
    padded: usize,
    dims: usize,
    /// `[(block · dims + d) · FRAMES_PER_BLOCK + f]` for frame `block · FRAMES_PER_BLOCK + f`.
    data: Vec<f32>,
    /// The background model's log-likelihood of each frame, or empty.
    background: Vec<f64>,
    /// Channels that hold one value through the walk, and that value.
    frozen: Vec<(usize, f32)>,
}

impl Probe {
    /// From raw features (rows = frames, columns = channels of the models' layout).
    pub fn new(raw: &DMatrix<f64>) -> Probe {
        let (frames, dims) = raw.shape();
        let padded = frames.div_ceil(FRAMES_PER_BLOCK) * FRAMES_PER_BLOCK;
        let mut data = vec![0.0f32; dims * padded];
        for t in 0..frames {
            let (block, f) = (t / FRAMES_PER_BLOCK, t % FRAMES_PER_BLOCK);
            for d in 0..dims {
                data[(block * dims + d) * FRAMES_PER_BLOCK + f] = raw[(t, d)] as f32;
            }
        }
        Probe {
            frames,
            padded,
            dims,
            frozen: frozen_channels(raw)
                .into_iter()
                .map(|d| (d, raw[(0, d)] as f32))
                .collect(),
            data,
            background: Vec::new(),
        }
    }

    /// From raw features and the background model's log-likelihood of each frame: the screened
    /// median is then that of the per-frame ratios against the background, as the exact ratio
    /// ([`super::normalisation::ubm_ratio`]) takes it. `None` when the lengths differ.
    pub fn with_background(raw: &DMatrix<f64>, background: &[f64]) -> Option<Probe> {
        if background.len() != raw.nrows() {
            return None;
        }
        let mut probe = Probe::new(raw);
        probe.background = background.to_vec();
        Some(probe)
    }

    /// Frames of the walk.
    pub fn frames(&self) -> usize {
        self.frames
    }
}

/// A screened model: its index in the gallery and its approximate normalised score.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Screened {
    /// Index into the screened slice.
    pub index: usize,
    /// Approximate normalised score (the median taken over the ratios against the background,
    /// for a probe that has one): within about 1e-4 of the exact one where the model fits, at
    /// most 0.5 % of the score lower anywhere (a model that fits terribly may screen higher).
    pub score: f64,
}

/// Working memory of one screening task, for [`MODELS_PER_GROUP`] models at a time.
struct Scratch {
    /// `√h_kd` of one model, `[k · dims + d]`.
    scales: Vec<f32>,
    /// `√h_kd · m_kd` of one model, `[k · dims + d]`.
    scaled_means: Vec<f32>,
    /// `e_kt` of one model, state-major: `[k · padded + t]`.
    model_emissions: Vec<f32>,
    /// `e_kt` of the group's models, frame-major: `[(t · K + k) · MODELS_PER_GROUP + lane]`.
    log_emissions: Vec<f32>,
    /// Per-frame conditional log-likelihoods of the group's models: `[t · MODELS_PER_GROUP + lane]`.
    conditionals: Vec<f64>,
    /// One model's per-frame ratios, whose median is taken.
    ratios: Vec<f64>,
}

impl Scratch {
    fn new(padded: usize, dims: usize) -> Scratch {
        Scratch {
            scales: vec![0.0; MAX_COMPACT_STATES * dims],
            scaled_means: vec![0.0; MAX_COMPACT_STATES * dims],
            model_emissions: vec![0.0; MAX_COMPACT_STATES * padded],
            log_emissions: vec![0.0; MODELS_PER_GROUP * MAX_COMPACT_STATES * padded],
            conditionals: vec![0.0; MODELS_PER_GROUP * padded],
            ratios: vec![0.0; padded],
        }
    }
}

/// Approximate normalised scores of `probe` under every model (`None` where a model has another
/// channel count or no finite score: score those exactly).
pub fn screen_scores(models: &[&CompactModel], probe: &Probe) -> Vec<Option<f64>> {
    let mut out = vec![None; models.len()];
    out.par_chunks_mut(CHUNK)
        .zip(models.par_chunks(CHUNK))
        .for_each(|(scores, chunk)| {
            let mut scratch = Scratch::new(probe.padded, probe.dims);
            score_chunk(chunk, probe, &mut scratch, scores);
        });
    out
}

/// The `keep` best models by approximate score, best first, and the indices of the models that
/// could not be screened.
pub fn shortlist(
    models: &[&CompactModel],
    probe: &Probe,
    keep: usize,
) -> (Vec<Screened>, Vec<usize>) {
    let scores = screen_scores(models, probe);
    let mut unscreened = Vec::new();
    let mut screened: Vec<Screened> = Vec::with_capacity(models.len());
    for (index, score) in scores.into_iter().enumerate() {
        match score {
            Some(score) => screened.push(Screened { index, score }),
            None => unscreened.push(index),
        }
    }
    let order =
        |a: &Screened, b: &Screened| b.score.total_cmp(&a.score).then(a.index.cmp(&b.index));
    if screened.len() > keep && keep > 0 {
        screened.select_nth_unstable_by(keep - 1, order);
    }
    screened.truncate(keep);
    screened.sort_by(order);
    (screened, unscreened)
}

fn score_chunk(
    models: &[&CompactModel],
    probe: &Probe,
    scratch: &mut Scratch,
    out: &mut [Option<f64>],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
        {
            // SAFETY: the CPU has AVX-512F and DQ, checked just above.
            return unsafe { score_chunk_avx512(models, probe, scratch, out) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA, checked just above.
            return unsafe { score_chunk_avx2(models, probe, scratch, out) };
        }
    }
    score_chunk_body::<false>(models, probe, scratch, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
fn score_chunk_avx512(
    models: &[&CompactModel],
    probe: &Probe,
    scratch: &mut Scratch,
    out: &mut [Option<f64>],
) {
    score_chunk_body::<true>(models, probe, scratch, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn score_chunk_avx2(
    models: &[&CompactModel],
    probe: &Probe,
    scratch: &mut Scratch,
    out: &mut [Option<f64>],
) {
    score_chunk_body::<true>(models, probe, scratch, out)
}

#[inline(always)]
fn score_chunk_body<const FMA: bool>(
    models: &[&CompactModel],
    probe: &Probe,
    scratch: &mut Scratch,
    out: &mut [Option<f64>],
) {
    let usable = |m: &CompactModel| m.dims() == probe.dims && probe.frames > 0;
    let mut at = 0;
    while at < models.len() {
        // A group: up to MODELS_PER_GROUP consecutive usable models with the same state count,
        // padded with copies of its last model.
        let states = models[at].states();
        let mut end = at;
        while end < models.len()
            && end - at < MODELS_PER_GROUP
            && models[end].states() == states
            && usable(models[end])
        {
            end += 1;
        }
        if end == at {
            out[at] = None;
            at += 1;
            continue;
        }
        let mut group = [models[end - 1]; MODELS_PER_GROUP];
        group[..end - at].copy_from_slice(&models[at..end]);
        let scores = match states {
            1 => group_scores::<1, FMA>(&group, probe, scratch),
            2 => group_scores::<2, FMA>(&group, probe, scratch),
            3 => group_scores::<3, FMA>(&group, probe, scratch),
            4 => group_scores::<4, FMA>(&group, probe, scratch),
            5 => group_scores::<5, FMA>(&group, probe, scratch),
            6 => group_scores::<6, FMA>(&group, probe, scratch),
            7 => group_scores::<7, FMA>(&group, probe, scratch),
            8 => group_scores::<8, FMA>(&group, probe, scratch),
            _ => [None; MODELS_PER_GROUP],
        };
        out[at..end].copy_from_slice(&scores[..end - at]);
        at = end;
    }
}

#[inline(always)]
fn fmadd<const FMA: bool, T: MulAdd>(a: T, b: T, c: T) -> T {
    if FMA { a.fused(b, c) } else { a.unfused(b, c) }
}

/// `a * b + c`, fused (only where the CPU has FMA) or not.
trait MulAdd: Copy {
    fn fused(self, b: Self, c: Self) -> Self;
    fn unfused(self, b: Self, c: Self) -> Self;
}

impl MulAdd for f32 {
    #[inline(always)]
    fn fused(self, b: f32, c: f32) -> f32 {
        self.mul_add(b, c)
    }
    #[inline(always)]
    fn unfused(self, b: f32, c: f32) -> f32 {
        self * b + c
    }
}

impl MulAdd for f64 {
    #[inline(always)]
    fn fused(self, b: f64, c: f64) -> f64 {
        self.mul_add(b, c)
    }
    #[inline(always)]
    fn unfused(self, b: f64, c: f64) -> f64 {
        self * b + c
    }
}

/// Normalised scores of a group of models with `K` states each.
#[inline(always)]
fn group_scores<const K: usize, const FMA: bool>(
    group: &[&CompactModel; MODELS_PER_GROUP],
    probe: &Probe,
    scratch: &mut Scratch,
) -> [Option<f64>; MODELS_PER_GROUP] {
    let padded = probe.padded;
    for (lane, model) in group.iter().enumerate() {
        emissions::<K, FMA>(model, probe, scratch);
        for k in 0..K {
            let row = &scratch.model_emissions[k * padded..(k + 1) * padded];
            for (t, &value) in row.iter().enumerate() {
                scratch.log_emissions[(t * K + k) * MODELS_PER_GROUP + lane] = value;
            }
        }
    }
    forward::<K, FMA>(group, probe, scratch);
    let mut scores = [None; MODELS_PER_GROUP];
    for (g, score) in scores.iter_mut().enumerate() {
        let ratios = &mut scratch.ratios[..probe.frames];
        let by_frame = scratch.conditionals.chunks_exact(MODELS_PER_GROUP);
        for (r, c) in ratios.iter_mut().zip(by_frame) {
            *r = c[g];
        }
        for (r, u) in ratios.iter_mut().zip(&probe.background) {
            *r -= u;
        }
        let middle = (probe.frames - 1) / 2;
        let (_, median, _) = ratios.select_nth_unstable_by(middle, f64::total_cmp);
        if median.is_finite() {
            *score = Some((*median - group[g].reference()) / group[g].dims() as f64);
        }
    }
    scores
}

/// Emission log densities `c_k − Σ_d (s_kd x_dt − s_kd m_kd)²` with `s_kd = √h_kd`, i.e.
/// `c_k − Σ_d h_kd (x_dt − m_kd)²`, of one model (`scratch.model_emissions[k · padded + t]`):
/// two fused operations per channel, state and frame.
#[inline(always)]
fn emissions<const K: usize, const FMA: bool>(
    model: &CompactModel,
    probe: &Probe,
    scratch: &mut Scratch,
) {
    let (dims, padded) = (probe.dims, probe.padded);
    let (means, halves) = (model.means(), model.half_precisions());
    let scales = &mut scratch.scales[..K * dims];
    let scaled_means = &mut scratch.scaled_means[..K * dims];
    for ((s, sm), (&h, &m)) in scales
        .iter_mut()
        .zip(scaled_means.iter_mut())
        .zip(halves.iter().zip(means))
    {
        *s = h.sqrt();
        *sm = *s * m;
    }
    let constants = model.constants_thawed(&probe.frozen);
    let out = &mut scratch.model_emissions;
    let blocks = probe.data.chunks_exact(dims * FRAMES_PER_BLOCK);
    for (base, block) in (0..padded).step_by(FRAMES_PER_BLOCK).zip(blocks) {
        let mut acc = [[0.0f32; FRAMES_PER_BLOCK]; K];
        for (k, row) in acc.iter_mut().enumerate() {
            *row = [constants[k]; FRAMES_PER_BLOCK];
        }
        for (d, x) in block.chunks_exact(FRAMES_PER_BLOCK).enumerate() {
            for (k, row) in acc.iter_mut().enumerate() {
                let (s, minus_sm) = (scales[k * dims + d], -scaled_means[k * dims + d]);
                for (a, &x) in row.iter_mut().zip(x) {
                    let z = fmadd::<FMA, _>(x, s, minus_sm);
                    *a = fmadd::<FMA, _>(-z, z, *a);
                }
            }
        }
        for (k, row) in acc.iter().enumerate() {
            out[k * padded + base..k * padded + base + FRAMES_PER_BLOCK].copy_from_slice(row);
        }
    }
}

/// The forward recursions of a group of models, one per lane, in the log domain as the exact path
/// runs them: per frame, `u_j = ln p_j + e_jt` for the predicted `p`, the conditional
/// `c_t = ln Σ_j exp u_j`, and the state weights `exp(u_j − max u)` for the next prediction.
/// Weights are kept at `exp(EXP_FLOOR)` or more and predictions at [`TINY`] or more, so the
/// recursion never branches; that only matters for a frame fitting a state over 690 nats better
/// than every state the model could be in, a frame that fits the model terribly either way.
#[inline(always)]
fn forward<const K: usize, const FMA: bool>(
    group: &[&CompactModel; MODELS_PER_GROUP],
    probe: &Probe,
    scratch: &mut Scratch,
) {
    const L: usize = MODELS_PER_GROUP;
    let mut a = [[[0.0f64; L]; K]; K];
    let mut weights = [[0.0f64; L]; K];
    for (l, model) in group.iter().enumerate() {
        let transitions = model.transitions();
        for i in 0..K {
            for j in 0..K {
                a[i][j][l] = f64::from(transitions[i * K + j]);
            }
            weights[i][l] = f64::from(model.start()[i]).max(TINY);
        }
    }
    // Frame 0 predicts from the start probabilities: as weights whose total is 1.
    let mut ln_total = [0.0f64; L];
    let mut predicted = [[0.0f64; L]; K];
    predicted.copy_from_slice(&weights);
    for t in 0..probe.frames {
        let e = &scratch.log_emissions[t * K * L..(t + 1) * K * L];
        if t > 0 {
            for (j, row) in predicted.iter_mut().enumerate() {
                *row = [0.0; L];
                for (i, from) in weights.iter().enumerate() {
                    for l in 0..L {
                        row[l] = fmadd::<FMA, _>(from[l], a[i][j][l], row[l]);
                    }
                }
            }
        }
        let mut u = [[0.0f64; L]; K];
        let mut best = [f64::NEG_INFINITY; L];
        for j in 0..K {
            for l in 0..L {
                let v = ln_normal::<FMA>(predicted[j][l].max(TINY)) - ln_total[l]
                    + f64::from(e[j * L + l]);
                u[j][l] = v;
                best[l] = best[l].max(v);
            }
        }
        let mut total = [0.0f64; L];
        for j in 0..K {
            for l in 0..L {
                let w = exp_nonpositive::<FMA>((u[j][l] - best[l]).max(EXP_FLOOR));
                weights[j][l] = w;
                total[l] += w;
            }
        }
        let conditionals = &mut scratch.conditionals[t * L..(t + 1) * L];
        for l in 0..L {
            ln_total[l] = ln_normal::<FMA>(total[l]);
            conditionals[l] = best[l] + ln_total[l];
        }
    }
}

/// `exp(x)` for `-708 <= x <= 0` (about 2e-8 relative error; 0 below). Branch-free and free of
/// float-integer conversions, so it vectorises.
#[inline(always)]
fn exp_nonpositive<const FMA: bool>(x: f64) -> f64 {
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    /// 1.5 · 2^52: adding it rounds to an integer held in the low mantissa bits.
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    let clamped = x.max(-708.0);
    let shifted = fmadd::<FMA, _>(clamped, std::f64::consts::LOG2_E, SHIFTER);
    let n = shifted - SHIFTER;
    let r = fmadd::<FMA, _>(-n, LN2_LO, fmadd::<FMA, _>(-n, LN2_HI, clamped));
    let mut p = 1.0 / 5040.0;
    p = fmadd::<FMA, _>(p, r, 1.0 / 720.0);
    p = fmadd::<FMA, _>(p, r, 1.0 / 120.0);
    p = fmadd::<FMA, _>(p, r, 1.0 / 24.0);
    p = fmadd::<FMA, _>(p, r, 1.0 / 6.0);
    p = fmadd::<FMA, _>(p, r, 0.5);
    p = fmadd::<FMA, _>(p, r, 1.0);
    p = fmadd::<FMA, _>(p, r, 1.0);
    // The low bits of `shifted` hold n (two's complement); n + 1023 is the biased exponent.
    let biased = shifted.to_bits().wrapping_add(1023) & 0x7ff;
    let scale = f64::from_bits(biased << 52);
    if x < -708.0 { 0.0 } else { p * scale }
}

/// `ln(x)` for a positive normal `x` (about 1e-9 relative error). Branch-free and free of
/// float-integer conversions, so it vectorises.
#[inline(always)]
fn ln_normal<const FMA: bool>(x: f64) -> f64 {
    const SQRT_2: f64 = std::f64::consts::SQRT_2;
    /// 2^52: an integer `i < 2^52` in its low mantissa bits reads as `2^52 + i`.
    const TWO_52: f64 = 4_503_599_627_370_496.0;
    let bits = x.to_bits();
    let biased = f64::from_bits(TWO_52.to_bits() | (bits >> 52)) - TWO_52;
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    let high = m > SQRT_2;
    let m = if high { m * 0.5 } else { m };
    let exponent = biased - 1023.0 + if high { 1.0 } else { 0.0 };
    let u = (m - 1.0) / (m + 1.0);
    let u2 = u * u;
    let mut p = 1.0 / 11.0;
    p = fmadd::<FMA, _>(p, u2, 1.0 / 9.0);
    p = fmadd::<FMA, _>(p, u2, 1.0 / 7.0);
    p = fmadd::<FMA, _>(p, u2, 1.0 / 5.0);
    p = fmadd::<FMA, _>(p, u2, 1.0 / 3.0);
    p = fmadd::<FMA, _>(p, u2, 1.0);
    fmadd::<FMA, _>(exponent, std::f64::consts::LN_2, 2.0 * u * p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_and_ln_match_the_standard_library() {
        for i in 0..=7000 {
            let x = -700.0 * f64::from(i) / 7000.0;
            let (fast, exact) = (exp_nonpositive::<false>(x), x.exp());
            assert!(
                (fast - exact).abs() <= 5e-8 * exact,
                "exp({x}): {fast} vs {exact}"
            );
        }
        assert_eq!(exp_nonpositive::<false>(-800.0), 0.0);
        for i in 0..=4000 {
            let x = 1e-200 * 1.6f64.powi(i % 1000) * (1.0 + f64::from(i) / 4000.0);
            let (fast, exact) = (ln_normal::<false>(x), x.ln());
            assert!(
                (fast - exact).abs() <= 1e-8 * exact.abs().max(1.0),
                "ln({x}): {fast} vs {exact}"
            );
        }
    }
}
