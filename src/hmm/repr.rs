//! The serialised form of a model: plain vectors, validated (and factors rebuilt) on load.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::covariance::{Covariance, CovarianceKind};
use super::model::GaussianHmm;
use super::{HmmError, Topology};

/// One state's covariance as stored on disk.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub(crate) enum CovarianceRepr {
    Spherical {
        variance: f64,
    },
    Diagonal {
        variances: Vec<f64>,
    },
    Full {
        matrix: Vec<Vec<f64>>,
    },
    Ppca {
        loadings: Vec<Vec<f64>>,
        noise_variance: f64,
    },
}

/// The on-disk model.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ModelRepr {
    topology: Topology,
    covariance_kind: CovarianceKind,
    startprob: Vec<f64>,
    transmat: Vec<Vec<f64>>,
    means: Vec<Vec<f64>>,
    covariances: Vec<CovarianceRepr>,
}

fn rows_to_matrix(
    what: &str,
    rows: &[Vec<f64>],
    ncols: Option<usize>,
) -> Result<DMatrix<f64>, HmmError> {
    let n = rows.len();
    let m = ncols.unwrap_or_else(|| rows.first().map_or(0, Vec::len));
    if let Some((i, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != m) {
        return Err(HmmError::InvalidModel {
            reason: format!("{what}: row {i} has {} entries, expected {m}", r.len()),
        });
    }
    Ok(DMatrix::from_fn(n, m, |i, j| rows[i][j]))
}

fn matrix_to_rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

impl From<GaussianHmm> for ModelRepr {
    fn from(m: GaussianHmm) -> Self {
        let covariances = m
            .covariances
            .iter()
            .map(|c| match c {
                Covariance::Spherical(v) => CovarianceRepr::Spherical { variance: *v },
                Covariance::Diagonal(v) => CovarianceRepr::Diagonal {
                    variances: v.iter().copied().collect(),
                },
                Covariance::Full(a) => CovarianceRepr::Full {
                    matrix: matrix_to_rows(a),
                },
                Covariance::Ppca { w, noise_var } => CovarianceRepr::Ppca {
                    loadings: matrix_to_rows(w),
                    noise_variance: *noise_var,
                },
            })
            .collect();
        ModelRepr {
            topology: m.topology,
            covariance_kind: m.kind,
            startprob: m.startprob.iter().copied().collect(),
            transmat: matrix_to_rows(&m.transmat),
            means: (0..m.means.ncols())
                .map(|j| m.means.column(j).iter().copied().collect())
                .collect(),
            covariances,
        }
    }
}

impl TryFrom<ModelRepr> for GaussianHmm {
    type Error = HmmError;
    fn try_from(r: ModelRepr) -> Result<Self, Self::Error> {
        let s = r.startprob.len();
        let d = r.means.first().map_or(0, Vec::len);
        let transmat = rows_to_matrix("transmat", &r.transmat, Some(s))?;
        let means = r
            .means
            .iter()
            .map(|m| DVector::from_vec(m.clone()))
            .collect();
        let mut covariances = Vec::with_capacity(r.covariances.len());
        for (j, c) in r.covariances.iter().enumerate() {
            covariances.push(match c {
                CovarianceRepr::Spherical { variance } => Covariance::Spherical(*variance),
                CovarianceRepr::Diagonal { variances } => {
                    Covariance::Diagonal(DVector::from_vec(variances.clone()))
                }
                CovarianceRepr::Full { matrix } => {
                    Covariance::Full(rows_to_matrix(&format!("covariance {j}"), matrix, Some(d))?)
                }
                CovarianceRepr::Ppca {
                    loadings,
                    noise_variance,
                } => Covariance::Ppca {
                    w: rows_to_matrix(&format!("loadings {j}"), loadings, None)?,
                    noise_var: *noise_variance,
                },
            });
        }
        let model = GaussianHmm::from_parts(
            DVector::from_vec(r.startprob),
            transmat,
            r.topology,
            means,
            covariances,
        )?;
        if model.kind != r.covariance_kind {
            return Err(HmmError::InvalidModel {
                reason: format!(
                    "covariance_kind is {} but the states are {}",
                    r.covariance_kind, model.kind
                ),
            });
        }
        Ok(model)
    }
}
