//! Covariance estimation from weighted moments: floors, shrinkage, occupancy fall-backs, jitter and
//! the closed-form PPCA solution (eigen-decomposition of the state's weighted covariance).

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::covariance::{Covariance, CovarianceKind};
use super::emission::cholesky_with_jitter;
use super::report::FallbackAction;

/// Regularisation settings of one M-step.
#[derive(Debug, Clone)]
pub(crate) struct Regularisation {
    /// Per-dimension variance floor (zeros for plain ML).
    pub floors: DVector<f64>,
    /// Shrinkage toward the diagonal, in [0, 1].
    pub shrinkage: f64,
    /// Whether occupancy fall-backs apply.
    pub fallbacks: bool,
}

impl Regularisation {
    fn spherical_floor(&self) -> f64 {
        self.floors.mean().max(f64::MIN_POSITIVE)
    }
}

/// Weighted central moments of one state: occupancy `n`, diagonal variances and (when needed) the
/// full covariance, both already divided by `n`.
pub(crate) struct Moments {
    pub n: f64,
    pub var: DVector<f64>,
    pub cov: Option<DMatrix<f64>>,
}

/// A note for the fit report.
pub(crate) type Note = (FallbackAction, String);

fn floored_diag(var: &DVector<f64>, reg: &Regularisation) -> DVector<f64> {
    DVector::from_fn(var.len(), |k, _| {
        let v = var[k];
        let v = if v.is_finite() { v } else { 0.0 };
        v.max(reg.floors[k]).max(f64::MIN_POSITIVE)
    })
}

/// Estimate a covariance of `kind` from `m`; the notes say which fall-backs were taken.
pub(crate) fn estimate(
    kind: CovarianceKind,
    m: &Moments,
    reg: &Regularisation,
) -> (Covariance, Vec<Note>) {
    let d = m.var.len();
    let mut notes = Vec::new();
    match kind {
        CovarianceKind::Diagonal => (Covariance::Diagonal(floored_diag(&m.var, reg)), notes),
        CovarianceKind::Spherical => {
            let v = m.var.mean();
            let v = if v.is_finite() { v } else { 0.0 };
            (Covariance::Spherical(v.max(reg.spherical_floor())), notes)
        }
        CovarianceKind::Full => {
            let Some(cov) = m.cov.as_ref() else {
                return (
                    Covariance::Full(DMatrix::from_diagonal(&floored_diag(&m.var, reg))),
                    notes,
                );
            };
            if reg.fallbacks && m.n < (d + 1) as f64 {
                let q = (m.n.floor() as usize)
                    .saturating_sub(1)
                    .min(d.saturating_sub(1));
                if q >= 1 {
                    notes.push((
                        FallbackAction::FullToPpca { latent_dims: q },
                        format!(
                            "occupancy {:.3} frames < {} needed for a full {d}x{d} covariance",
                            m.n,
                            d + 1
                        ),
                    ));
                    let (w, s2) = ppca_from_cov(cov, q, reg);
                    let ppca = Covariance::Ppca { w, noise_var: s2 };
                    return (Covariance::Full(ppca.to_full(d)), notes);
                }
                notes.push((
                    FallbackAction::ToDiagonal,
                    format!("occupancy {:.3} frames too small for full or PPCA", m.n),
                ));
                return (
                    Covariance::Full(DMatrix::from_diagonal(&floored_diag(&m.var, reg))),
                    notes,
                );
            }
            let mut c = cov.clone();
            symmetrise(&mut c);
            if reg.shrinkage > 0.0 {
                let lambda = reg.shrinkage;
                for i in 0..d {
                    for j in 0..d {
                        if i != j {
                            c[(i, j)] *= 1.0 - lambda;
                        }
                    }
                }
            }
            for k in 0..d {
                c[(k, k)] = c[(k, k)].max(reg.floors[k]);
            }
            match cholesky_with_jitter(&c) {
                Some((_, jitter)) => {
                    if jitter > 0.0 {
                        for k in 0..d {
                            c[(k, k)] += jitter;
                        }
                        notes.push((
                            FallbackAction::Jitter { amount: jitter },
                            "covariance not positive definite".to_string(),
                        ));
                    }
                    (Covariance::Full(c), notes)
                }
                None => {
                    notes.push((
                        FallbackAction::ToDiagonal,
                        "Cholesky failed even with jitter".into(),
                    ));
                    (
                        Covariance::Full(DMatrix::from_diagonal(&floored_diag(&m.var, reg))),
                        notes,
                    )
                }
            }
        }
        CovarianceKind::Ppca { latent_dims: q } => {
            let cov = match m.cov.as_ref() {
                Some(c) if !(reg.fallbacks && m.n < (q + 1) as f64) => c,
                _ => {
                    notes.push((
                        FallbackAction::PpcaToSpherical,
                        format!(
                            "occupancy {:.3} frames < {} needed for {q} latent dimensions",
                            m.n,
                            q + 1
                        ),
                    ));
                    let v = m.var.mean();
                    let v = if v.is_finite() { v } else { 0.0 };
                    return (
                        Covariance::Ppca {
                            w: DMatrix::zeros(d, q),
                            noise_var: v.max(reg.spherical_floor()),
                        },
                        notes,
                    );
                }
            };
            let (w, s2) = ppca_from_cov(cov, q, reg);
            (Covariance::Ppca { w, noise_var: s2 }, notes)
        }
    }
}

fn symmetrise(c: &mut DMatrix<f64>) {
    let d = c.nrows();
    for i in 0..d {
        for j in 0..i {
            let v = 0.5 * (c[(i, j)] + c[(j, i)]);
            c[(i, j)] = v;
            c[(j, i)] = v;
        }
    }
}

/// Tipping & Bishop's closed form: with eigenvalues l_1 >= ... >= l_d of the sample covariance,
/// `s^2 = mean(l_{q+1..d})` (floored) and `W = U_q (L_q - s^2 I)^{1/2}`; each column's sign is fixed
/// so its largest-magnitude entry is positive.
pub(crate) fn ppca_from_cov(
    cov: &DMatrix<f64>,
    q: usize,
    reg: &Regularisation,
) -> (DMatrix<f64>, f64) {
    let d = cov.nrows();
    let mut c = cov.clone();
    symmetrise(&mut c);
    if reg.shrinkage > 0.0 {
        for i in 0..d {
            for j in 0..d {
                if i != j {
                    c[(i, j)] *= 1.0 - reg.shrinkage;
                }
            }
        }
    }
    if !c.iter().all(|v| v.is_finite()) {
        return (DMatrix::zeros(d, q), reg.spherical_floor());
    }
    let eig = SymmetricEigen::new(c);
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|&a, &b| {
        eig.eigenvalues[b]
            .total_cmp(&eig.eigenvalues[a])
            .then(a.cmp(&b))
    });
    let rest = d - q;
    let tail: f64 = order[q..]
        .iter()
        .map(|&i| eig.eigenvalues[i].max(0.0))
        .sum();
    let s2 = (tail / rest.max(1) as f64).max(reg.spherical_floor());
    let mut w = DMatrix::zeros(d, q);
    for (c_idx, &i) in order[..q].iter().enumerate() {
        let scale = (eig.eigenvalues[i] - s2).max(0.0).sqrt();
        let u = eig.eigenvectors.column(i);
        let mut big = 0;
        for k in 1..d {
            if u[k].abs() > u[big].abs() {
                big = k;
            }
        }
        let sign = if u[big] < 0.0 { -1.0 } else { 1.0 };
        for k in 0..d {
            w[(k, c_idx)] = sign * scale * u[k];
        }
    }
    (w, s2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reg(d: usize) -> Regularisation {
        Regularisation {
            floors: DVector::from_element(d, 1e-6),
            shrinkage: 0.0,
            fallbacks: true,
        }
    }

    #[test]
    fn ppca_reproduces_a_ppca_covariance() {
        let d = 6;
        let w = DMatrix::from_fn(d, 2, |i, j| ((i + 2 * j) as f64).sin() * 2.0);
        let c = Covariance::Ppca { w, noise_var: 0.3 }.to_full(d);
        let (w2, s2) = ppca_from_cov(&c, 2, &reg(d));
        assert!((s2 - 0.3).abs() < 1e-10);
        let back = Covariance::Ppca {
            w: w2,
            noise_var: s2,
        }
        .to_full(d);
        assert!((back - c).amax() < 1e-9);
    }

    #[test]
    fn full_with_few_frames_falls_back() {
        let d = 5;
        let m = Moments {
            n: 3.0,
            var: DVector::from_element(d, 1.0),
            cov: Some(DMatrix::identity(d, d)),
        };
        let (c, notes) = estimate(CovarianceKind::Full, &m, &reg(d));
        assert!(matches!(
            notes[0].0,
            FallbackAction::FullToPpca { latent_dims: 2 }
        ));
        assert!(matches!(c, Covariance::Full(_)));
        let m = Moments {
            n: 1.0,
            var: DVector::from_element(d, 0.0),
            cov: Some(DMatrix::zeros(d, d)),
        };
        let (c, notes) = estimate(CovarianceKind::Full, &m, &reg(d));
        assert!(matches!(notes[0].0, FallbackAction::ToDiagonal));
        assert!(c.to_full(d)[(0, 0)] > 0.0);
    }
}
