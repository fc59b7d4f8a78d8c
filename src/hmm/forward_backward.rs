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
        let m = col.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let m = if m.is_finite() { m } else { 0.0 };
        shifts.push(m);
        for j in 0..s {
            b[(j, t)] = (col[j] - m).exp();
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
            let v = prior * (col[j] - m).exp();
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

fn scaled(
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
