//! Fit options: a builder with documented defaults, validated before any data is touched.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::{CovarianceKind, HmmError, Topology};

/// How initial parameters are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitMethod {
    /// The 2004 paper, exactly: K-means from random frames (<= 100 iterations), spherical
    /// covariance = squared distance to the nearest other mean, uniform start probabilities,
    /// transition frequency counts masked by the topology.
    Paper,
    /// k-means++ with restarts (best inertia), clusters ordered along their observed transitions
    /// for left-right/cyclic models, covariances from the clusters with floors, smoothed counts.
    Default,
}

impl fmt::Display for InitMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            InitMethod::Paper => "paper",
            InitMethod::Default => "default",
        })
    }
}

impl FromStr for InitMethod {
    type Err = HmmError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "paper" => Ok(InitMethod::Paper),
            "default" => Ok(InitMethod::Default),
            other => Err(HmmError::InvalidOption {
                name: "init",
                reason: format!("unknown initialiser `{other}` (expected paper|default)"),
            }),
        }
    }
}

/// Options of [`fit`](super::fit). Build with [`FitOptions::new`] and the chained setters; every
/// field documents its default. [`FitOptions::validate`] (called by `fit`) reports parameter errors
/// separately from fit errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    /// Number of hidden states (required, >= 1).
    pub n_states: usize,
    /// Covariance kind. Default: diagonal.
    pub covariance: CovarianceKind,
    /// Transition mask. Default: ergodic.
    pub topology: Topology,
    /// Initialiser. Default: [`InitMethod::Default`].
    pub init: InitMethod,
    /// Independent initialise-then-EM runs; the best final objective wins. Default 1.
    pub restarts: usize,
    /// Seed of every random step (ChaCha8). Default 0.
    pub seed: u64,
    /// Maximum EM iterations (M-steps) per restart. Default 100.
    pub max_iter: usize,
    /// Convergence: stop when the per-frame objective improves by less than
    /// `tol * max(1, |per-frame objective|)`. Default 1e-6.
    pub tol: f64,
    /// Per-dimension variance floor as a fraction of the global variance (HTK style). Default 0.01.
    pub variance_floor: f64,
    /// Absolute variance floor added to the relative one. Default 1e-6.
    pub variance_floor_abs: f64,
    /// Shrinkage of full (and PPCA sample) covariances toward their diagonal, in [0, 1]. Default 0
    /// (off: keeps EM exact); states with few frames fall back instead.
    pub shrinkage: f64,
    /// Dirichlet concentration of every allowed transition (1 = no prior). Default 1.
    pub transmat_prior: f64,
    /// Dirichlet concentration of every allowed start state (1 = no prior). Default 1.
    pub startprob_prior: f64,
    /// A state whose expected frame count is below this keeps its previous parameters. Default 1e-3.
    pub min_occupancy: f64,
    /// k-means++ restarts of the default initialiser. Default 5.
    pub kmeans_restarts: usize,
    /// Lloyd iterations of the initialisers (the paper's value is 100). Default 100.
    pub kmeans_max_iter: usize,
    /// Plain maximum-likelihood M-step: no floors, priors, shrinkage or occupancy fall-backs (for
    /// comparisons with other libraries). Default false.
    pub plain_ml: bool,
    /// Run the E-step in parallel over sequences (rayon; the reduction order is fixed, so the result
    /// does not depend on it). Default true.
    pub parallel: bool,
}

macro_rules! setter {
    ($(#[$doc:meta])* $name:ident: $ty:ty) => {
        $(#[$doc])*
        pub fn $name(mut self, value: $ty) -> Self {
            self.$name = value;
            self
        }
    };
}

impl FitOptions {
    /// Defaults for `n_states` states (see each field).
    pub fn new(n_states: usize) -> Self {
        FitOptions {
            n_states,
            covariance: CovarianceKind::Diagonal,
            topology: Topology::Ergodic,
            init: InitMethod::Default,
            restarts: 1,
            seed: 0,
            max_iter: 100,
            tol: 1e-6,
            variance_floor: 0.01,
            variance_floor_abs: 1e-6,
            shrinkage: 0.0,
            transmat_prior: 1.0,
            startprob_prior: 1.0,
            min_occupancy: 1e-3,
            kmeans_restarts: 5,
            kmeans_max_iter: 100,
            plain_ml: false,
            parallel: true,
        }
    }

    setter!(/// Covariance kind (default diagonal).
        covariance: CovarianceKind);
    setter!(/// Topology (default ergodic).
        topology: Topology);
    setter!(/// Initialiser (default [`InitMethod::Default`]).
        init: InitMethod);
    setter!(/// Number of restarts (default 1).
        restarts: usize);
    setter!(/// Seed (default 0).
        seed: u64);
    setter!(/// Maximum EM iterations (default 100).
        max_iter: usize);
    setter!(/// Relative per-frame tolerance (default 1e-6).
        tol: f64);
    setter!(/// Variance floor fraction (default 0.01).
        variance_floor: f64);
    setter!(/// Absolute variance floor (default 1e-6).
        variance_floor_abs: f64);
    setter!(/// Full-covariance shrinkage toward the diagonal (default 0).
        shrinkage: f64);
    setter!(/// Dirichlet transition concentration (default 1, no prior).
        transmat_prior: f64);
    setter!(/// Dirichlet start concentration (default 1, no prior).
        startprob_prior: f64);
    setter!(/// Minimum occupancy before a state keeps its parameters (default 1e-3).
        min_occupancy: f64);
    setter!(/// k-means++ restarts (default 5).
        kmeans_restarts: usize);
    setter!(/// Lloyd iterations (default 100).
        kmeans_max_iter: usize);
    setter!(/// Plain ML M-step (default false).
        plain_ml: bool);
    setter!(/// Parallel E-step (default true).
        parallel: bool);

    /// Check every option; returns the first offending one.
    pub fn validate(&self) -> Result<(), HmmError> {
        let bad =
            |name: &'static str, reason: String| Err(HmmError::InvalidOption { name, reason });
        let finite_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if self.n_states == 0 {
            return bad("n_states", "must be >= 1".into());
        }
        if self.restarts == 0 {
            return bad("restarts", "must be >= 1".into());
        }
        if self.kmeans_restarts == 0 {
            return bad("kmeans_restarts", "must be >= 1".into());
        }
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return bad("tol", format!("{} is not a positive number", self.tol));
        }
        if !finite_nonneg(self.variance_floor) {
            return bad(
                "variance_floor",
                format!("{} is not >= 0", self.variance_floor),
            );
        }
        if !finite_nonneg(self.variance_floor_abs) {
            return bad(
                "variance_floor_abs",
                format!("{} is not >= 0", self.variance_floor_abs),
            );
        }
        if !(finite_nonneg(self.shrinkage) && self.shrinkage <= 1.0) {
            return bad("shrinkage", format!("{} is not in [0, 1]", self.shrinkage));
        }
        if !(self.transmat_prior.is_finite() && self.transmat_prior >= 1.0) {
            return bad(
                "transmat_prior",
                format!("{} is not >= 1", self.transmat_prior),
            );
        }
        if !(self.startprob_prior.is_finite() && self.startprob_prior >= 1.0) {
            return bad(
                "startprob_prior",
                format!("{} is not >= 1", self.startprob_prior),
            );
        }
        if !finite_nonneg(self.min_occupancy) {
            return bad(
                "min_occupancy",
                format!("{} is not >= 0", self.min_occupancy),
            );
        }
        if let CovarianceKind::Ppca { latent_dims: 0 } = self.covariance {
            return bad(
                "covariance",
                "PPCA needs at least one latent dimension".into(),
            );
        }
        Ok(())
    }

    /// Whether the objective includes a log prior (a Dirichlet concentration above 1).
    pub fn has_priors(&self) -> bool {
        !self.plain_ml && (self.transmat_prior > 1.0 || self.startprob_prior > 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builder_and_validation() {
        let o = FitOptions::new(4)
            .topology(Topology::Cyclic)
            .seed(7)
            .max_iter(3);
        assert_eq!((o.n_states, o.seed, o.max_iter), (4, 7, 3));
        assert!(o.validate().is_ok());
        assert!(matches!(
            FitOptions::new(0).validate(),
            Err(HmmError::InvalidOption {
                name: "n_states",
                ..
            })
        ));
        assert!(FitOptions::new(2).tol(f64::NAN).validate().is_err());
        assert!(FitOptions::new(2).transmat_prior(0.5).validate().is_err());
        assert_eq!("paper".parse::<InitMethod>(), Ok(InitMethod::Paper));
    }
}
