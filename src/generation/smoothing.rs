//! Gaussian smoothing of a track, for the footskate corrections and the range-of-motion metric.

/// `values` smoothed by a Gaussian of `sigma` samples (edges held); unchanged below 0.1 sample.
pub fn gaussian_smooth(values: &[f64], sigma: f64) -> Vec<f64> {
    let n = values.len();
    if n == 0 || sigma.is_nan() || sigma < 0.1 {
        return values.to_vec();
    }
    let radius = (3.0 * sigma).ceil().min(n as f64) as isize;
    let kernel: Vec<f64> = (-radius..=radius)
        .map(|i| (-0.5 * (i as f64 / sigma).powi(2)).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    (0..n as isize)
        .map(|t| {
            kernel
                .iter()
                .zip(-radius..=radius)
                .map(|(k, i)| k * values[(t + i).clamp(0, n as isize - 1) as usize])
                .sum::<f64>()
                / total
        })
        .collect()
}
