//! Input checking and the internal layout: frames as columns (d x T), the cache-friendly way for
//! column-major nalgebra.

use nalgebra::DMatrix;

use super::HmmError;

/// Validate one T x d observation matrix and return it as d x T.
pub(crate) fn frames_as_columns(
    x: &DMatrix<f64>,
    d: usize,
    sequence: usize,
) -> Result<DMatrix<f64>, HmmError> {
    if x.nrows() == 0 {
        return Err(HmmError::EmptySequence { sequence });
    }
    if x.ncols() != d {
        return Err(HmmError::DimensionMismatch {
            sequence,
            expected: d,
            found: x.ncols(),
        });
    }
    let xt = x.transpose();
    if let Some(pos) = xt.iter().position(|v| !v.is_finite()) {
        return Err(HmmError::NonFinite {
            sequence,
            frame: pos / d,
            feature: pos % d,
            value: xt.as_slice()[pos],
        });
    }
    Ok(xt)
}

/// Validate a set of sequences that must share their number of features (the first one's unless
/// `d` is given).
pub(crate) fn all_frames_as_columns(
    sequences: &[DMatrix<f64>],
    d: Option<usize>,
) -> Result<Vec<DMatrix<f64>>, HmmError> {
    let first = sequences.first().ok_or(HmmError::NoSequences)?;
    let d = d.unwrap_or(first.ncols());
    if d == 0 {
        return Err(HmmError::DimensionMismatch {
            sequence: 0,
            expected: 1,
            found: 0,
        });
    }
    sequences
        .iter()
        .enumerate()
        .map(|(i, x)| frames_as_columns(x, d, i))
        .collect()
}
