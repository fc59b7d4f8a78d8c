//! PCA feature reduction with an isotropic residual, so reduced models still give a density of the
//! full feature vector (and stay comparable with models of other subjects).
//!
//! `y = Wᵀ z` keeps the `k` leading principal directions of the (normalised) training frames; the
//! residual `z − W y` is scored as `N(0, σ² I)` in the remaining `d − k` dimensions, with `σ²` the
//! mean discarded variance. `W` is orthonormal, so the map adds no Jacobian.

use super::error::FeatureError;
use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// A fitted PCA projection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Projection {
    /// `d × k` orthonormal principal directions, leading first.
    pub components: DMatrix<f64>,
    /// Variance of each discarded direction, averaged (the residual's σ²).
    pub residual_variance: f64,
    /// Share of the training variance the components keep.
    pub explained: f64,
}

impl Projection {
    /// Fits `k` components on already centred rows.
    pub fn fit(frames: &[&DMatrix<f64>], k: usize) -> Result<Projection, FeatureError> {
        let d = frames.first().map_or(0, |m| m.ncols());
        let count: usize = frames.iter().map(|m| m.nrows()).sum();
        if count == 0 || d == 0 {
            return Err(FeatureError::NoFrames);
        }
        if k == 0 || k >= d {
            return Err(FeatureError::InvalidParameter(format!(
                "PCA needs 1 to {} components for {d} features, got {k}",
                d - 1
            )));
        }
        let mut scatter = DMatrix::zeros(d, d);
        for m in frames {
            scatter += m.transpose() * *m;
        }
        scatter /= count as f64;
        let eigen = SymmetricEigen::new(scatter);
        let mut order: Vec<usize> = (0..d).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
        let components = DMatrix::from_fn(d, k, |r, c| eigen.eigenvectors[(r, order[c])]);
        let total: f64 = eigen.eigenvalues.iter().map(|v| v.max(0.0)).sum();
        let kept: f64 = order[..k]
            .iter()
            .map(|&i| eigen.eigenvalues[i].max(0.0))
            .sum();
        let discarded = (total - kept).max(0.0) / (d - k) as f64;
        Ok(Projection {
            components,
            residual_variance: discarded.max(1e-6 * total.max(1e-12) / d as f64),
            explained: if total > 0.0 { kept / total } else { 0.0 },
        })
    }

    /// Dimensions kept.
    pub fn dims(&self) -> usize {
        self.components.ncols()
    }

    /// `Z W`: the reduced features (rows = frames).
    pub fn project(&self, z: &DMatrix<f64>) -> DMatrix<f64> {
        z * &self.components
    }

    /// `Y Wᵀ`: back to the full feature space.
    pub fn reconstruct(&self, y: &DMatrix<f64>) -> DMatrix<f64> {
        y * self.components.transpose()
    }

    /// Per frame, the residual's log density `log N(z − W Wᵀ z; 0, σ² I_{d−k})`.
    pub fn residual_log_densities(&self, z: &DMatrix<f64>) -> Vec<f64> {
        let residual = z - self.reconstruct(&self.project(z));
        let free = (self.components.nrows() - self.dims()) as f64;
        let constant = -0.5 * free * (2.0 * std::f64::consts::PI * self.residual_variance).ln();
        residual
            .row_iter()
            .map(|row| constant - 0.5 * row.norm_squared() / self.residual_variance)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_planted_plane() {
        let z = DMatrix::from_fn(200, 3, |r, c| {
            let (a, b) = ((r as f64 * 0.37).sin() * 3.0, (r as f64 * 0.11).cos() * 2.0);
            [a + b, a - b, 0.0][c]
        });
        let p = Projection::fit(&[&z], 2).unwrap();
        assert!(p.explained > 0.999_999);
        let back = p.reconstruct(&p.project(&z));
        assert!((back - &z).abs().max() < 1e-9);
        let gram = p.components.transpose() * &p.components;
        assert!((gram - DMatrix::identity(2, 2)).abs().max() < 1e-12);
    }

    #[test]
    fn refuses_bad_component_counts() {
        let z = DMatrix::from_fn(10, 3, |r, c| (r + c) as f64);
        assert!(Projection::fit(&[&z], 0).is_err());
        assert!(Projection::fit(&[&z], 3).is_err());
    }
}
