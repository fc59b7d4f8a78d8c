//! Verification rates from genuine and impostor scores (higher = more alike): FMR, FNMR, EER, DET.

use serde::{Deserialize, Serialize};

/// Error rates at one threshold: a comparison matches when its score is at least the threshold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OperatingPoint {
    /// The threshold.
    pub threshold: f64,
    /// Share of impostor scores at or above the threshold.
    pub fmr: f64,
    /// Share of genuine scores below the threshold.
    pub fnmr: f64,
}

/// Genuine and impostor scores with the rates derived from them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// Count of genuine comparisons.
    pub genuine: usize,
    /// Count of impostor comparisons.
    pub impostor: usize,
    /// Equal error rate (interpolated where FMR and FNMR cross).
    pub eer: f64,
    /// FNMR at the lowest threshold whose FMR is at most 1%.
    pub fnmr_at_fmr_1pct: f64,
    /// The DET curve: one point per distinct score, thresholds ascending.
    pub curve: Vec<OperatingPoint>,
}

/// FMR and FNMR at `threshold`.
pub fn operating_point(genuine: &[f64], impostor: &[f64], threshold: f64) -> OperatingPoint {
    let share = |count: usize, total: usize| {
        if total == 0 {
            0.0
        } else {
            count as f64 / total as f64
        }
    };
    OperatingPoint {
        threshold,
        fmr: share(
            impostor.iter().filter(|&&s| s >= threshold).count(),
            impostor.len(),
        ),
        fnmr: share(
            genuine.iter().filter(|&&s| s < threshold).count(),
            genuine.len(),
        ),
    }
}

impl Verification {
    /// Computes the rates; non-finite scores are kept (−∞ never matches).
    pub fn from_scores(genuine: &[f64], impostor: &[f64]) -> Verification {
        let mut thresholds: Vec<f64> = genuine.iter().chain(impostor).copied().collect();
        thresholds.push(f64::INFINITY);
        thresholds.sort_by(f64::total_cmp);
        thresholds.dedup();
        let curve: Vec<OperatingPoint> = thresholds
            .iter()
            .map(|&t| operating_point(genuine, impostor, t))
            .collect();
        let fnmr_at_fmr_1pct = curve.iter().find(|p| p.fmr <= 0.01).map_or(1.0, |p| p.fnmr);
        Verification {
            genuine: genuine.len(),
            impostor: impostor.len(),
            eer: equal_error_rate(&curve),
            fnmr_at_fmr_1pct,
            curve,
        }
    }
}

/// Where FNMR (rising with the threshold) meets FMR (falling), linearly interpolated.
fn equal_error_rate(curve: &[OperatingPoint]) -> f64 {
    let Some(cross) = curve.iter().position(|p| p.fnmr >= p.fmr) else {
        return curve.last().map_or(0.0, |p| (p.fmr + p.fnmr) / 2.0);
    };
    let here = curve[cross];
    if cross == 0 || here.fnmr == here.fmr {
        return (here.fmr + here.fnmr) / 2.0;
    }
    let before = curve[cross - 1];
    let gap_before = before.fmr - before.fnmr;
    let gap_here = here.fnmr - here.fmr;
    let a = gap_before / (gap_before + gap_here);
    before.fmr + a * (here.fmr - before.fmr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eer_of_one_overlapping_pair() {
        // At t = 0.75: impostor 0.75 accepted (FMR 1/3), genuine 0.7 rejected (FNMR 1/3).
        let v = Verification::from_scores(&[0.9, 0.8, 0.7], &[0.1, 0.2, 0.75]);
        assert!((v.eer - 1.0 / 3.0).abs() < 1e-12, "{}", v.eer);
        assert_eq!((v.genuine, v.impostor), (3, 3));
    }

    #[test]
    fn separable_scores_have_zero_eer_and_fnmr() {
        let v = Verification::from_scores(&[5.0, 6.0, 7.0], &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(v.eer, 0.0);
        assert_eq!(v.fnmr_at_fmr_1pct, 0.0);
    }

    #[test]
    fn interpolated_crossing() {
        // Thresholds 1,2,3,4,inf; genuine [2, 4], impostor [1, 3]:
        // t=2: FMR 1/2, FNMR 0; t=3: FMR 1/2, FNMR 1/2 → EER 1/2.
        let v = Verification::from_scores(&[2.0, 4.0], &[1.0, 3.0]);
        assert!((v.eer - 0.5).abs() < 1e-12, "{}", v.eer);
        // FMR <= 1% only above 3: t = 4, FNMR = 1/2.
        assert!((v.fnmr_at_fmr_1pct - 0.5).abs() < 1e-12);
    }

    #[test]
    fn operating_point_counts() {
        let p = operating_point(&[1.0, 2.0, 3.0, 4.0], &[0.0, 2.5], 2.5);
        assert_eq!(p.fmr, 0.5);
        assert_eq!(p.fnmr, 0.5);
    }
}
