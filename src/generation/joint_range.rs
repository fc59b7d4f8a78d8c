//! The range each generated joint angle is kept in, and a smooth saturating clamp into it.
//!
//! The range of a channel is the subject's training range (0.5th–99.5th percentile). Pulling it in
//! by a margin, or widening the clamp's knee, compresses the extremes every cycle reaches, and the
//! feet skate more (07 skated in 0.21 of its contact frames with a 2% margin and a 4° knee, 0.13
//! with neither, against 0.20 in its real walks).
//! ASF limits count only on bones that turn about one axis ([`single_dof_limits`]). Where the
//! subject's training walks stay inside such a limit most of the time (beyond it in less
//! than [`LIMIT_RESPECTED_SHARE`] of their frames), the subject respects the limit and the range
//! stops at the limit too. A limit that the walks sit beyond most of the time (a CMU calibration
//! habit) is not clamped, which would flatten the channel; instead the channel is offset towards the
//! limit by the least amount (at most [`MAX_OFFSET_DEG`]) that makes the mean cycle spend no more of
//! its time beyond the limit than 90% of the training walks' share (the mean cycle lacks their walk-to-walk
//! spread, so it would otherwise sit beyond the limit more often).
//! Values are brought into the range by [`soft_clamp`], which is the identity in the interior and
//! saturates smoothly (C²) near the ends, so clamping adds no jerk spike.

use super::metrics::asf_limits;
use super::style::GaitStyle;
use crate::mocap::{MotionLayout, Segment, Skeleton};

/// Width of the saturating knee as a share of the range (at most [`KNEE_MAX_DEG`]).
const KNEE_SHARE: f64 = 0.15;
/// A limit the mean cycle crosses in less than this share of its phases is enforced.
const LIMIT_RESPECTED_SHARE: f64 = 0.35;
/// Largest offset of a channel towards a habitually exceeded limit (degrees).
const MAX_OFFSET_DEG: f64 = 4.0;
/// The mean cycle may spend this share of the training walks' time beyond a habitual limit (a
/// margin, since the walks it is judged against are not the training walks).
const TARGET_SHARE: f64 = 0.9;
/// Phases at which the mean cycle is sampled.
const CYCLE_SAMPLES: usize = 100;
/// Largest knee width (degrees).
const KNEE_MAX_DEG: f64 = 1.0;

/// `x` brought into `[lo, hi]`: unchanged inside `[lo + knee, hi − knee]`, then a `tanh` knee that
/// approaches the end (reaching it only in rounding). Value, slope and curvature are continuous.
pub fn soft_clamp(x: f64, lo: f64, hi: f64, knee: f64) -> f64 {
    let half = (hi - lo) / 2.0;
    if !(half > 1e-9 && knee > 1e-9) {
        return x.clamp(hi.min(lo), hi.max(lo));
    }
    let knee = knee.min(half);
    let (inner_lo, inner_hi) = (lo + knee, hi - knee);
    if x > inner_hi {
        inner_hi + knee * ((x - inner_hi) / knee).tanh()
    } else if x < inner_lo {
        inner_lo - knee * ((inner_lo - x) / knee).tanh()
    } else {
        x
    }
}

/// The ASF limits of the bones that turn about one axis only (knees, elbows, wrists, …). A limit
/// on one Euler angle of a ball joint (hip, shoulder) is no limit on where the limb points: the
/// three angles trade off against each other, so clamping one of them, or shifting it towards its
/// limit, turns a real pose into one the subject never holds (39's left hand then swung sideways
/// two to three times as far as in any real walk).
fn single_dof_limits(skeleton: &Skeleton, layout: &MotionLayout) -> Vec<(usize, f64, f64)> {
    let hinges: Vec<usize> = skeleton
        .bones
        .iter()
        .enumerate()
        .filter_map(|(index, bone)| {
            let mut rotations = bone.dofs.iter().filter(|d| d.is_rotation());
            match (rotations.next(), rotations.next()) {
                (Some(&dof), None) => layout.channel(Segment::Bone(index), dof),
                _ => None,
            }
        })
        .collect();
    let mut limits = asf_limits(skeleton, layout);
    limits.retain(|(channel, _, _)| hinges.contains(channel));
    limits
}

/// Allowed range of every joint-angle channel of a canonical frame.
#[derive(Debug, Clone, PartialEq)]
pub struct JointRanges {
    /// `(canonical channel, lo, hi, knee)` in degrees.
    ranges: Vec<(usize, f64, f64, f64)>,
    /// `(canonical channel, offset)` added to the generated cycle before clamping (degrees).
    offsets: Vec<(usize, f64)>,
}

impl JointRanges {
    /// Ranges for the channels `indices[c]` (canonical layout) of feature channel `c` of
    /// `style`, tightened by the skeleton's ASF limits as described in the module docs.
    pub fn new(
        skeleton: &Skeleton,
        layout: &MotionLayout,
        indices: &[usize],
        style: &GaitStyle,
    ) -> JointRanges {
        let limits = single_dof_limits(skeleton, layout);
        let cycle: Vec<Vec<f64>> = (0..CYCLE_SAMPLES)
            .map(|i| style.cycle.eval(i as f64 / CYCLE_SAMPLES as f64))
            .collect();
        let beyond = |c: usize, outside: &dyn Fn(f64) -> bool| {
            cycle.iter().filter(|v| outside(v[c])).count() as f64 / CYCLE_SAMPLES as f64
        };
        // The training share beyond each limit, or the mean cycle's for models without it.
        let share = |c: usize, upper: bool, limit: f64| match style.limit_shares.get(c) {
            Some(&(below, above)) => {
                if upper {
                    above
                } else {
                    below
                }
            }
            None if upper => beyond(c, &|v| v > limit),
            None => beyond(c, &|v| v < limit),
        };
        let mut offsets = Vec::new();
        let ranges = indices
            .iter()
            .zip(&style.angle_range)
            .enumerate()
            .filter(|(_, (_, (lo, hi)))| lo.is_finite() && hi.is_finite())
            .map(|(c, (&channel, &(lo, hi)))| {
                let (mut lo, mut hi) = (lo.min(hi), lo.max(hi));
                if let Some(&(_, a, b)) = limits.iter().find(|l| l.0 == channel) {
                    let (below, above) = (share(c, false, a), share(c, true, b));
                    if a > lo && a < hi && below < LIMIT_RESPECTED_SHARE {
                        lo = a;
                    }
                    if b < hi && b > lo && above < LIMIT_RESPECTED_SHARE {
                        hi = b;
                    }
                    let mut values: Vec<f64> = cycle.iter().map(|v| v[c]).collect();
                    values.sort_by(f64::total_cmp);
                    let at = |q: f64| quantile_sorted(&values, q);
                    let offset = if (LIMIT_RESPECTED_SHARE..1.0).contains(&above) {
                        -(at(1.0 - TARGET_SHARE * above) - b).clamp(0.0, MAX_OFFSET_DEG)
                    } else if (LIMIT_RESPECTED_SHARE..1.0).contains(&below) {
                        (a - at(TARGET_SHARE * below)).clamp(0.0, MAX_OFFSET_DEG)
                    } else {
                        0.0
                    };
                    if offset != 0.0 {
                        offsets.push((channel, offset));
                        lo += offset.min(0.0);
                        hi += offset.max(0.0);
                    }
                }
                let knee = (KNEE_SHARE * (hi - lo)).min(KNEE_MAX_DEG);
                (channel, lo, hi, knee)
            })
            .collect();
        JointRanges { ranges, offsets }
    }

    /// The offset added to canonical `channel` of the generated cycle (0 for most channels).
    pub fn offset(&self, channel: usize) -> f64 {
        self.offsets
            .iter()
            .find(|o| o.0 == channel)
            .map_or(0.0, |o| o.1)
    }

    /// The range `(lo, hi)` of a canonical channel, if it has one.
    pub fn range(&self, channel: usize) -> Option<(f64, f64)> {
        self.ranges
            .iter()
            .find(|r| r.0 == channel)
            .map(|r| (r.1, r.2))
    }

    /// `value` of canonical `channel` softly clamped into its range (unchanged without one).
    pub fn clamp(&self, channel: usize, value: f64) -> f64 {
        match self.ranges.iter().find(|r| r.0 == channel) {
            Some(&(_, lo, hi, knee)) => soft_clamp(value, lo, hi, knee),
            None => value,
        }
    }

    /// Softly clamps every ranged channel of a canonical frame.
    pub fn apply(&self, frame: &mut [f64]) {
        for &(channel, lo, hi, knee) in &self.ranges {
            if let Some(v) = frame.get_mut(channel) {
                *v = soft_clamp(*v, lo, hi, knee);
            }
        }
    }
}

fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = (q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_hinge_joints_keep_their_asf_limits() {
        let text = std::fs::read_to_string("data/cmu/subjects/39/39.asf").unwrap();
        let skeleton = crate::mocap::parse_asf_str(&text).unwrap();
        let layout = MotionLayout::for_skeleton(&skeleton);
        let channel = |bone: &str, dof| {
            layout.channel(Segment::Bone(skeleton.bone_index(bone).unwrap()), dof)
        };
        let kept: Vec<usize> = single_dof_limits(&skeleton, &layout)
            .iter()
            .map(|l| l.0)
            .collect();
        use crate::mocap::Dof;
        for (bone, dof) in [("ltibia", Dof::Rx), ("rradius", Dof::Rx)] {
            assert!(kept.contains(&channel(bone, dof).unwrap()), "{bone}");
        }
        for (bone, dof) in [("lhumerus", Dof::Rz), ("rfemur", Dof::Rx)] {
            assert!(!kept.contains(&channel(bone, dof).unwrap()), "{bone}");
        }
        assert!(asf_limits(&skeleton, &layout).len() > kept.len());
    }

    #[test]
    fn soft_clamp_is_the_identity_inside_and_saturates_smoothly() {
        assert_eq!(soft_clamp(5.0, 0.0, 10.0, 2.0), 5.0);
        assert_eq!(soft_clamp(8.0, 0.0, 10.0, 2.0), 8.0);
        let far = soft_clamp(100.0, 0.0, 10.0, 2.0);
        assert!(far <= 10.0 && far > 9.99, "{far}");
        assert!(soft_clamp(-100.0, 0.0, 10.0, 2.0) >= 0.0);
        // Monotone, and the slope is continuous at the knee.
        let f = |x: f64| soft_clamp(x, 0.0, 10.0, 2.0);
        let h = 1e-5;
        let slope = |x: f64| (f(x + h) - f(x - h)) / (2.0 * h);
        assert!((slope(8.0 + 1e-3) - 1.0).abs() < 1e-3);
        let xs: Vec<f64> = (0..400).map(|i| -20.0 + 0.1 * i as f64).collect();
        assert!(xs.windows(2).all(|w| f(w[1]) >= f(w[0])));
    }
}
