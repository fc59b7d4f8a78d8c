//! Gait phase: monotone cubic phase curves through state-boundary anchors, and periodic Fourier
//! series over phase fitted by least squares.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Phase at times `times` of a monotone piecewise-cubic curve through `(anchor_t, anchor_phase)`
/// (Fritsch–Carlson tangents, so the phase never runs backwards). Times outside the anchors are
/// extrapolated linearly with the end slopes.
pub fn monotone_phase(anchor_t: &[f64], anchor_phase: &[f64], times: &[f64]) -> Vec<f64> {
    let n = anchor_t.len().min(anchor_phase.len());
    if n < 2 {
        return vec![anchor_phase.first().copied().unwrap_or(0.0); times.len()];
    }
    let secant: Vec<f64> = (0..n - 1)
        .map(|i| (anchor_phase[i + 1] - anchor_phase[i]) / (anchor_t[i + 1] - anchor_t[i]))
        .collect();
    let tangent: Vec<f64> = (0..n)
        .map(|i| {
            if i == 0 {
                secant[0]
            } else if i == n - 1 {
                secant[n - 2]
            } else {
                let (a, b) = (secant[i - 1], secant[i]);
                if a * b <= 0.0 {
                    0.0
                } else {
                    2.0 * a * b / (a + b)
                }
            }
        })
        .collect();
    times
        .iter()
        .map(|&t| {
            if t <= anchor_t[0] {
                return anchor_phase[0] + tangent[0] * (t - anchor_t[0]);
            }
            if t >= anchor_t[n - 1] {
                return anchor_phase[n - 1] + tangent[n - 1] * (t - anchor_t[n - 1]);
            }
            let i = anchor_t
                .partition_point(|&a| a <= t)
                .saturating_sub(1)
                .min(n - 2);
            let h = anchor_t[i + 1] - anchor_t[i];
            let s = (t - anchor_t[i]) / h;
            let (s2, s3) = (s * s, s * s * s);
            (2.0 * s3 - 3.0 * s2 + 1.0) * anchor_phase[i]
                + (s3 - 2.0 * s2 + s) * h * tangent[i]
                + (-2.0 * s3 + 3.0 * s2) * anchor_phase[i + 1]
                + (s3 - s2) * h * tangent[i + 1]
        })
        .collect()
}

/// The Fourier basis `[1, cos 2πφ, sin 2πφ, …, cos 2πHφ, sin 2πHφ]`.
pub fn basis(phase: f64, harmonics: usize) -> Vec<f64> {
    let mut b = Vec::with_capacity(1 + 2 * harmonics);
    b.push(1.0);
    for h in 1..=harmonics {
        let angle = TAU * h as f64 * phase;
        b.push(angle.cos());
        b.push(angle.sin());
    }
    b
}

fn dot(coefficients: &[f64], basis: &[f64]) -> f64 {
    coefficients.iter().zip(basis).map(|(x, y)| x * y).sum()
}

/// Periodic functions of phase (period 1), one per channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FourierSeries {
    /// Harmonics per channel.
    pub harmonics: usize,
    /// `coefficients[channel]` in `basis` order.
    pub coefficients: Vec<Vec<f64>>,
}

impl FourierSeries {
    /// Least-squares fit of `values[sample][channel]` at `phases[sample]`, with a small ridge
    /// that grows with the harmonic so sparse data cannot ring. `None` without enough samples.
    pub fn fit(phases: &[f64], values: &[Vec<f64>], harmonics: usize) -> Option<FourierSeries> {
        let m = 1 + 2 * harmonics;
        let channels = values.first()?.len();
        if phases.len() != values.len() || phases.len() < m {
            return None;
        }
        let mut gram = DMatrix::<f64>::zeros(m, m);
        let mut rhs = DMatrix::<f64>::zeros(m, channels);
        for (phase, row) in phases.iter().zip(values) {
            let b = basis(*phase, harmonics);
            for i in 0..m {
                for j in 0..m {
                    gram[(i, j)] += b[i] * b[j];
                }
                for (c, v) in row.iter().enumerate() {
                    rhs[(i, c)] += b[i] * v;
                }
            }
        }
        let n = phases.len() as f64;
        for i in 1..m {
            let h = i.div_ceil(2) as f64;
            gram[(i, i)] += 1e-4 * n * h * h / (harmonics as f64).powi(2).max(1.0);
        }
        let solution = gram.cholesky()?.solve(&rhs);
        Some(FourierSeries {
            harmonics,
            coefficients: (0..channels)
                .map(|c| solution.column(c).iter().copied().collect())
                .collect(),
        })
    }

    /// Number of channels.
    pub fn channels(&self) -> usize {
        self.coefficients.len()
    }

    /// Values of every channel at `phase`.
    pub fn eval(&self, phase: f64) -> Vec<f64> {
        let b = basis(phase, self.harmonics);
        self.coefficients.iter().map(|c| dot(c, &b)).collect()
    }

    /// Value of `channel` at `phase` (0 for a channel it does not have).
    pub fn eval_channel(&self, channel: usize, phase: f64) -> f64 {
        self.coefficients
            .get(channel)
            .map_or(0.0, |c| dot(c, &basis(phase, self.harmonics)))
    }

    /// The constant term (mean over a cycle) of `channel`.
    pub fn mean(&self, channel: usize) -> f64 {
        self.coefficients
            .get(channel)
            .and_then(|c| c.first())
            .copied()
            .unwrap_or(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fourier_fits_a_known_periodic_signal() {
        let phases: Vec<f64> = (0..200).map(|i| i as f64 / 100.0).collect();
        let values: Vec<Vec<f64>> = phases
            .iter()
            .map(|p| vec![3.0 + 2.0 * (TAU * p).cos() - (2.0 * TAU * p).sin()])
            .collect();
        let series = FourierSeries::fit(&phases, &values, 4).unwrap();
        for p in [0.0, 0.13, 0.5, 0.77] {
            let expected = 3.0 + 2.0 * (TAU * p).cos() - (2.0 * TAU * p).sin();
            assert!((series.eval(p)[0] - expected).abs() < 1e-3);
        }
        assert!((series.eval(0.0)[0] - series.eval(1.0)[0]).abs() < 1e-12);
    }

    #[test]
    fn monotone_phase_passes_anchors_and_never_decreases() {
        let t = [0.0, 10.0, 40.0, 45.0, 80.0];
        let p = [0.0, 0.25, 0.5, 0.75, 1.0];
        let times: Vec<f64> = (0..=80).map(f64::from).collect();
        let phase = monotone_phase(&t, &p, &times);
        assert!(phase.windows(2).all(|w| w[1] >= w[0]));
        assert!((phase[10] - 0.25).abs() < 1e-12);
        assert!((phase[45] - 0.75).abs() < 1e-12);
        assert!((phase[80] - 1.0).abs() < 1e-12);
    }
}
