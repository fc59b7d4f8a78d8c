//! Probes with frozen joints: a channel that holds one value through the whole probe while the
//! model saw it move (a marker lost and held, or written as zeros) says nothing about the gait, and
//! a held value far from the subject's pose would otherwise outweigh every channel that moves. Such
//! channels are scored at the model's mean pose, which makes their contribution about what the
//! training walks gave them, for every model alike.

use super::error::ModelError;
use super::subject_model::SubjectModel;
use nalgebra::DMatrix;
use std::borrow::Cow;

/// A channel whose values span less than this (degrees) over the probe is frozen.
pub const FROZEN_RANGE_DEG: f64 = 1e-6;

/// Channels of `raw` (rows = frames) that hold one value throughout; none for a single frame.
pub fn frozen_channels(raw: &DMatrix<f64>) -> Vec<usize> {
    if raw.nrows() < 2 {
        return Vec::new();
    }
    raw.column_iter()
        .enumerate()
        .filter(|(_, column)| column.max() - column.min() < FROZEN_RANGE_DEG)
        .map(|(c, _)| c)
        .collect()
}

impl SubjectModel {
    /// Whether the model saw channel `c` move in training (its scale is above the floor that
    /// near-constant channels get).
    pub(crate) fn moves(&self, c: usize) -> bool {
        self.normalisation
            .scale
            .get(c)
            .is_some_and(|&s| s > self.config.min_scale_deg * (1.0 + 1e-9))
    }

    /// The probe with each frozen channel that this model saw move set to the model's mean pose.
    pub fn thaw<'a>(&self, raw: &'a DMatrix<f64>) -> Cow<'a, DMatrix<f64>> {
        let frozen: Vec<usize> = frozen_channels(raw)
            .into_iter()
            .filter(|&c| self.moves(c) && c < self.normalisation.mean.len())
            .collect();
        if frozen.is_empty() {
            return Cow::Borrowed(raw);
        }
        let mut thawed = raw.clone();
        for c in frozen {
            thawed.column_mut(c).fill(self.normalisation.mean[c]);
        }
        Cow::Owned(thawed)
    }

    /// Per-frame log-likelihoods of a probe ([`SubjectModel::frame_log_likelihoods`] after
    /// [`SubjectModel::thaw`]).
    pub fn probe_log_likelihoods(&self, raw: &DMatrix<f64>) -> Result<Vec<f64>, ModelError> {
        self.frame_log_likelihoods(&self.thaw(raw))
    }
}
