//! The M-step: masked Dirichlet-MAP probabilities (never a zero row) and per-state Gaussians.

use nalgebra::{DMatrix, DVector};

use super::HmmError;
use super::covariance::Covariance;
use super::estimate::{Moments, Note, Regularisation, estimate};
use super::model::GaussianHmm;
use super::stats::Stats;

/// M-step settings.
#[derive(Debug, Clone)]
pub(crate) struct MStepSettings {
    pub reg: Regularisation,
    pub transmat_prior: f64,
    pub startprob_prior: f64,
    pub min_occupancy: f64,
}

/// `max(alpha - 1 + n, 0)` over the allowed entries, normalised; `None` if there is no mass.
fn map_row(counts: impl Iterator<Item = (bool, f64)>, alpha: f64) -> Option<Vec<f64>> {
    let v: Vec<f64> = counts
        .map(|(allowed, n)| {
            if allowed {
                (alpha - 1.0 + n).max(0.0)
            } else {
                0.0
            }
        })
        .collect();
    let sum: f64 = v.iter().sum();
    (sum > 0.0 && sum.is_finite()).then(|| v.into_iter().map(|x| x / sum).collect())
}

/// New parameters from the statistics; notes are `(state, note)` pairs for the report.
pub(crate) fn m_step(
    model: &GaussianHmm,
    stats: &Stats,
    set: &MStepSettings,
) -> Result<(GaussianHmm, Vec<(usize, Note)>), HmmError> {
    let s = model.n_states();
    let d = model.n_features();
    let topo = model.topology;
    let startprob = match map_row(
        (0..s).map(|i| (topo.allows_start(i), stats.start[i])),
        set.startprob_prior,
    ) {
        Some(v) => DVector::from_vec(v),
        None => model.startprob.clone(),
    };
    let mut transmat = model.transmat.clone();
    for i in 0..s {
        if let Some(row) = map_row(
            (0..s).map(|j| (topo.allows(s, i, j), stats.trans[(i, j)])),
            set.transmat_prior,
        ) {
            for (j, p) in row.into_iter().enumerate() {
                transmat[(i, j)] = p;
            }
        }
    }
    let mut means = Vec::with_capacity(s);
    let mut covs: Vec<Covariance> = Vec::with_capacity(s);
    let mut notes = Vec::new();
    for j in 0..s {
        let n = stats.occupancy[j];
        let old_mean = model.means.column(j);
        if !(n > set.min_occupancy && n.is_finite()) {
            notes.push((
                j,
                (
                    super::report::FallbackAction::KeptPrevious,
                    format!("occupancy {n:.3e} frames <= {:.3e}", set.min_occupancy),
                ),
            ));
            means.push(old_mean.into_owned());
            covs.push(model.covariances[j].clone());
            continue;
        }
        let delta: DVector<f64> = stats.first.column(j) / n;
        means.push(old_mean + &delta);
        let var = DVector::from_fn(d, |k, _| {
            stats.second_diag[(k, j)] / n - delta[k] * delta[k]
        });
        let cov = stats.second_full.get(j).map(|m2| {
            let mut c: DMatrix<f64> = m2 / n;
            c.ger(-1.0, &delta, &delta, 1.0);
            c
        });
        let (c, state_notes) = estimate(model.kind, &Moments { n, var, cov }, &set.reg);
        notes.extend(state_notes.into_iter().map(|nt| (j, nt)));
        covs.push(c);
    }
    let new = GaussianHmm::from_parts(startprob, transmat, topo, means, covs)?;
    Ok((new, notes))
}

/// Dirichlet log prior (up to its constant) of the start and transition probabilities.
pub(crate) fn log_prior(model: &GaussianHmm, set: &MStepSettings) -> f64 {
    let s = model.n_states();
    let mut lp = 0.0;
    if set.startprob_prior > 1.0 {
        for i in 0..s {
            if model.topology.allows_start(i) {
                lp += (set.startprob_prior - 1.0) * model.startprob[i].ln();
            }
        }
    }
    if set.transmat_prior > 1.0 {
        for i in 0..s {
            for j in 0..s {
                if model.topology.allows(s, i, j) {
                    lp += (set.transmat_prior - 1.0) * model.transmat[(i, j)].ln();
                }
            }
        }
    }
    lp
}
