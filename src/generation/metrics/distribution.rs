//! Distribution distance between cycle sets: PCA fitted on real cycles, Fréchet distance between
//! Gaussians, and the diversity of a set of cycles.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// A principal-component projection fitted on real cycles only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pca {
    /// Mean of the fitted vectors.
    pub mean: DVector<f64>,
    /// Components as rows (`k x D`), unit length, largest variance first.
    pub components: DMatrix<f64>,
}

impl Pca {
    /// Fits up to `k` components (at most `n - 1`) on the vectors `rows`; `None` with fewer than 3.
    pub fn fit(rows: &[Vec<f64>], k: usize) -> Option<Pca> {
        let n = rows.len();
        let d = rows.first()?.len();
        if n < 3 || d == 0 || rows.iter().any(|r| r.len() != d) {
            return None;
        }
        let x = DMatrix::from_fn(n, d, |i, j| rows[i][j]);
        let mean = DVector::from_fn(d, |j, _| x.column(j).mean());
        let centred = DMatrix::from_fn(n, d, |i, j| x[(i, j)] - mean[j]);
        // Eigenvectors of the small n x n Gram matrix give the components.
        let gram = &centred * centred.transpose();
        let eigen = SymmetricEigen::new(gram);
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
        let k = k.min(n - 1);
        let mut components = DMatrix::zeros(k, d);
        let mut kept = 0;
        for &index in order.iter().take(k) {
            let value = eigen.eigenvalues[index];
            if value <= 1e-12 {
                break;
            }
            let direction = centred.transpose() * eigen.eigenvectors.column(index);
            let norm = direction.norm();
            components
                .row_mut(kept)
                .copy_from(&(direction / norm).transpose());
            kept += 1;
        }
        (kept > 0).then(|| Pca {
            mean,
            components: components.rows(0, kept).into_owned(),
        })
    }

    /// Projects vectors onto the components.
    pub fn project(&self, rows: &[Vec<f64>]) -> Vec<DVector<f64>> {
        rows.iter()
            .filter(|r| r.len() == self.mean.len())
            .map(|r| &self.components * (DVector::from_column_slice(r) - &self.mean))
            .collect()
    }
}

/// Fréchet distance between Gaussians fitted to two point sets:
/// `|μ₁ − μ₂|² + tr(Σ₁ + Σ₂ − 2 (Σ₁^½ Σ₂ Σ₁^½)^½)`. `None` when a set is empty.
pub fn frechet_distance(a: &[DVector<f64>], b: &[DVector<f64>]) -> Option<f64> {
    let (mu_a, cov_a) = gaussian(a)?;
    let (mu_b, cov_b) = gaussian(b)?;
    let root_a = sqrt_psd(&cov_a);
    let middle = &root_a * &cov_b * &root_a;
    let cross = sqrt_psd(&middle).trace();
    Some(((mu_a - mu_b).norm_squared() + cov_a.trace() + cov_b.trace() - 2.0 * cross).max(0.0))
}

fn gaussian(points: &[DVector<f64>]) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let n = points.len();
    let d = points.first()?.len();
    let mean = points.iter().fold(DVector::zeros(d), |acc, p| acc + p) / n as f64;
    let mut cov = DMatrix::zeros(d, d);
    for p in points {
        let c = p - &mean;
        cov += &c * c.transpose();
    }
    if n > 1 {
        cov /= (n - 1) as f64;
    }
    Some((mean, cov))
}

fn sqrt_psd(m: &DMatrix<f64>) -> DMatrix<f64> {
    let sym = (m + m.transpose()) * 0.5;
    let eigen = SymmetricEigen::new(sym);
    let roots = eigen.eigenvalues.map(|v| v.max(0.0).sqrt());
    &eigen.eigenvectors * DMatrix::from_diagonal(&roots) * eigen.eigenvectors.transpose()
}

/// Mean over pairs of the root-mean-square difference between two cycle vectors (degrees).
pub fn diversity(rows: &[Vec<f64>]) -> f64 {
    let mut sum = 0.0;
    let mut pairs = 0usize;
    for i in 0..rows.len() {
        for j in i + 1..rows.len() {
            let d = rows[i].len().max(1) as f64;
            let ms: f64 = rows[i]
                .iter()
                .zip(&rows[j])
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                / d;
            sum += ms.sqrt();
            pairs += 1;
        }
    }
    if pairs > 0 { sum / pairs as f64 } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frechet_of_shifted_sets_is_the_squared_shift() {
        let a: Vec<DVector<f64>> = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]
            .iter()
            .map(|p| DVector::from_column_slice(p))
            .collect();
        let b: Vec<DVector<f64>> = a
            .iter()
            .map(|p| p + DVector::from_vec(vec![3.0, 4.0]))
            .collect();
        let fd = frechet_distance(&a, &b).unwrap();
        assert!((fd - 25.0).abs() < 1e-9, "{fd}");
        assert!(frechet_distance(&a, &a).unwrap() < 1e-9);
    }

    #[test]
    fn identical_cycles_have_no_diversity() {
        assert_eq!(diversity(&[vec![1.0, 2.0], vec![1.0, 2.0]]), 0.0);
        assert!((diversity(&[vec![0.0, 0.0], vec![3.0, 3.0]]) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn pca_finds_the_main_direction() {
        let rows: Vec<Vec<f64>> = (0..10)
            .map(|i| vec![i as f64, 2.0 * i as f64, 1.0])
            .collect();
        let pca = Pca::fit(&rows, 3).unwrap();
        assert_eq!(pca.components.nrows(), 1);
        let c = pca.components.row(0);
        assert!((c[0].abs() - 1.0 / 5f64.sqrt()).abs() < 1e-9);
    }
}
