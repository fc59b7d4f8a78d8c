//! Safe log-sum-exp and log-add-exp: structural zeros (-inf) never produce `-inf - -inf = NaN`.

/// `ln(sum(exp(v)))`. Returns `-inf` for an empty slice or when every entry is `-inf`, `+inf` if
/// any entry is `+inf`, and NaN only if an entry is NaN.
pub fn logsumexp(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max.is_infinite() {
        return max;
    }
    if values.iter().any(|v| v.is_nan()) {
        return f64::NAN;
    }
    let sum: f64 = values.iter().map(|&v| (v - max).exp()).sum();
    max + sum.ln()
}

/// `ln(exp(a) + exp(b))`, exact at the extremes (`-inf` is the identity).
pub fn logaddexp(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        return f64::NAN;
    }
    let (hi, lo) = if a >= b { (a, b) } else { (b, a) };
    if hi.is_infinite() {
        return hi;
    }
    hi + (lo - hi).exp().ln_1p()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_minus_infinity_gives_minus_infinity() {
        assert_eq!(logsumexp(&[f64::NEG_INFINITY; 3]), f64::NEG_INFINITY);
        assert_eq!(logsumexp(&[]), f64::NEG_INFINITY);
        assert_eq!(
            logaddexp(f64::NEG_INFINITY, f64::NEG_INFINITY),
            f64::NEG_INFINITY
        );
    }

    #[test]
    fn one_minus_infinity_is_ignored() {
        let v = logsumexp(&[f64::NEG_INFINITY, 0.0]);
        assert_eq!(v, 0.0);
        assert_eq!(logaddexp(-3.0, f64::NEG_INFINITY), -3.0);
        assert_eq!(logaddexp(f64::NEG_INFINITY, -3.0), -3.0);
    }

    #[test]
    fn plus_infinity_dominates() {
        assert_eq!(logsumexp(&[1.0, f64::INFINITY]), f64::INFINITY);
        assert_eq!(logaddexp(f64::INFINITY, 2.0), f64::INFINITY);
        assert!(logsumexp(&[1.0, f64::NAN]).is_nan());
    }

    #[test]
    fn large_values_do_not_overflow() {
        let v = logsumexp(&[1000.0, 1000.0]);
        assert!((v - (1000.0 + 2f64.ln())).abs() < 1e-12);
        let v = logsumexp(&[-1e6, -1e6 - 1.0]);
        assert!((v - (-1e6 + (1.0 + (-1f64).exp()).ln())).abs() < 1e-9);
        let v = logaddexp(-1e300, 5.0);
        assert_eq!(v, 5.0);
    }
}
