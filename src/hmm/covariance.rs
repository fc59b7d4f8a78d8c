//! Covariance kinds (spherical, diagonal, full, PPCA) and the per-state covariance parameters.

use std::fmt;
use std::str::FromStr;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::HmmError;

/// The form of every state's covariance. Text form: `spherical`, `diag`, `full`, `ppca:Q`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum CovarianceKind {
    /// `s^2 I`.
    Spherical,
    /// `diag(v)`.
    Diagonal,
    /// A full symmetric positive-definite matrix.
    Full,
    /// Probabilistic PCA (Tipping & Bishop): `W W^T + s^2 I` with `W` of `latent_dims` columns.
    Ppca {
        /// Number of latent dimensions q (1 <= q < n_features).
        latent_dims: usize,
    },
}

impl CovarianceKind {
    /// Free covariance parameters of one state with `d` features.
    pub fn n_parameters(self, d: usize) -> usize {
        match self {
            CovarianceKind::Spherical => 1,
            CovarianceKind::Diagonal => d,
            CovarianceKind::Full => d * (d + 1) / 2,
            CovarianceKind::Ppca { latent_dims: q } => {
                (d * q + 1).saturating_sub(q * q.saturating_sub(1) / 2)
            }
        }
    }

    /// Whether the kind needs full second-moment statistics in the M-step.
    pub(crate) fn needs_full_scatter(self) -> bool {
        matches!(self, CovarianceKind::Full | CovarianceKind::Ppca { .. })
    }
}

impl fmt::Display for CovarianceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CovarianceKind::Spherical => f.write_str("spherical"),
            CovarianceKind::Diagonal => f.write_str("diag"),
            CovarianceKind::Full => f.write_str("full"),
            CovarianceKind::Ppca { latent_dims } => write!(f, "ppca:{latent_dims}"),
        }
    }
}

impl FromStr for CovarianceKind {
    type Err = HmmError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim().to_ascii_lowercase();
        let bad = |reason: String| HmmError::InvalidOption {
            name: "covariance",
            reason,
        };
        match s.as_str() {
            "spherical" => Ok(CovarianceKind::Spherical),
            "diag" | "diagonal" => Ok(CovarianceKind::Diagonal),
            "full" => Ok(CovarianceKind::Full),
            other => match other.strip_prefix("ppca:") {
                Some(q) => match q.parse::<usize>() {
                    Ok(latent_dims) if latent_dims >= 1 => Ok(CovarianceKind::Ppca { latent_dims }),
                    _ => Err(bad(format!(
                        "`{other}`: latent dimensions must be an integer >= 1"
                    ))),
                },
                None => Err(bad(format!(
                    "unknown covariance kind `{other}` (expected spherical|diag|full|ppca:Q)"
                ))),
            },
        }
    }
}

impl TryFrom<String> for CovarianceKind {
    type Error = HmmError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<CovarianceKind> for String {
    fn from(k: CovarianceKind) -> String {
        k.to_string()
    }
}

/// One state's covariance parameters in their natural form.
#[derive(Debug, Clone, PartialEq)]
pub enum Covariance {
    /// Variance `s^2` shared by every feature.
    Spherical(f64),
    /// Per-feature variances.
    Diagonal(DVector<f64>),
    /// Full d x d matrix.
    Full(DMatrix<f64>),
    /// `W W^T + noise_var I`, `w` is d x q.
    Ppca {
        /// Loadings, d x q.
        w: DMatrix<f64>,
        /// Isotropic noise variance `s^2`.
        noise_var: f64,
    },
}

impl Covariance {
    /// The kind of this covariance.
    pub fn kind(&self) -> CovarianceKind {
        match self {
            Covariance::Spherical(_) => CovarianceKind::Spherical,
            Covariance::Diagonal(_) => CovarianceKind::Diagonal,
            Covariance::Full(_) => CovarianceKind::Full,
            Covariance::Ppca { w, .. } => CovarianceKind::Ppca {
                latent_dims: w.ncols(),
            },
        }
    }

    /// The dense d x d matrix.
    pub fn to_full(&self, d: usize) -> DMatrix<f64> {
        match self {
            Covariance::Spherical(v) => DMatrix::from_diagonal_element(d, d, *v),
            Covariance::Diagonal(v) => DMatrix::from_diagonal(v),
            Covariance::Full(m) => m.clone(),
            Covariance::Ppca { w, noise_var } => {
                let mut c = w * w.transpose();
                for i in 0..c.nrows() {
                    c[(i, i)] += noise_var;
                }
                c
            }
        }
    }

    /// Check shape and values for `d` features (state index for messages).
    pub(crate) fn validate(&self, state: usize, d: usize) -> Result<(), HmmError> {
        let bad = |reason: String| HmmError::InvalidModel {
            reason: format!("state {state}: {reason}"),
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        match self {
            Covariance::Spherical(v) if !positive(*v) => {
                Err(bad(format!("variance {v} is not > 0")))
            }
            Covariance::Diagonal(v) if v.len() != d => {
                Err(bad(format!("{} variances for {d} features", v.len())))
            }
            Covariance::Diagonal(v) if !v.iter().all(|&x| positive(x)) => {
                Err(bad("a variance is not finite and > 0".into()))
            }
            Covariance::Full(m) if m.nrows() != d || m.ncols() != d => Err(bad(format!(
                "covariance is {}x{}, expected {d}x{d}",
                m.nrows(),
                m.ncols()
            ))),
            Covariance::Full(m) if !m.iter().all(|x| x.is_finite()) => {
                Err(bad("covariance has a non-finite entry".into()))
            }
            Covariance::Full(m) => {
                let scale = m.diagonal().amax().max(f64::MIN_POSITIVE);
                for i in 0..d {
                    for j in 0..i {
                        if (m[(i, j)] - m[(j, i)]).abs() > 1e-9 * scale {
                            return Err(bad(format!("covariance not symmetric at ({i}, {j})")));
                        }
                    }
                }
                Ok(())
            }
            Covariance::Ppca { w, .. }
                if w.nrows() != d || w.ncols() == 0 || w.ncols() >= d.max(1) =>
            {
                Err(bad(format!(
                    "PPCA loadings are {}x{}, expected {d}x(1..{d})",
                    w.nrows(),
                    w.ncols()
                )))
            }
            Covariance::Ppca { w, noise_var } => {
                if !positive(*noise_var) {
                    Err(bad(format!("PPCA noise variance {noise_var} is not > 0")))
                } else if !w.iter().all(|x| x.is_finite()) {
                    Err(bad("PPCA loadings have a non-finite entry".into()))
                } else {
                    Ok(())
                }
            }
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_display_round_trip() {
        for s in ["spherical", "diag", "full", "ppca:3"] {
            let k: CovarianceKind = s.parse().unwrap();
            assert_eq!(k.to_string(), s);
        }
        assert!("ppca:0".parse::<CovarianceKind>().is_err());
        assert!("ppca:x".parse::<CovarianceKind>().is_err());
        assert!("banana".parse::<CovarianceKind>().is_err());
        let json = serde_json::to_string(&CovarianceKind::Ppca { latent_dims: 2 }).unwrap();
        assert_eq!(json, "\"ppca:2\"");
    }

    #[test]
    fn parameter_counts() {
        assert_eq!(CovarianceKind::Full.n_parameters(3), 6);
        assert_eq!(CovarianceKind::Ppca { latent_dims: 2 }.n_parameters(5), 10);
        assert_eq!(CovarianceKind::Ppca { latent_dims: 1 }.n_parameters(5), 6);
    }

    #[test]
    fn ppca_to_full() {
        let w = DMatrix::from_column_slice(3, 1, &[1.0, 2.0, 0.0]);
        let c = Covariance::Ppca { w, noise_var: 0.5 }.to_full(3);
        assert_eq!(c[(0, 1)], 2.0);
        assert_eq!(c[(2, 2)], 0.5);
        assert_eq!(c[(1, 1)], 4.5);
    }
}
