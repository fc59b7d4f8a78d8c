//! Topologies as masks of allowed transitions (and allowed start states) that training preserves.

use std::fmt;
use std::str::FromStr;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::HmmError;

/// Which transitions a model may use. Entries outside the mask are structural zeros: never
/// initialised, never re-estimated, not counted as parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Topology {
    /// Every transition allowed; any start state.
    Ergodic,
    /// State i -> i or i+1 (the last state is absorbing); starts in state 0 only.
    LeftRight,
    /// State i -> i or i+1, last -> first (a cycle, e.g. a gait cycle); any start state.
    Cyclic,
}

impl Topology {
    /// `mask[(i, j)]` is true when the transition i -> j is allowed.
    pub fn transition_mask(self, n_states: usize) -> DMatrix<bool> {
        DMatrix::from_fn(n_states, n_states, |i, j| self.allows(n_states, i, j))
    }

    /// Whether i -> j is allowed among `n_states` states.
    pub fn allows(self, n_states: usize, i: usize, j: usize) -> bool {
        match self {
            Topology::Ergodic => true,
            Topology::LeftRight => j == i || j == i + 1,
            Topology::Cyclic => j == i || j == (i + 1) % n_states.max(1),
        }
    }

    /// Whether a sequence may start in `state`.
    pub fn allows_start(self, state: usize) -> bool {
        match self {
            Topology::LeftRight => state == 0,
            Topology::Ergodic | Topology::Cyclic => true,
        }
    }

    /// Whether training needs at least one frame per state.
    pub fn needs_frame_per_state(self) -> bool {
        !matches!(self, Topology::Ergodic)
    }

    /// The start mask as a vector of booleans.
    pub fn start_mask(self, n_states: usize) -> DVector<bool> {
        DVector::from_fn(n_states, |i, _| self.allows_start(i))
    }

    /// Uniform probabilities over the allowed entries of row `i` (the default for a row with no mass).
    pub fn default_row(self, n_states: usize, i: usize) -> Vec<f64> {
        let allowed: Vec<bool> = (0..n_states).map(|j| self.allows(n_states, i, j)).collect();
        let count = allowed.iter().filter(|&&a| a).count().max(1) as f64;
        allowed
            .iter()
            .map(|&a| if a { 1.0 / count } else { 0.0 })
            .collect()
    }

    /// Uniform start probabilities over the allowed start states.
    pub fn default_startprob(self, n_states: usize) -> DVector<f64> {
        let count = (0..n_states)
            .filter(|&i| self.allows_start(i))
            .count()
            .max(1) as f64;
        DVector::from_fn(n_states, |i, _| {
            if self.allows_start(i) {
                1.0 / count
            } else {
                0.0
            }
        })
    }

    /// Apply the mask to a matrix of non-negative weights and normalise every row; a row with no
    /// allowed mass becomes [`Topology::default_row`].
    pub fn mask_and_normalise(self, weights: &DMatrix<f64>) -> DMatrix<f64> {
        let n = weights.nrows();
        let mut out = DMatrix::zeros(n, n);
        for i in 0..n {
            let mut sum = 0.0;
            for j in 0..n {
                if self.allows(n, i, j) && weights[(i, j)] > 0.0 && weights[(i, j)].is_finite() {
                    out[(i, j)] = weights[(i, j)];
                    sum += weights[(i, j)];
                }
            }
            if sum > 0.0 {
                for j in 0..n {
                    out[(i, j)] /= sum;
                }
            } else {
                for (j, p) in self.default_row(n, i).into_iter().enumerate() {
                    out[(i, j)] = p;
                }
            }
        }
        out
    }

    /// Free parameters of the start vector and transition matrix under this mask.
    pub fn n_free_parameters(self, n_states: usize) -> usize {
        let starts = (0..n_states).filter(|&i| self.allows_start(i)).count();
        let mut free = starts.saturating_sub(1);
        for i in 0..n_states {
            let allowed = (0..n_states)
                .filter(|&j| self.allows(n_states, i, j))
                .count();
            free += allowed.saturating_sub(1);
        }
        free
    }
}

impl fmt::Display for Topology {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Topology::Ergodic => "ergodic",
            Topology::LeftRight => "left-right",
            Topology::Cyclic => "cyclic",
        })
    }
}

impl FromStr for Topology {
    type Err = HmmError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "ergodic" => Ok(Topology::Ergodic),
            "left-right" | "leftright" | "left_right" => Ok(Topology::LeftRight),
            "cyclic" => Ok(Topology::Cyclic),
            other => Err(HmmError::InvalidOption {
                name: "topology",
                reason: format!("unknown topology `{other}` (expected ergodic|left-right|cyclic)"),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cyclic_mask_wraps_around() {
        let m = Topology::Cyclic.transition_mask(4);
        assert!(m[(3, 0)] && m[(3, 3)] && m[(0, 1)] && !m[(0, 2)] && !m[(1, 0)]);
        let m = Topology::LeftRight.transition_mask(4);
        assert!(!m[(3, 0)] && m[(3, 3)]);
    }

    #[test]
    fn empty_rows_get_the_default() {
        let w = DMatrix::from_row_slice(3, 3, &[0.0, 0.0, 5.0, 1.0, 3.0, 0.0, 0.0, 0.0, 0.0]);
        let a = Topology::Cyclic.mask_and_normalise(&w);
        assert_eq!(
            a.row(0).iter().copied().collect::<Vec<_>>(),
            vec![0.5, 0.5, 0.0]
        );
        assert_eq!(a[(1, 1)], 1.0);
        assert_eq!(a[(2, 0)], 0.5);
    }

    #[test]
    fn parse_and_count() {
        assert_eq!("left-right".parse::<Topology>(), Ok(Topology::LeftRight));
        assert!("sideways".parse::<Topology>().is_err());
        assert_eq!(Topology::Ergodic.n_free_parameters(3), 2 + 6);
        assert_eq!(Topology::Cyclic.n_free_parameters(4), 3 + 4);
        assert_eq!(Topology::LeftRight.n_free_parameters(4), 3);
    }
}
