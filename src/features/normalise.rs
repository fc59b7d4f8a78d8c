//! The stored feature transform: centre on the mean pose and scale, as the paper preprocesses.
//!
//! A model carries the transform fitted on its own training frames. Because densities of
//! transformed features differ from densities of raw angles by the transform's Jacobian,
//! [`Normalisation::log_jacobian_per_frame`] lets scores from models with different transforms be
//! compared on the raw-angle scale.

use super::error::FeatureError;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// How features are scaled after centring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scaling {
    /// Centre only.
    None,
    /// One scale for all channels: the root mean square of the channel deviations.
    Global,
    /// Each channel to unit variance (with a floor for near-constant channels).
    PerChannel,
}

impl FromStr for Scaling {
    type Err = FeatureError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "none" => Ok(Scaling::None),
            "global" => Ok(Scaling::Global),
            "per-channel" => Ok(Scaling::PerChannel),
            _ => Err(FeatureError::InvalidParameter(format!(
                "scaling `{text}` (expected none, global or per-channel)"
            ))),
        }
    }
}

/// `z = (x - mean) / scale`, channel by channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// Mean pose (degrees).
    pub mean: DVector<f64>,
    /// Divisor per channel (degrees), never below the floor it was fitted with.
    pub scale: DVector<f64>,
    /// The scaling kind this was fitted with.
    pub scaling: Scaling,
}

impl Normalisation {
    /// Fits on the rows of `frames`; a channel's scale is at least `min_scale` degrees.
    pub fn fit(
        frames: &[&DMatrix<f64>],
        scaling: Scaling,
        min_scale: f64,
    ) -> Result<Normalisation, FeatureError> {
        let dims = frames.first().map_or(0, |m| m.ncols());
        if let Some(bad) = frames.iter().find(|m| m.ncols() != dims) {
            return Err(FeatureError::WrongDimensions {
                expected: dims,
                found: bad.ncols(),
            });
        }
        let count: usize = frames.iter().map(|m| m.nrows()).sum();
        if count == 0 || dims == 0 {
            return Err(FeatureError::NoFrames);
        }
        if !(min_scale > 0.0 && min_scale.is_finite()) {
            return Err(FeatureError::InvalidParameter(format!(
                "min_scale must be positive, got {min_scale}"
            )));
        }
        let mut mean = DVector::zeros(dims);
        for matrix in frames {
            for row in matrix.row_iter() {
                mean += row.transpose();
            }
        }
        mean /= count as f64;
        let mut variance = DVector::zeros(dims);
        for matrix in frames {
            for row in matrix.row_iter() {
                let centred = row.transpose() - &mean;
                variance += centred.component_mul(&centred);
            }
        }
        variance /= count as f64;
        let scale = match scaling {
            Scaling::None => DVector::from_element(dims, 1.0),
            Scaling::Global => {
                DVector::from_element(dims, (variance.sum() / dims as f64).sqrt().max(min_scale))
            }
            Scaling::PerChannel => variance.map(|v| v.sqrt().max(min_scale)),
        };
        Ok(Normalisation {
            mean,
            scale,
            scaling,
        })
    }

    /// Number of channels.
    pub fn dims(&self) -> usize {
        self.mean.len()
    }

    /// Transforms raw feature rows.
    pub fn apply(&self, frames: &DMatrix<f64>) -> Result<DMatrix<f64>, FeatureError> {
        self.check(frames)?;
        Ok(DMatrix::from_fn(frames.nrows(), frames.ncols(), |r, c| {
            (frames[(r, c)] - self.mean[c]) / self.scale[c]
        }))
    }

    /// Maps transformed rows back to raw feature rows.
    pub fn invert(&self, frames: &DMatrix<f64>) -> Result<DMatrix<f64>, FeatureError> {
        self.check(frames)?;
        Ok(DMatrix::from_fn(frames.nrows(), frames.ncols(), |r, c| {
            frames[(r, c)] * self.scale[c] + self.mean[c]
        }))
    }

    /// `-Σ ln scale`: add this once per frame to a log-density of transformed features to get a
    /// log-density of raw features.
    pub fn log_jacobian_per_frame(&self) -> f64 {
        -self.scale.iter().map(|s| s.ln()).sum::<f64>()
    }

    fn check(&self, frames: &DMatrix<f64>) -> Result<(), FeatureError> {
        if frames.ncols() != self.dims() {
            return Err(FeatureError::WrongDimensions {
                expected: self.dims(),
                found: frames.ncols(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_channel_gives_zero_mean_unit_variance_and_inverts() {
        let x = DMatrix::from_row_slice(4, 2, &[1.0, 10.0, 3.0, 10.0, 5.0, 10.0, 7.0, 10.0]);
        let n = Normalisation::fit(&[&x], Scaling::PerChannel, 0.5).unwrap();
        let z = n.apply(&x).unwrap();
        assert!((z.column(0).sum()).abs() < 1e-12);
        assert!((z.column(0).norm_squared() / 4.0 - 1.0).abs() < 1e-12);
        assert_eq!(n.scale[1], 0.5, "constant channel takes the floor");
        let back = n.invert(&z).unwrap();
        assert!((back - x).abs().max() < 1e-12);
        let expected = -(n.scale[0].ln() + 0.5f64.ln());
        assert!((n.log_jacobian_per_frame() - expected).abs() < 1e-12);
    }

    #[test]
    fn wrong_width_is_an_error() {
        let x = DMatrix::<f64>::zeros(3, 2);
        let n = Normalisation::fit(&[&x], Scaling::Global, 1.0).unwrap();
        let y = DMatrix::<f64>::zeros(3, 5);
        assert!(matches!(
            n.apply(&y),
            Err(FeatureError::WrongDimensions { .. })
        ));
    }
}
