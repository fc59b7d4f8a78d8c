//! Screening: every compact model in a gallery scores the probe in `f32`, streamed in chunks over
//! the CPU threads with one scratch buffer per chunk, and the best few are kept for exact scoring.
//!
//! Per model: emission log densities in `f32` for 16 frames at a time with all states'
//! accumulators in registers (the bulk of the work), then the forward recursion in `f64` with the
//! emissions kept in the log domain (as the exact path does, so a state hundreds of nats behind
//! in one frame still counts) using inlined polynomial `exp` and `ln`, then the median. The kernels are compiled for AVX-512 and AVX2 + FMA and chosen
//! at run time, with a portable fallback.

use super::compact::{CompactModel, MAX_COMPACT_STATES};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Frames handled together by the emission kernel.
const LANES: usize = 16;

/// Models screened per parallel task.
const CHUNK: usize = 128;

/// Predicted state probabilities below this count as zero.
const TINY: f64 = 1e-300;

/// Exponents below this give zero.
const EXP_FLOOR: f64 = -700.0;

/// A probe walk's raw features for screening: channel-major `f32`, frames padded to [`LANES`].
#[derive(Debug, Clone)]
pub struct Probe {
    frames: usize,
    padded: usize,
    dims: usize,
    data: Vec<f32>,
}

impl Probe {
    /// From raw features (rows = frames, columns = channels of the models' layout).
    pub fn new(raw: &DMatrix<f64>) -> Probe {
        let (frames, dims) = raw.shape();
        let padded = frames.div_ceil(LANES) * LANES;
        let mut data = vec![0.0f32; dims * padded];
        for d in 0..dims {
            for t in 0..frames {
                data[d * padded + t] = raw[(t, d)] as f32;
            }
        }
        Probe {
            frames,
            padded,
            dims,
            data,
        }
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
    /// Approximate normalised score (the exact one differs by about 1e-4 or less).
    pub score: f64,
}

/// Working memory of one screening task.
struct Scratch {
    /// `e_kt`, states × padded frames.
    log_emissions: Vec<f32>,
    /// Per-frame conditional log-likelihoods.
    conditionals: Vec<f64>,
}

impl Scratch {
    fn new(padded: usize) -> Scratch {
        Scratch {
            log_emissions: vec![0.0; MAX_COMPACT_STATES * padded],
            conditionals: vec![0.0; padded],
        }
    }
}

/// Approximate normalised scores of `probe` under every model (`None` where a model's layout has
/// other channels or the probe is impossible under it: score those exactly).
pub fn screen_scores(models: &[&CompactModel], probe: &Probe) -> Vec<Option<f64>> {
    let mut out = vec![None; models.len()];
    out.par_chunks_mut(CHUNK)
        .zip(models.par_chunks(CHUNK))
        .for_each(|(scores, chunk)| {
            let mut scratch = Scratch::new(probe.padded);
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
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F, checked just above.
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
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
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
    for (model, slot) in models.iter().zip(out.iter_mut()) {
        *slot = if model.dims() != probe.dims || probe.frames == 0 {
            None
        } else {
            let median = match model.states() {
                1 => model_median::<1, FMA>(model, probe, scratch),
                2 => model_median::<2, FMA>(model, probe, scratch),
                3 => model_median::<3, FMA>(model, probe, scratch),
                4 => model_median::<4, FMA>(model, probe, scratch),
                5 => model_median::<5, FMA>(model, probe, scratch),
                6 => model_median::<6, FMA>(model, probe, scratch),
                7 => model_median::<7, FMA>(model, probe, scratch),
                8 => model_median::<8, FMA>(model, probe, scratch),
                _ => None,
            };
            median.map(|m| (m - model.reference()) / model.dims() as f64)
        };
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

/// The median per-frame conditional log-likelihood of the probe under one model.
#[inline(always)]
fn model_median<const K: usize, const FMA: bool>(
    model: &CompactModel,
    probe: &Probe,
    scratch: &mut Scratch,
) -> Option<f64> {
    emissions::<K, FMA>(model, probe, scratch);
    if !forward::<K, FMA>(model, probe, scratch) {
        return None;
    }
    let conditionals = &mut scratch.conditionals[..probe.frames];
    let middle = (probe.frames - 1) / 2;
    let (_, median, _) = conditionals.select_nth_unstable_by(middle, f64::total_cmp);
    median.is_finite().then_some(*median)
}

/// Emission log densities `c_k − Σ_d h_kd (x_dt − m_kd)²`.
#[inline(always)]
fn emissions<const K: usize, const FMA: bool>(
    model: &CompactModel,
    probe: &Probe,
    scratch: &mut Scratch,
) {
    let (dims, padded) = (probe.dims, probe.padded);
    let (means, halves, constants) = (model.means(), model.half_precisions(), model.constants());
    for base in (0..padded).step_by(LANES) {
        let mut acc = [[0.0f32; LANES]; K];
        for (k, row) in acc.iter_mut().enumerate() {
            *row = [constants[k]; LANES];
        }
        for d in 0..dims {
            let x = &probe.data[d * padded + base..d * padded + base + LANES];
            for (k, row) in acc.iter_mut().enumerate() {
                let (m, minus_h) = (means[k * dims + d], -halves[k * dims + d]);
                for (a, &x) in row.iter_mut().zip(x) {
                    let diff = x - m;
                    *a = fmadd::<FMA, _>(minus_h * diff, diff, *a);
                }
            }
        }
        for (k, row) in acc.iter().enumerate() {
            scratch.log_emissions[k * padded + base..k * padded + base + LANES]
                .copy_from_slice(row);
        }
    }
}

/// The forward recursion in the log domain, as the exact path runs it: per frame,
/// `u_j = ln p_j + e_jt` for the predicted `p`, the conditional `c_t = ln Σ_j exp u_j` and the
/// state log-probabilities `u_j − c_t`. The prediction reuses the frame's exponentials and falls
/// back to a log-sum over predecessors when it underflows, so a state hundreds of nats behind
/// keeps its weight. False when the probe is impossible under the model.
#[inline(always)]
fn forward<const K: usize, const FMA: bool>(
    model: &CompactModel,
    probe: &Probe,
    scratch: &mut Scratch,
) -> bool {
    let padded = probe.padded;
    let (start, transitions) = (model.start(), model.transitions());
    let mut a = [[0.0f64; K]; K];
    for (i, row) in a.iter_mut().enumerate() {
        for (slot, &p) in row.iter_mut().zip(&transitions[i * K..(i + 1) * K]) {
            *slot = f64::from(p);
        }
    }
    // Previous frame: state log-probabilities, exp(u_i − best) and ln Σ_i exp(u_i − best).
    let mut log_alpha = [0.0f64; K];
    let mut scaled = [0.0f64; K];
    let mut ln_total = 0.0f64;
    for t in 0..probe.frames {
        let mut u = [0.0f64; K];
        for (j, slot) in u.iter_mut().enumerate() {
            let log_predicted = if t == 0 {
                let p = f64::from(start[j]);
                if p > 0.0 { p.ln() } else { f64::NEG_INFINITY }
            } else {
                let mut p = 0.0;
                for i in 0..K {
                    p = fmadd::<FMA, _>(scaled[i], a[i][j], p);
                }
                if p > TINY {
                    ln_normal::<FMA>(p) - ln_total
                } else {
                    log_sum_predecessors::<K, FMA>(&log_alpha, &a, j)
                }
            };
            *slot = log_predicted + f64::from(scratch.log_emissions[j * padded + t]);
        }
        let best = u.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !best.is_finite() {
            return false;
        }
        let mut total = 0.0;
        for (w, &u) in scaled.iter_mut().zip(&u) {
            *w = exp_nonpositive::<FMA>(u - best);
            total += *w;
        }
        ln_total = ln_normal::<FMA>(total);
        let conditional = best + ln_total;
        for (la, &u) in log_alpha.iter_mut().zip(&u) {
            *la = u - conditional;
        }
        scratch.conditionals[t] = conditional;
    }
    true
}

/// `ln Σ_i exp(log_alpha_i) a_ij`, exactly in the log domain (when the scaled sum underflows).
#[inline(always)]
fn log_sum_predecessors<const K: usize, const FMA: bool>(
    log_alpha: &[f64; K],
    a: &[[f64; K]; K],
    j: usize,
) -> f64 {
    let mut best = f64::NEG_INFINITY;
    for i in 0..K {
        if a[i][j] > 0.0 {
            best = best.max(log_alpha[i]);
        }
    }
    if !best.is_finite() {
        return f64::NEG_INFINITY;
    }
    let mut sum = 0.0;
    for i in 0..K {
        if a[i][j] > 0.0 {
            sum += exp_nonpositive::<FMA>(log_alpha[i] - best) * a[i][j];
        }
    }
    if sum > TINY {
        best + ln_normal::<FMA>(sum)
    } else {
        f64::NEG_INFINITY
    }
}

/// `exp(x)` for `x <= 0` (about 2e-8 relative error; 0 below [`EXP_FLOOR`]).
#[inline(always)]
fn exp_nonpositive<const FMA: bool>(x: f64) -> f64 {
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    let clamped = x.max(EXP_FLOOR);
    let n = (clamped * std::f64::consts::LOG2_E).round();
    let r = fmadd::<FMA, _>(-n, LN2_LO, fmadd::<FMA, _>(-n, LN2_HI, clamped));
    let mut p = 1.0 / 5040.0;
    p = fmadd::<FMA, _>(p, r, 1.0 / 720.0);
    p = fmadd::<FMA, _>(p, r, 1.0 / 120.0);
    p = fmadd::<FMA, _>(p, r, 1.0 / 24.0);
    p = fmadd::<FMA, _>(p, r, 1.0 / 6.0);
    p = fmadd::<FMA, _>(p, r, 0.5);
    p = fmadd::<FMA, _>(p, r, 1.0);
    p = fmadd::<FMA, _>(p, r, 1.0);
    let scale = f64::from_bits(((n as i64 + 1023) as u64) << 52);
    if x < EXP_FLOOR { 0.0 } else { p * scale }
}

/// `ln(x)` for a positive normal `x` (about 1e-9 relative error).
#[inline(always)]
fn ln_normal<const FMA: bool>(x: f64) -> f64 {
    const SQRT_2: f64 = std::f64::consts::SQRT_2;
    let bits = x.to_bits();
    let mut exponent = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    if m > SQRT_2 {
        m *= 0.5;
        exponent += 1;
    }
    let u = (m - 1.0) / (m + 1.0);
    let u2 = u * u;
    let mut p = 1.0 / 11.0;
    p = fmadd::<FMA, _>(p, u2, 1.0 / 9.0);
    p = fmadd::<FMA, _>(p, u2, 1.0 / 7.0);
    p = fmadd::<FMA, _>(p, u2, 1.0 / 5.0);
    p = fmadd::<FMA, _>(p, u2, 1.0 / 3.0);
    p = fmadd::<FMA, _>(p, u2, 1.0);
    fmadd::<FMA, _>(exponent as f64, std::f64::consts::LN_2, 2.0 * u * p)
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
