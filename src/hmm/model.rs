//! The fitted Gaussian HMM: validated parameters plus cached covariance factors (rebuilt on load).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::covariance::{Covariance, CovarianceKind};
use super::emission::Factor;
use super::repr::ModelRepr;
use super::{HmmError, Topology};

/// Tolerance on `sum(p) = 1` for probability vectors given to [`GaussianHmm::from_parts`].
const PROB_SUM_TOL: f64 = 1e-6;

/// A hidden Markov model with one Gaussian per state. Immutable once built; every constructor
/// validates the parameters and factorises the covariances.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "ModelRepr", into = "ModelRepr")]
pub struct GaussianHmm {
    pub(crate) startprob: DVector<f64>,
    pub(crate) transmat: DMatrix<f64>,
    pub(crate) topology: Topology,
    pub(crate) kind: CovarianceKind,
    /// d x S, one column per state.
    pub(crate) means: DMatrix<f64>,
    pub(crate) covariances: Vec<Covariance>,
    pub(crate) factors: Vec<Factor>,
}

fn invalid(reason: String) -> HmmError {
    HmmError::InvalidModel { reason }
}

/// Check a probability vector against a mask and renormalise it exactly.
fn checked_probabilities(
    what: &str,
    values: impl Iterator<Item = f64>,
    allowed: impl Fn(usize) -> bool,
) -> Result<Vec<f64>, HmmError> {
    let v: Vec<f64> = values.collect();
    for (i, &p) in v.iter().enumerate() {
        if !p.is_finite() || p < 0.0 {
            return Err(invalid(format!("{what}[{i}] = {p} is not a probability")));
        }
        if p > 0.0 && !allowed(i) {
            return Err(invalid(format!(
                "{what}[{i}] = {p} but the topology forbids it"
            )));
        }
    }
    let sum: f64 = v.iter().sum();
    if (sum - 1.0).abs() > PROB_SUM_TOL {
        return Err(invalid(format!("{what} sums to {sum}, not 1")));
    }
    Ok(v.into_iter().map(|p| p / sum).collect())
}

impl GaussianHmm {
    /// Build a model from its parameters: `startprob` (S), `transmat` (S x S, rows sum to 1, zero
    /// outside the topology's mask; a left-right model must start in state 0), one mean (d) and one
    /// covariance per state, all of the same kind. Probability vectors within 1e-6 of summing to 1 are
    /// renormalised.
    pub fn from_parts(
        startprob: DVector<f64>,
        transmat: DMatrix<f64>,
        topology: Topology,
        means: Vec<DVector<f64>>,
        covariances: Vec<Covariance>,
    ) -> Result<Self, HmmError> {
        let s = startprob.len();
        if s == 0 {
            return Err(invalid("no states".into()));
        }
        if transmat.shape() != (s, s) {
            return Err(invalid(format!(
                "transmat is {:?}, expected {s}x{s}",
                transmat.shape()
            )));
        }
        if means.len() != s || covariances.len() != s {
            return Err(invalid(format!(
                "{} means and {} covariances for {s} states",
                means.len(),
                covariances.len()
            )));
        }
        let d = means[0].len();
        if d == 0 {
            return Err(invalid("means have no features".into()));
        }
        let startprob = DVector::from_vec(checked_probabilities(
            "startprob",
            startprob.iter().copied(),
            |i| topology.allows_start(i),
        )?);
        let mut a = DMatrix::zeros(s, s);
        for i in 0..s {
            let row = checked_probabilities(
                &format!("transmat row {i}"),
                transmat.row(i).iter().copied(),
                |j| topology.allows(s, i, j),
            )?;
            for (j, p) in row.into_iter().enumerate() {
                a[(i, j)] = p;
            }
        }
        let mut m = DMatrix::zeros(d, s);
        for (j, mu) in means.iter().enumerate() {
            if mu.len() != d {
                return Err(invalid(format!(
                    "mean {j} has {} features, expected {d}",
                    mu.len()
                )));
            }
            if !mu.iter().all(|v| v.is_finite()) {
                return Err(invalid(format!("mean {j} has a non-finite entry")));
            }
            m.set_column(j, mu);
        }
        let kind = covariances[0].kind();
        let mut factors = Vec::with_capacity(s);
        for (j, c) in covariances.iter().enumerate() {
            if c.kind() != kind {
                return Err(invalid(format!(
                    "state {j} covariance is {}, state 0 is {kind}",
                    c.kind()
                )));
            }
            c.validate(j, d)?;
            factors.push(Factor::new(c, d, j)?);
        }
        Ok(GaussianHmm {
            startprob,
            transmat: a,
            topology,
            kind,
            means: m,
            covariances,
            factors,
        })
    }

    /// Number of hidden states S.
    pub fn n_states(&self) -> usize {
        self.startprob.len()
    }

    /// Number of features d per frame.
    pub fn n_features(&self) -> usize {
        self.means.nrows()
    }

    /// Start probabilities (S).
    pub fn startprob(&self) -> &DVector<f64> {
        &self.startprob
    }

    /// Transition matrix (S x S, row i = from state i).
    pub fn transmat(&self) -> &DMatrix<f64> {
        &self.transmat
    }

    /// The topology (transition mask) the model was built with.
    pub fn topology(&self) -> Topology {
        self.topology
    }

    /// The covariance kind shared by every state.
    pub fn covariance_kind(&self) -> CovarianceKind {
        self.kind
    }

    /// Mean of `state` (panics if `state >= n_states()`, like indexing).
    pub fn mean(&self, state: usize) -> DVector<f64> {
        self.means.column(state).into_owned()
    }

    /// All means, d x S (one column per state).
    pub fn means(&self) -> &DMatrix<f64> {
        &self.means
    }

    /// The dense d x d covariance of `state`, whatever its kind.
    pub fn covariance(&self, state: usize) -> DMatrix<f64> {
        self.covariances[state].to_full(self.n_features())
    }

    /// The covariance parameters of `state` in their natural form.
    pub fn covariance_params(&self, state: usize) -> &Covariance {
        &self.covariances[state]
    }

    /// Free parameters: start and transition entries allowed by the mask (minus one per row),
    /// S d means and the per-state covariance parameters.
    pub fn n_parameters(&self) -> usize {
        let (s, d) = (self.n_states(), self.n_features());
        self.topology.n_free_parameters(s) + s * d + s * self.kind.n_parameters(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_state() -> GaussianHmm {
        GaussianHmm::from_parts(
            DVector::from_vec(vec![0.5, 0.5]),
            DMatrix::from_row_slice(2, 2, &[0.9, 0.1, 0.2, 0.8]),
            Topology::Ergodic,
            vec![
                DVector::from_vec(vec![0.0, 1.0]),
                DVector::from_vec(vec![2.0, 3.0]),
            ],
            vec![Covariance::Diagonal(DVector::from_vec(vec![1.0, 2.0])); 2],
        )
        .unwrap()
    }

    #[test]
    fn rejects_inconsistent_parts() {
        let bad = GaussianHmm::from_parts(
            DVector::from_vec(vec![0.5, 0.6]),
            DMatrix::identity(2, 2),
            Topology::Ergodic,
            vec![DVector::zeros(2); 2],
            vec![Covariance::Spherical(1.0); 2],
        );
        assert!(matches!(bad, Err(HmmError::InvalidModel { .. })));
        let forbidden = GaussianHmm::from_parts(
            DVector::from_vec(vec![1.0, 0.0, 0.0]),
            DMatrix::from_element(3, 3, 1.0 / 3.0),
            Topology::Cyclic,
            vec![DVector::zeros(2); 3],
            vec![Covariance::Spherical(1.0); 3],
        );
        assert!(matches!(forbidden, Err(HmmError::InvalidModel { .. })));
        let npd = GaussianHmm::from_parts(
            DVector::from_vec(vec![1.0]),
            DMatrix::identity(1, 1),
            Topology::Ergodic,
            vec![DVector::zeros(2)],
            vec![Covariance::Full(DMatrix::from_row_slice(
                2,
                2,
                &[1.0, 2.0, 2.0, 1.0],
            ))],
        );
        assert!(matches!(npd, Err(HmmError::NotPositiveDefinite { .. })));
    }

    #[test]
    fn parameter_count_for_diag() {
        assert_eq!(two_state().n_parameters(), 1 + 2 + 4 + 4);
    }
}
