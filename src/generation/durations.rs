//! Explicit state durations (semi-Markov): a discretised log-normal per state, fitted on the
//! complete state runs of Viterbi-aligned training walks.

use super::style_bounds::MAX_STATE_FRAMES;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Duration distribution of one state, in frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DurationModel {
    /// Mean of ln(frames).
    pub log_mean: f64,
    /// Standard deviation of ln(frames).
    pub log_sd: f64,
    /// Shortest observed run.
    pub min_frames: usize,
    /// Longest observed run.
    pub max_frames: usize,
    /// Runs it was fitted on (0 when it came from the transition matrix instead).
    pub runs: usize,
}

impl DurationModel {
    /// Fits on observed run lengths; `None` when there are none.
    pub fn fit(runs: &[usize]) -> Option<DurationModel> {
        if runs.is_empty() {
            return None;
        }
        let logs: Vec<f64> = runs.iter().map(|&r| (r.max(1) as f64).ln()).collect();
        let n = logs.len() as f64;
        let mean = logs.iter().sum::<f64>() / n;
        let var = if logs.len() > 1 {
            logs.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        Some(DurationModel {
            log_mean: mean,
            log_sd: var.sqrt().min(0.5),
            min_frames: runs.iter().copied().min().unwrap_or(1),
            max_frames: runs.iter().copied().max().unwrap_or(1),
            runs: runs.len(),
        })
    }

    /// The geometric duration implied by a self-transition probability, `1 / (1 - a_ii)` frames.
    pub fn from_self_transition(a_ii: f64) -> DurationModel {
        let frames = (1.0 / (1.0 - a_ii.clamp(0.0, 0.999))).round().max(1.0) as usize;
        DurationModel {
            log_mean: (frames as f64).ln(),
            log_sd: 0.0,
            min_frames: frames,
            max_frames: frames,
            runs: 0,
        }
    }

    /// The median duration, in frames (at most [`MAX_STATE_FRAMES`]).
    pub fn median_frames(&self) -> usize {
        self.log_mean
            .exp()
            .round()
            .clamp(2.0, MAX_STATE_FRAMES as f64) as usize
    }

    /// Draws a duration within the observed runs (`min_frames` to `max_frames`, at least 2 and at
    /// most `cap` frames): for whole cycles, whose observed range is the subject's own tempo range.
    pub fn sample_observed<R: Rng + ?Sized>(&self, rng: &mut R, cap: usize) -> usize {
        let z: f64 = StandardNormal.sample(rng);
        let frames = (self.log_mean + self.log_sd * z).exp();
        let cap = cap.max(2) as f64;
        let low = (self.min_frames as f64).clamp(2.0, cap);
        let high = (self.max_frames as f64).clamp(low, cap);
        if frames.is_nan() {
            return low.round() as usize;
        }
        frames.clamp(low, high).round() as usize
    }

    /// Draws a duration, kept within 0.8x the shortest and 1.2x the longest observed run, and
    /// never longer than [`MAX_STATE_FRAMES`] whatever the model says.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> usize {
        let z: f64 = StandardNormal.sample(rng);
        let frames = (self.log_mean + self.log_sd * z).exp();
        let cap = MAX_STATE_FRAMES as f64;
        let low = (0.8 * self.min_frames as f64).clamp(2.0, cap);
        let high = (1.2 * self.max_frames as f64).clamp(low, cap);
        if frames.is_nan() {
            return low.round() as usize;
        }
        frames.clamp(low, high).round() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn fits_and_samples_within_range() {
        let model = DurationModel::fit(&[28, 30, 32, 30]).unwrap();
        assert_eq!(model.median_frames(), 30);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for _ in 0..100 {
            let d = model.sample(&mut rng);
            assert!((22..=39).contains(&d));
        }
        assert_eq!(
            DurationModel::from_self_transition(0.97).median_frames(),
            33
        );
    }

    #[test]
    fn observed_samples_never_leave_the_observed_range() {
        let model = DurationModel::fit(&[100, 110, 130]).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let draws: Vec<usize> = (0..500)
            .map(|_| model.sample_observed(&mut rng, 10_000))
            .collect();
        assert!(draws.iter().all(|d| (100..=130).contains(d)), "{draws:?}");
        assert!(draws.iter().any(|&d| d != draws[0]));
        assert_eq!(model.sample_observed(&mut rng, 50), 50);
    }

    #[test]
    fn samples_stay_bounded_whatever_the_numbers() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for (log_mean, max_frames) in [
            (700.0, usize::MAX),
            (f64::NAN, 1_000_000_000_000_000),
            (-700.0, 0),
            (f64::INFINITY, 5),
        ] {
            let model = DurationModel {
                log_mean,
                log_sd: 0.3,
                min_frames: 0,
                max_frames,
                runs: 3,
            };
            let d = model.sample(&mut rng);
            assert!((2..=MAX_STATE_FRAMES).contains(&d), "{d}");
        }
    }
}
