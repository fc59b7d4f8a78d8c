//! Proportions with honest uncertainty: Wilson intervals and the exact McNemar test.

use serde::{Deserialize, Serialize};

/// `successes` out of `trials`, with its Wilson 95% interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Proportion {
    /// Count of successes.
    pub successes: usize,
    /// Count of trials.
    pub trials: usize,
    /// `successes / trials` (0 when there are no trials).
    pub rate: f64,
    /// Lower end of the Wilson 95% interval.
    pub low: f64,
    /// Upper end of the Wilson 95% interval.
    pub high: f64,
}

/// Two-sided 95% normal quantile.
const Z_95: f64 = 1.959_963_984_540_054;

impl Proportion {
    /// The proportion and its Wilson score interval at 95%.
    pub fn new(successes: usize, trials: usize) -> Proportion {
        if trials == 0 {
            return Proportion {
                successes,
                trials,
                rate: 0.0,
                low: 0.0,
                high: 1.0,
            };
        }
        let n = trials as f64;
        let p = successes as f64 / n;
        let z2 = Z_95 * Z_95;
        let denominator = 1.0 + z2 / n;
        let centre = (p + z2 / (2.0 * n)) / denominator;
        let half = Z_95 / denominator * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
        Proportion {
            successes,
            trials,
            rate: p,
            low: (centre - half).max(0.0),
            high: (centre + half).min(1.0),
        }
    }
}

/// The exact (binomial) two-sided McNemar test of two classifiers on the same probes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct McNemar {
    /// Probes the first got right and the second wrong.
    pub only_first_right: usize,
    /// Probes the second got right and the first wrong.
    pub only_second_right: usize,
    /// Two-sided exact p-value.
    pub p_value: f64,
}

impl McNemar {
    /// Compares per-probe correctness of two classifiers (same length, same probe order).
    pub fn test(first: &[bool], second: &[bool]) -> McNemar {
        let b = first
            .iter()
            .zip(second)
            .filter(|(a, b)| **a && !**b)
            .count();
        let c = first
            .iter()
            .zip(second)
            .filter(|(a, b)| !**a && **b)
            .count();
        McNemar {
            only_first_right: b,
            only_second_right: c,
            p_value: exact_two_sided(b, c),
        }
    }
}

/// `min(1, 2 P(X <= min(b, c)))` for `X ~ Binomial(b + c, 1/2)`.
fn exact_two_sided(b: usize, c: usize) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    let k = b.min(c);
    let ln_half_n = n as f64 * 0.5f64.ln();
    let mut ln_choose = 0.0;
    let mut tail = 0.0;
    for i in 0..=k {
        if i > 0 {
            ln_choose += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        tail += (ln_choose + ln_half_n).exp();
    }
    (2.0 * tail).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_hand_computation() {
        // 10 of 16: p = 0.625; centre = (0.625 + 3.8415/32) / (1 + 3.8415/16) = 0.60096...
        let p = Proportion::new(10, 16);
        assert!((p.rate - 0.625).abs() < 1e-12);
        assert!((p.low - 0.386_4).abs() < 1e-3, "{}", p.low);
        assert!((p.high - 0.815_2).abs() < 1e-3, "{}", p.high);
        let all = Proportion::new(16, 16);
        assert_eq!(all.high, 1.0);
        assert!((all.low - 0.806_4).abs() < 1e-3, "{}", all.low);
    }

    #[test]
    fn mcnemar_exact_values() {
        // b = 3, c = 0: p = 2 * 0.5^3 = 0.25 (the paper's 10/16 vs 13/16 at best).
        assert!((exact_two_sided(3, 0) - 0.25).abs() < 1e-12);
        // b = 1, c = 5: 2 * (1 + 6) / 64 = 0.21875.
        assert!((exact_two_sided(1, 5) - 0.218_75).abs() < 1e-12);
        assert_eq!(exact_two_sided(0, 0), 1.0);
        assert_eq!(exact_two_sided(4, 4), 1.0);
        let test = McNemar::test(&[true, true, false, true], &[false, true, true, false]);
        assert_eq!((test.only_first_right, test.only_second_right), (2, 1));
        assert!((test.p_value - 1.0).abs() < 1e-12);
    }
}
