//! Joint-limit violations: against the ASF limits and against the subject's own real range.

use crate::mocap::{AngleUnit, MotionLayout, Segment, Skeleton};
use serde::{Deserialize, Serialize};

/// Violations of one kind of limit.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Violations {
    /// Share of (frame, dof) samples outside the limits.
    pub share: f64,
    /// Largest excess beyond a limit, in degrees.
    pub max_excess_deg: f64,
}

/// Both kinds of joint-limit violations of a walk.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LimitMetrics {
    /// Against the ASF `limits`.
    pub asf: Violations,
    /// Against the real walks' 0.5th–99.5th percentile range.
    pub real_range: Violations,
}

/// `(channel index, min_deg, max_deg)` of every bone rotation dof that has ASF limits.
pub fn asf_limits(skeleton: &Skeleton, layout: &MotionLayout) -> Vec<(usize, f64, f64)> {
    let to_deg = |v: f64| match skeleton.units.angle {
        AngleUnit::Degrees => v,
        AngleUnit::Radians => v.to_degrees(),
    };
    let mut limits = Vec::new();
    for (index, bone) in skeleton.bones.iter().enumerate() {
        for (dof, (lo, hi)) in bone.dofs.iter().zip(&bone.limits) {
            if !dof.is_rotation() {
                continue;
            }
            if let Some(channel) = layout.channel(Segment::Bone(index), *dof) {
                limits.push((channel, to_deg(*lo), to_deg(*hi)));
            }
        }
    }
    limits
}

/// Counts samples of `frames` outside `limits` (`(channel, min, max)` in degrees).
pub fn violations(frames: &[Vec<f64>], limits: &[(usize, f64, f64)]) -> Violations {
    let mut outside = 0usize;
    let mut total = 0usize;
    let mut worst: f64 = 0.0;
    for frame in frames {
        for &(channel, lo, hi) in limits {
            let Some(&value) = frame.get(channel) else {
                continue;
            };
            total += 1;
            let excess = (lo - value).max(value - hi);
            if excess > 1e-9 {
                outside += 1;
                worst = worst.max(excess);
            }
        }
    }
    Violations {
        share: if total > 0 {
            outside as f64 / total as f64
        } else {
            0.0
        },
        max_excess_deg: worst,
    }
}

/// The `q` quantile (0..1) of `values` by linear interpolation; `NaN` when empty.
pub fn quantile(values: &[f64], q: f64) -> f64 {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted.sort_by(f64::total_cmp);
    let position = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let low = position.floor() as usize;
    let high = position.ceil() as usize;
    sorted[low] + (sorted[high] - sorted[low]) * (position - low as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_samples_outside_and_the_largest_excess() {
        let frames = vec![
            vec![0.0, 5.0],
            vec![12.0, 5.0],
            vec![-3.0, 5.0],
            vec![1.0, 5.0],
        ];
        let v = violations(&frames, &[(0, -1.0, 10.0), (1, 0.0, 10.0)]);
        assert_eq!(v.share, 2.0 / 8.0);
        assert_eq!(v.max_excess_deg, 2.0);
    }

    #[test]
    fn quantile_interpolates() {
        assert_eq!(quantile(&[3.0, 1.0, 2.0], 0.5), 2.0);
        assert_eq!(quantile(&[0.0, 10.0], 0.25), 2.5);
    }
}
