//! Forward-backward on per-frame shifted emissions (`b~ = exp(log b - max_j log b)`), with a pure
//! log-space path used as fall-back (and as the test oracle).

use nalgebra::{DMatrix, DVector};

use super::logsumexp::logsumexp;

/// State posteriors of one sequence.
#[derive(Debug, Clone)]
pub(crate) struct Posteriors {
    /// `ln p(x | model)`.
    pub log_likelihood: f64,
    /// S x T, column t sums to 1.
    pub gamma: DMatrix<f64>,
    /// Expected transition counts, S x S.
    pub xi_sum: DMatrix<f64>,
}

/// Shifted emissions and the shifts: `logb = ln(b~) + shift`.
fn shifted(logb: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let (s, t_len) = logb.shape();
    let mut b = DMatrix::zeros(s, t_len);
    let mut shifts = Vec::with_capacity(t_len);
    for t in 0..t_len {
        let col = logb.column(t);
        let m = frame_shift(col.as_slice());
        shifts.push(m);
        for j in 0..s {
            b[(j, t)] = exp_shifted(col[j] - m);
        }
    }
    (b, shifts)
}

/// Total log-likelihood by the scaled forward pass; falls back to the log-space pass on underflow.
pub(crate) fn forward_loglik(
    logb: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> f64 {
    let r = match logb.nrows() {
        1 => forward_fixed::<1>(logb, startprob, transmat),
        2 => forward_fixed::<2>(logb, startprob, transmat),
        3 => forward_fixed::<3>(logb, startprob, transmat),
        4 => forward_fixed::<4>(logb, startprob, transmat),
        5 => forward_fixed::<5>(logb, startprob, transmat),
        6 => forward_fixed::<6>(logb, startprob, transmat),
        8 => forward_fixed::<8>(logb, startprob, transmat),
        _ => return forward_dyn(logb, startprob, transmat),
    };
    r.unwrap_or_else(|| log_forward(logb, startprob, transmat))
}

/// The scaled forward pass for a fixed number of states, arranged like [`scaled_fixed`] (exact
/// power-of-two scales, one logarithm per sequence, pairwise sums); `None` where it underflows.
#[inline(always)]
fn forward_fixed<const S: usize>(
    logb: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> Option<f64> {
    let lb = logb.as_slice();
    let a = fixed_transmat::<S>(transmat);
    let mut alpha = [0.0f64; S];
    alpha.copy_from_slice(startprob.as_slice());
    // Every frame's maximum must be finite (else the log-space pass); exps before the recursion.
    for col in lb.chunks_exact(S) {
        if !col
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
            .is_finite()
        {
            return None;
        }
    }
    let (b, shifts) = shifted_fixed::<S>(lb)?;
    let mut e_sum: i64 = 0;
    for (t, bt) in b.chunks_exact(S).enumerate() {
        let bt: &[f64; S] = bt.try_into().ok()?;
        let v = if t == 0 {
            mul::<S>(&alpha, bt)
        } else {
            mul::<S>(&propagate::<S>(&alpha, &a), bt)
        };
        let (is, e) = pow2_scale(tree_sum::<S>(&v))?;
        for j in 0..S {
            alpha[j] = v[j] * is;
        }
        e_sum += e;
    }
    if shifts.is_empty() {
        return Some(0.0);
    }
    Some(
        shifts.iter().sum::<f64>()
            + e_sum as f64 * std::f64::consts::LN_2
            + tree_sum::<S>(&alpha).ln(),
    )
}

/// The scaled forward pass for any number of states (reference for [`forward_fixed`]).
fn forward_dyn(logb: &DMatrix<f64>, startprob: &DVector<f64>, transmat: &DMatrix<f64>) -> f64 {
    let (s, t_len) = logb.shape();
    if t_len == 0 {
        return 0.0;
    }
    let a = transmat.as_slice();
    let lb = logb.as_slice();
    let mut alpha = vec![0.0; s];
    let mut next = vec![0.0; s];
    let mut ll = 0.0;
    for t in 0..t_len {
        let col = &lb[t * s..(t + 1) * s];
        let m = col.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !m.is_finite() {
            return log_forward(logb, startprob, transmat);
        }
        let mut c = 0.0;
        for j in 0..s {
            let prior = if t == 0 {
                startprob[j]
            } else {
                let aj = &a[j * s..(j + 1) * s];
                alpha.iter().zip(aj).map(|(x, y)| x * y).sum()
            };
            let v = prior * exp_shifted(col[j] - m);
            next[j] = v;
            c += v;
        }
        if !(c > 0.0 && c.is_finite()) {
            return log_forward(logb, startprob, transmat);
        }
        let inv = 1.0 / c;
        for j in 0..s {
            alpha[j] = next[j] * inv;
        }
        ll += c.ln() + m;
    }
    ll
}

/// Pure log-space forward algorithm: `ln p(x | model)` with logsumexp at every step.
pub(crate) fn log_forward(
    logb: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> f64 {
    let la = log_alpha(logb, startprob, transmat);
    let t_len = logb.ncols();
    if t_len == 0 {
        return 0.0;
    }
    logsumexp(la.column(t_len - 1).as_slice())
}

fn log_alpha(
    logb: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> DMatrix<f64> {
    let (s, t_len) = logb.shape();
    let log_a = transmat.map(f64::ln);
    let mut la = DMatrix::from_element(s, t_len, f64::NEG_INFINITY);
    let mut terms = vec![0.0; s];
    for t in 0..t_len {
        for j in 0..s {
            la[(j, t)] = if t == 0 {
                startprob[j].ln() + logb[(j, 0)]
            } else {
                for i in 0..s {
                    terms[i] = la[(i, t - 1)] + log_a[(i, j)];
                }
                logsumexp(&terms) + logb[(j, t)]
            };
        }
    }
    la
}

/// Posteriors in pure log space (slow, robust to any underflow).
pub(crate) fn forward_backward_log(
    logb: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> Option<Posteriors> {
    let (s, t_len) = logb.shape();
    if t_len == 0 {
        return None;
    }
    let log_a = transmat.map(f64::ln);
    let la = log_alpha(logb, startprob, transmat);
    let ll = logsumexp(la.column(t_len - 1).as_slice());
    if !ll.is_finite() {
        return None;
    }
    let mut lb = DMatrix::zeros(s, t_len);
    let mut terms = vec![0.0; s];
    for t in (0..t_len.saturating_sub(1)).rev() {
        for i in 0..s {
            for j in 0..s {
                terms[j] = log_a[(i, j)] + logb[(j, t + 1)] + lb[(j, t + 1)];
            }
            lb[(i, t)] = logsumexp(&terms);
        }
    }
    let mut gamma = DMatrix::zeros(s, t_len);
    for t in 0..t_len {
        let mut sum = 0.0;
        for j in 0..s {
            let g = (la[(j, t)] + lb[(j, t)] - ll).exp();
            gamma[(j, t)] = g;
            sum += g;
        }
        if sum > 0.0 {
            for j in 0..s {
                gamma[(j, t)] /= sum;
            }
        }
    }
    let mut xi_sum = DMatrix::zeros(s, s);
    for t in 0..t_len.saturating_sub(1) {
        for i in 0..s {
            for j in 0..s {
                let v = la[(i, t)] + log_a[(i, j)] + logb[(j, t + 1)] + lb[(j, t + 1)] - ll;
                if v > f64::NEG_INFINITY {
                    xi_sum[(i, j)] += v.exp();
                }
            }
        }
    }
    Some(Posteriors {
        log_likelihood: ll,
        gamma,
        xi_sum,
    })
}

/// Scaled forward-backward; uses the log-space path if the scaled one underflows. `None` when the
/// sequence has probability zero.
pub(crate) fn forward_backward(
    logb: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> Option<Posteriors> {
    scaled(logb, startprob, transmat).or_else(|| forward_backward_log(logb, startprob, transmat))
}

/// `exp(x)` for a shifted log density (`x <= 0`): exactly 0 below -746, where `exp` underflows to 0
/// anyway (skips the slow underflow path of libm; bit-identical results).
#[inline(always)]
pub(crate) fn exp_shifted(x: f64) -> f64 {
    if x < -746.0 { 0.0 } else { x.exp() }
}

/// Max of a frame's log densities, 0 when it is not finite (the shift of `shifted`).
#[inline(always)]
fn frame_shift(col: &[f64]) -> f64 {
    let m = col.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m.is_finite() { m } else { 0.0 }
}

/// `a[i][j]` = `transmat[(i, j)]`.
#[inline(always)]
fn fixed_transmat<const S: usize>(transmat: &DMatrix<f64>) -> [[f64; S]; S] {
    let mut a = [[0.0f64; S]; S];
    for i in 0..S {
        for j in 0..S {
            a[i][j] = transmat[(i, j)];
        }
    }
    a
}

/// Pairwise sum `((v0 + v1) + (v2 + v3)) + ...` (a short dependency chain; fixed order).
#[inline(always)]
fn tree_sum<const S: usize>(v: &[f64; S]) -> f64 {
    // The small cases spelled out (S is a constant: the match folds away); the loop below gives
    // the same association for them.
    match S {
        0 => return 0.0,
        1 => return v[0],
        2 => return v[0] + v[1],
        3 => return (v[0] + v[1]) + v[2],
        4 => return (v[0] + v[1]) + (v[2] + v[3]),
        _ => {}
    }
    let mut w = *v;
    let mut n = S;
    while n > 1 {
        let half = n / 2;
        for i in 0..half {
            w[i] = w[2 * i] + w[2 * i + 1];
        }
        if n % 2 == 1 {
            w[half] = w[n - 1];
        }
        n = half + n % 2;
    }
    if S == 0 { 0.0 } else { w[0] }
}

/// Element-wise product.
#[inline(always)]
fn mul<const S: usize>(x: &[f64; S], y: &[f64; S]) -> [f64; S] {
    let mut out = [0.0f64; S];
    for j in 0..S {
        out[j] = x[j] * y[j];
    }
    out
}

/// `prior_j = sum_i alpha_i a_ij` (pairwise over i).
#[inline(always)]
fn propagate<const S: usize>(alpha: &[f64; S], a: &[[f64; S]; S]) -> [f64; S] {
    let mut prior = [0.0f64; S];
    for j in 0..S {
        let mut terms = [0.0f64; S];
        for i in 0..S {
            terms[i] = alpha[i] * a[i][j];
        }
        prior[j] = tree_sum::<S>(&terms);
    }
    prior
}

/// For a positive normal finite `c = f 2^E` (f in [1, 2)): `(2^-E, E)`. Scaling by `2^-E` is exact.
/// `None` for zero, subnormal, infinite or NaN `c` (the caller falls back to the log-space pass).
#[inline(always)]
fn pow2_scale(c: f64) -> Option<(f64, i64)> {
    if !(c >= f64::MIN_POSITIVE && c.is_finite()) {
        return None;
    }
    let biased = ((c.to_bits() >> 52) & 0x7ff) as i64;
    if biased > 2045 {
        return None;
    }
    Some((
        f64::from_bits(((2046 - biased) as u64) << 52),
        biased - 1023,
    ))
}

/// Shifted emissions `exp(log b - m_t)` (frame-major) and shifts `m_t` of `S`-state log densities,
/// `None` if any is NaN. `exp(0) = 1` exactly, so the maximum's exp is skipped.
#[inline(always)]
fn shifted_fixed<const S: usize>(lb: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
    let t_len = lb.len() / S;
    let mut b = vec![0.0f64; S * t_len];
    let mut shifts = vec![0.0f64; t_len];
    for ((col, bt), sh) in lb
        .chunks_exact(S)
        .zip(b.chunks_exact_mut(S))
        .zip(&mut shifts)
    {
        if col.iter().any(|v| v.is_nan()) {
            return None;
        }
        let m = frame_shift(col);
        for j in 0..S {
            let x = col[j] - m;
            bt[j] = if x == 0.0 { 1.0 } else { exp_shifted(x) };
        }
        *sh = m;
    }
    Some((b, shifts))
}

/// The scaled forward-backward for a fixed number of states `S` (the production path for up to 8
/// states). Mathematically the same as [`scaled_dyn`], arranged for a short dependency chain per
/// frame:
/// - the per-frame scale is the power of two `2^E_t` with `c_t = f 2^E_t`, `f` in [1, 2), instead of
///   `c_t` itself: scaling is exact (no division, no rounding) and `ln p(x) = sum_t m_t +
///   (sum_t E_t) ln 2 + ln K` with `K = sum_i alpha_T(i)` needs one logarithm per sequence;
///   `alpha` sums to [1, 2) in every frame, the same range as normalised probabilities;
/// - the backward pass divides by the same scales, so `alpha_t . beta_t = K` for every t and the
///   expected transitions are divided by `K` once;
/// - the sums over states are pairwise (reassociation only);
/// - `beta` is kept for two frames and `gamma` is written over `alpha`.
#[inline(always)]
fn scaled_fixed<const S: usize>(
    logb: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> Option<Posteriors> {
    let t_len = logb.ncols();
    let lb = logb.as_slice();
    let a = fixed_transmat::<S>(transmat);
    let mut pi = [0.0f64; S];
    pi.copy_from_slice(startprob.as_slice());
    // The shifted emissions first (independent exps, off the recursion's critical path).
    let (b, shifts) = shifted_fixed::<S>(lb)?;
    // alpha (then gamma), frame-major, and the exact inverse scales 2^-E_t.
    let mut alpha = vec![0.0f64; S * t_len];
    let mut inv_scale = vec![0.0f64; t_len];
    let mut e_sum: i64 = 0;
    let mut prev = pi;
    for t in 0..t_len {
        let bt: &[f64; S] = b[t * S..(t + 1) * S].try_into().ok()?;
        let v = if t == 0 {
            mul::<S>(&pi, bt)
        } else {
            mul::<S>(&propagate::<S>(&prev, &a), bt)
        };
        let (is, e) = pow2_scale(tree_sum::<S>(&v))?;
        for j in 0..S {
            prev[j] = v[j] * is;
        }
        alpha[t * S..(t + 1) * S].copy_from_slice(&prev);
        inv_scale[t] = is;
        e_sum += e;
    }
    let k = tree_sum::<S>(&prev);
    let ll = shifts.iter().sum::<f64>() + e_sum as f64 * std::f64::consts::LN_2 + k.ln();
    // gamma_t = normalise(alpha_t * beta_t), written over alpha_t once beta_t is known.
    let normalise = |g: &mut [f64], beta: &[f64; S]| -> Option<()> {
        let mut sum = 0.0;
        for (gj, bj) in g.iter_mut().zip(beta) {
            *gj *= bj;
            sum += *gj;
        }
        if !(sum > 0.0 && sum.is_finite()) {
            return None;
        }
        let inv = 1.0 / sum;
        g.iter_mut().for_each(|gj| *gj *= inv);
        Some(())
    };
    let mut beta = [1.0f64; S];
    let mut xi = [[0.0f64; S]; S];
    for t in (0..t_len.saturating_sub(1)).rev() {
        let is = inv_scale[t + 1];
        let mut tmp = [0.0f64; S];
        for j in 0..S {
            tmp[j] = b[(t + 1) * S + j] * beta[j] * is;
        }
        normalise(&mut alpha[(t + 1) * S..(t + 2) * S], &beta)?;
        let mut next = [0.0f64; S];
        for i in 0..S {
            let ai = alpha[t * S + i];
            let mut terms = [0.0f64; S];
            for j in 0..S {
                let v = a[i][j] * tmp[j];
                terms[j] = v;
                xi[i][j] += ai * v;
            }
            next[i] = tree_sum::<S>(&terms);
        }
        beta = next;
    }
    normalise(&mut alpha[..S], &beta)?;
    let mut xi_sum = DMatrix::zeros(S, S);
    for i in 0..S {
        for j in 0..S {
            xi_sum[(i, j)] = xi[i][j] / k;
        }
    }
    Some(Posteriors {
        log_likelihood: ll,
        gamma: DMatrix::from_vec(S, t_len, alpha),
        xi_sum,
    })
}

fn scaled(
    logb: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> Option<Posteriors> {
    if logb.ncols() == 0 {
        return None;
    }
    match logb.nrows() {
        1 => scaled_fixed::<1>(logb, startprob, transmat),
        2 => scaled_fixed::<2>(logb, startprob, transmat),
        3 => scaled_fixed::<3>(logb, startprob, transmat),
        4 => scaled_fixed::<4>(logb, startprob, transmat),
        5 => scaled_fixed::<5>(logb, startprob, transmat),
        6 => scaled_fixed::<6>(logb, startprob, transmat),
        8 => scaled_fixed::<8>(logb, startprob, transmat),
        _ => scaled_dyn(logb, startprob, transmat),
    }
}

/// The scaled forward-backward for any number of states (reference for [`scaled_fixed`]).
fn scaled_dyn(
    logb: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> Option<Posteriors> {
    let (s, t_len) = logb.shape();
    if t_len == 0 || logb.iter().any(|v| v.is_nan()) {
        return None;
    }
    let (b, shifts) = shifted(logb);
    let b = b.as_slice();
    let a = transmat.as_slice();
    let at_m = transmat.transpose();
    let at = at_m.as_slice();
    let mut alpha = vec![0.0; s * t_len];
    let mut scale = vec![0.0; t_len];
    let mut ll = 0.0;
    for t in 0..t_len {
        let mut c = 0.0;
        for j in 0..s {
            let prior = if t == 0 {
                startprob[j]
            } else {
                let prev = &alpha[(t - 1) * s..t * s];
                prev.iter()
                    .zip(&a[j * s..(j + 1) * s])
                    .map(|(x, y)| x * y)
                    .sum()
            };
            let v = prior * b[t * s + j];
            alpha[t * s + j] = v;
            c += v;
        }
        if !(c > 0.0 && c.is_finite()) {
            return None;
        }
        let inv = 1.0 / c;
        alpha[t * s..(t + 1) * s].iter_mut().for_each(|v| *v *= inv);
        scale[t] = c;
        ll += c.ln() + shifts[t];
    }
    let mut beta = vec![1.0; s * t_len];
    let mut xi = vec![0.0; s * s];
    let mut tmp = vec![0.0; s];
    for t in (0..t_len.saturating_sub(1)).rev() {
        let inv = 1.0 / scale[t + 1];
        for j in 0..s {
            tmp[j] = b[(t + 1) * s + j] * beta[(t + 1) * s + j] * inv;
        }
        for i in 0..s {
            let row = &at[i * s..(i + 1) * s];
            let ai = alpha[t * s + i];
            let mut acc = 0.0;
            for j in 0..s {
                let v = row[j] * tmp[j];
                acc += v;
                xi[i * s + j] += ai * v;
            }
            beta[t * s + i] = acc;
        }
    }
    let mut gamma = DMatrix::from_vec(s, t_len, alpha);
    for (gc, bc) in gamma
        .as_mut_slice()
        .chunks_exact_mut(s)
        .zip(beta.chunks_exact(s))
    {
        let mut sum = 0.0;
        for (g, bv) in gc.iter_mut().zip(bc) {
            *g *= bv;
            sum += *g;
        }
        if !(sum > 0.0 && sum.is_finite()) {
            return None;
        }
        let inv = 1.0 / sum;
        gc.iter_mut().for_each(|g| *g *= inv);
    }
    // xi was accumulated row-major (i * s + j); nalgebra is column-major.
    let xi_sum = DMatrix::from_row_slice(s, s, &xi);
    Some(Posteriors {
        log_likelihood: ll,
        gamma,
        xi_sum,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Enumerate every state path of a tiny model.
    fn brute(logb: &DMatrix<f64>, pi: &DVector<f64>, a: &DMatrix<f64>) -> (f64, DMatrix<f64>) {
        let (s, t_len) = logb.shape();
        let n_paths = s.pow(t_len as u32);
        let mut total = f64::NEG_INFINITY;
        let mut weights = Vec::new();
        for code in 0..n_paths {
            let path: Vec<usize> = (0..t_len).map(|t| (code / s.pow(t as u32)) % s).collect();
            let mut lp = pi[path[0]].ln() + logb[(path[0], 0)];
            for t in 1..t_len {
                lp += a[(path[t - 1], path[t])].ln() + logb[(path[t], t)];
            }
            total = crate::hmm::logsumexp::logaddexp(total, lp);
            weights.push((path, lp));
        }
        let mut gamma = DMatrix::zeros(s, t_len);
        for (path, lp) in weights {
            for t in 0..t_len {
                gamma[(path[t], t)] += (lp - total).exp();
            }
        }
        (total, gamma)
    }

    fn tiny() -> (DMatrix<f64>, DVector<f64>, DMatrix<f64>) {
        let logb = DMatrix::from_fn(3, 5, |j, t| {
            -((j as f64 - t as f64 * 0.4).powi(2)) - 3.0 * j as f64
        });
        let pi = DVector::from_vec(vec![0.5, 0.3, 0.2]);
        let a = DMatrix::from_row_slice(3, 3, &[0.6, 0.3, 0.1, 0.0, 0.7, 0.3, 0.2, 0.0, 0.8]);
        (logb, pi, a)
    }

    #[test]
    fn forward_matches_brute_force() {
        let (logb, pi, a) = tiny();
        let (want, gamma) = brute(&logb, &pi, &a);
        assert!((forward_loglik(&logb, &pi, &a) - want).abs() < 1e-12);
        assert!((log_forward(&logb, &pi, &a) - want).abs() < 1e-12);
        let p = forward_backward(&logb, &pi, &a).unwrap();
        assert!((p.log_likelihood - want).abs() < 1e-12);
        assert!((p.gamma - gamma).amax() < 1e-12);
        let q = forward_backward_log(&logb, &pi, &a).unwrap();
        assert!((q.xi_sum - &p.xi_sum).amax() < 1e-12);
        // Expected transitions total T - 1.
        assert!((p.xi_sum.sum() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn posteriors_sum_to_one_and_survive_huge_offsets() {
        let (mut logb, pi, a) = tiny();
        logb.apply(|v| *v = *v * 1e3 - 1e6);
        let p = forward_backward(&logb, &pi, &a).unwrap();
        for t in 0..5 {
            assert!((p.gamma.column(t).sum() - 1.0).abs() < 1e-12);
        }
        assert!(p.log_likelihood.is_finite());
        assert!((p.log_likelihood - log_forward(&logb, &pi, &a)).abs() < 1e-6);
    }

    #[test]
    fn underflow_of_reachable_states_uses_the_log_path() {
        // State 0 is the only start; frame 0 strongly prefers state 1 by 2000 nats.
        let logb = DMatrix::from_row_slice(2, 2, &[-2000.0, -1.0, 0.0, 0.0]);
        let pi = DVector::from_vec(vec![1.0, 0.0]);
        let a = DMatrix::from_row_slice(2, 2, &[0.5, 0.5, 0.0, 1.0]);
        let ll = forward_loglik(&logb, &pi, &a);
        assert!((ll - log_forward(&logb, &pi, &a)).abs() < 1e-9);
        assert!(ll.is_finite());
        let p = forward_backward(&logb, &pi, &a).unwrap();
        assert!((p.gamma[(0, 0)] - 1.0).abs() < 1e-12);
    }
}
