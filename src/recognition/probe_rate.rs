//! Probes captured at another frame rate than the gallery's: the HMM's transitions count frames,
//! so a 30 Hz walk seen at 120 Hz would look four times too fast. The probe is resampled to the
//! rate the models were trained at before anything is measured.

use crate::mocap::{Motion, resample};
use crate::model::{ModelError, SubjectModel};
use std::borrow::Cow;

/// Rates closer than this (relative) count as equal.
const SAME_RATE: f64 = 1e-9;

/// The frame rate of a gallery's models: the first model's (CMU's 120 Hz for an empty gallery).
pub fn gallery_rate_hz(gallery: &[&SubjectModel]) -> f64 {
    gallery
        .first()
        .map_or(crate::mocap::CMU_FRAME_RATE_HZ, |m| m.frame_rate_hz())
}

/// `motion` at `rate_hz`, borrowed when it already is.
pub fn probe_at_rate(motion: &Motion, rate_hz: f64) -> Result<Cow<'_, Motion>, ModelError> {
    if (motion.frame_rate_hz - rate_hz).abs() <= SAME_RATE * rate_hz.abs() {
        return Ok(Cow::Borrowed(motion));
    }
    resample(motion, rate_hz)
        .map(Cow::Owned)
        .map_err(|e| ModelError::Invalid(format!("probe: {e}")))
}
