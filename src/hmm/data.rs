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
    let xt = transpose(x);
    // Fast check on the contiguous input (branch-free, so it vectorises); the error names the
    // first bad entry in frame order.
    if !x.as_slice().iter().fold(true, |ok, v| ok & v.is_finite())
        && let Some(pos) = xt.iter().position(|v| !v.is_finite())
    {
        return Err(HmmError::NonFinite {
            sequence,
            frame: pos / d,
            feature: pos % d,
            value: xt.as_slice()[pos],
        });
    }
    Ok(xt)
}

/// `x^T` by tiles of 8 frames: each frame's column of the output (d values) is filled while the
/// eight columns being written stay in L1, and the input is read in runs of 8 contiguous values
/// (nalgebra's element-wise `transpose` was slower than the emission kernels it feeds).
fn transpose(x: &DMatrix<f64>) -> DMatrix<f64> {
    const TILE: usize = 8;
    let (t_len, d) = x.shape();
    let src = x.as_slice();
    let mut out = vec![0.0f64; t_len * d];
    let mut t0 = 0;
    while t0 < t_len {
        let t1 = (t0 + TILE).min(t_len);
        for k in 0..d {
            let col = &src[k * t_len + t0..k * t_len + t1];
            for (dt, &v) in col.iter().enumerate() {
                out[(t0 + dt) * d + k] = v;
            }
        }
        t0 = t1;
    }
    DMatrix::from_vec(d, t_len, out)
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
