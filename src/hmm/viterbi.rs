//! Viterbi decoding in log space (structural zeros are `-inf`; ties go to the lowest state index).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The most likely state path and its joint log probability `ln p(x, path | model)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Viterbi {
    /// Joint log probability of the observations and the path.
    pub log_likelihood: f64,
    /// One state per frame.
    pub states: Vec<usize>,
}

/// Viterbi over an S x T log-density matrix.
pub(crate) fn viterbi(
    logb: &DMatrix<f64>,
    startprob: &DVector<f64>,
    transmat: &DMatrix<f64>,
) -> Viterbi {
    let (s, t_len) = logb.shape();
    if t_len == 0 || s == 0 {
        return Viterbi {
            log_likelihood: 0.0,
            states: Vec::new(),
        };
    }
    let log_a = transmat.map(f64::ln);
    let mut delta: Vec<f64> = (0..s).map(|j| startprob[j].ln() + logb[(j, 0)]).collect();
    let mut next = vec![0.0; s];
    let mut back = vec![0usize; s * t_len];
    for t in 1..t_len {
        for j in 0..s {
            let col = log_a.column(j);
            let mut best = f64::NEG_INFINITY;
            let mut arg = 0;
            for i in 0..s {
                let v = delta[i] + col[i];
                if v > best {
                    best = v;
                    arg = i;
                }
            }
            next[j] = best + logb[(j, t)];
            back[t * s + j] = arg;
        }
        std::mem::swap(&mut delta, &mut next);
    }
    let mut last = 0;
    let mut best = f64::NEG_INFINITY;
    for (j, &v) in delta.iter().enumerate() {
        if v > best {
            best = v;
            last = j;
        }
    }
    let mut states = vec![0; t_len];
    states[t_len - 1] = last;
    for t in (1..t_len).rev() {
        states[t - 1] = back[t * s + states[t]];
    }
    Viterbi {
        log_likelihood: best,
        states,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force() {
        let logb = DMatrix::from_fn(3, 5, |j, t| ((j * 7 + t * 3) as f64).sin() * 2.0 - j as f64);
        let pi = DVector::from_vec(vec![0.2, 0.5, 0.3]);
        let a = DMatrix::from_row_slice(3, 3, &[0.5, 0.5, 0.0, 0.0, 0.6, 0.4, 0.3, 0.0, 0.7]);
        let v = viterbi(&logb, &pi, &a);
        let mut best = (f64::NEG_INFINITY, vec![]);
        for code in 0..3usize.pow(5) {
            let path: Vec<usize> = (0..5).map(|t| (code / 3usize.pow(t)) % 3).collect();
            let mut lp = pi[path[0]].ln() + logb[(path[0], 0)];
            for t in 1..5 {
                lp += a[(path[t - 1], path[t])].ln() + logb[(path[t], t)];
            }
            if lp > best.0 {
                best = (lp, path);
            }
        }
        assert!((v.log_likelihood - best.0).abs() < 1e-12);
        assert_eq!(v.states, best.1);
    }
}
