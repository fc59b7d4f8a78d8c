//! Smoothness of joint angles (mean squared jerk) and the seam where a looping clip wraps.

use serde::{Deserialize, Serialize};

/// Jerk of the joint-angle channels.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JerkMetrics {
    /// Mean over frames and channels of the squared third derivative, in (deg/s³)².
    pub mean_squared_deg2_s6: f64,
    /// 99th percentile over frames of the per-frame jerk norm divided by its median: spikes at
    /// state boundaries show up here.
    pub spike_ratio: f64,
}

/// Pose and velocity jump where a looping clip wraps from its last frame to its first.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SeamMetrics {
    /// `|x₀ − x_{N−1}|` over the median real frame-to-frame change (1 = an ordinary frame step).
    pub pose_jump_ratio: f64,
    /// `|(x₁ − x₀) − (x_{N−1} − x_{N−2})|` over the median real frame-to-frame change.
    pub velocity_jump_ratio: f64,
    /// Root height difference across the wrap (m).
    pub root_height_jump_m: f64,
    /// Change of heading over one loop (degrees).
    pub heading_change_deg: f64,
}

/// Mean squared jerk of `channels` of `frames` (degrees) at `frame_rate_hz`.
pub fn jerk(frames: &[Vec<f64>], channels: &[usize], frame_rate_hz: f64) -> JerkMetrics {
    if frames.len() < 4 || channels.is_empty() {
        return JerkMetrics::default();
    }
    let scale = frame_rate_hz.powi(3);
    let mut sum = 0.0;
    let mut count = 0usize;
    let mut norms = Vec::with_capacity(frames.len());
    for w in frames.windows(4) {
        let mut frame_sum = 0.0;
        for &c in channels {
            let j = (w[3][c] - 3.0 * w[2][c] + 3.0 * w[1][c] - w[0][c]) * scale;
            frame_sum += j * j;
            count += 1;
        }
        sum += frame_sum;
        norms.push(frame_sum.sqrt());
    }
    let median = super::limits::quantile(&norms, 0.5);
    let p99 = super::limits::quantile(&norms, 0.99);
    JerkMetrics {
        mean_squared_deg2_s6: sum / count as f64,
        spike_ratio: if median > 0.0 { p99 / median } else { 0.0 },
    }
}

/// Median over frames of the Euclidean frame-to-frame change of `channels` (degrees).
pub fn median_step(frames: &[Vec<f64>], channels: &[usize]) -> Vec<f64> {
    frames
        .windows(2)
        .map(|w| distance(&w[0], &w[1], channels))
        .collect()
}

fn distance(a: &[f64], b: &[f64], channels: &[usize]) -> f64 {
    channels
        .iter()
        .map(|&c| (a[c] - b[c]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The seam of a looping clip; `median_real_step_deg` normalises the jumps.
pub fn seam(
    frames: &[Vec<f64>],
    channels: &[usize],
    median_real_step_deg: f64,
    root_heights_m: (f64, f64),
    heading_change_deg: f64,
) -> SeamMetrics {
    let n = frames.len();
    if n < 3 || median_real_step_deg <= 0.0 {
        return SeamMetrics::default();
    }
    let pose = distance(&frames[0], &frames[n - 1], channels);
    let velocity = channels
        .iter()
        .map(|&c| {
            let after = frames[1][c] - frames[0][c];
            let wrap = frames[0][c] - frames[n - 1][c];
            let before = frames[n - 1][c] - frames[n - 2][c];
            // The larger of the two velocity changes around the wrap.
            let a = wrap - before;
            let b = after - wrap;
            if a.abs() > b.abs() { a * a } else { b * b }
        })
        .sum::<f64>()
        .sqrt();
    SeamMetrics {
        pose_jump_ratio: pose / median_real_step_deg,
        velocity_jump_ratio: velocity / median_real_step_deg,
        root_height_jump_m: (root_heights_m.0 - root_heights_m.1).abs(),
        heading_change_deg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_motion_has_its_known_jerk() {
        // x(t) = t³ (t in seconds) has jerk 6 everywhere.
        let fps = 10.0;
        let frames: Vec<Vec<f64>> = (0..20).map(|i| vec![(i as f64 / fps).powi(3)]).collect();
        let j = jerk(&frames, &[0], fps);
        assert!((j.mean_squared_deg2_s6 - 36.0).abs() < 1e-6);
    }

    #[test]
    fn a_seam_of_known_size() {
        // A ramp 0, 1, ..., 9 wrapping back to 0: the pose jumps by 9 steps of 1.
        let frames: Vec<Vec<f64>> = (0..10).map(|i| vec![i as f64]).collect();
        let s = seam(&frames, &[0], 1.0, (1.0, 1.0), 0.0);
        assert_eq!(s.pose_jump_ratio, 9.0);
        assert_eq!(s.velocity_jump_ratio, 10.0);
        // A sampled sine over whole periods wraps like any other frame step.
        let n = 50;
        let sine: Vec<Vec<f64>> = (0..n)
            .map(|i| vec![(std::f64::consts::TAU * i as f64 / n as f64).sin()])
            .collect();
        let step = super::super::limits::quantile(&median_step(&sine, &[0]), 0.5);
        let s = seam(&sine, &[0], step, (1.0, 1.0), 0.0);
        // The wrap falls where the sine is steepest: about sqrt(2) times its median step.
        assert!(s.pose_jump_ratio < 1.5, "{}", s.pose_jump_ratio);
        assert!(s.velocity_jump_ratio < 0.1, "{}", s.velocity_jump_ratio);
    }
}
