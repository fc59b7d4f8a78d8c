//! The fit report: objective history, convergence, occupancies, fall-backs and restarts.

use serde::{Deserialize, Serialize};

/// What `log_likelihood_history` measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Total log-likelihood of the training sequences (no priors).
    LogLikelihood,
    /// Log-likelihood plus the Dirichlet log prior of start and transition probabilities (up to a
    /// constant), used when a concentration above 1 is set.
    LogPosterior,
}

/// Why EM stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The relative per-frame improvement fell below `tol`.
    Converged,
    /// `max_iter` M-steps were done.
    MaxIter,
    /// The objective decreased three times in a row (best parameters kept).
    Diverging,
    /// The objective became non-finite (best parameters kept).
    NonFinite,
}

/// What a state did instead of a regular M-step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FallbackAction {
    /// Full covariance estimated as PPCA with this many latent dimensions.
    FullToPpca {
        /// Latent dimensions used.
        latent_dims: usize,
    },
    /// Full (or PPCA) covariance estimated as diagonal.
    ToDiagonal,
    /// PPCA loadings set to zero (spherical).
    PpcaToSpherical,
    /// The state kept its previous mean and covariance.
    KeptPrevious,
    /// Jitter added to the diagonal so the Cholesky factorisation succeeds.
    Jitter {
        /// Absolute amount added to every diagonal entry.
        amount: f64,
    },
}

/// One fall-back taken during a fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fallback {
    /// Restart index.
    pub restart: usize,
    /// EM iteration (M-step number, 1-based; 0 = initialisation).
    pub iteration: usize,
    /// State index.
    pub state: usize,
    /// What was done.
    pub action: FallbackAction,
    /// Why.
    pub reason: String,
}

/// A decrease of the objective between consecutive iterations (a diagnostic, not convergence).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Decrease {
    /// Index into `log_likelihood_history` of the lower value.
    pub iteration: usize,
    /// Previous objective.
    pub previous: f64,
    /// New, lower objective.
    pub current: f64,
}

/// Summary of one restart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RestartReport {
    /// Restart index.
    pub restart: usize,
    /// Seed of this restart's RNG.
    pub seed: u64,
    /// Best objective reached (the parameters kept).
    pub final_objective: f64,
    /// M-steps done.
    pub iterations: usize,
    /// Whether it converged.
    pub converged: bool,
    /// Why it stopped.
    pub stop_reason: StopReason,
}

/// Everything `fit` knows about how the fit went. Fields other than `restarts` describe the chosen
/// restart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// What the history measures.
    pub objective: Objective,
    /// Objective of the parameters after 0, 1, 2, ... M-steps (index 0 = initial parameters).
    pub log_likelihood_history: Vec<f64>,
    /// M-steps done.
    pub iterations: usize,
    /// Whether EM converged.
    pub converged: bool,
    /// Why EM stopped.
    pub stop_reason: StopReason,
    /// Objective of the returned parameters (the best seen).
    pub best_objective: f64,
    /// Expected number of frames per state under the returned parameters.
    pub state_occupancy: Vec<f64>,
    /// Fall-backs taken (all restarts).
    pub fallbacks: Vec<Fallback>,
    /// Decreases of the objective (chosen restart).
    pub decreases: Vec<Decrease>,
    /// One entry per restart.
    pub restarts: Vec<RestartReport>,
    /// Index of the restart whose parameters were returned.
    pub chosen_restart: usize,
    /// Wall-clock time of the whole fit.
    pub elapsed_ms: f64,
    /// Total training frames.
    pub n_frames: usize,
    /// Number of training sequences.
    pub n_sequences: usize,
}
