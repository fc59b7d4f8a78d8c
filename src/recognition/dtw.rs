//! Dynamic time warping between feature sequences: the 1-nearest-neighbour baseline.

use nalgebra::DMatrix;

/// DTW distance between two sequences (rows = frames) with Euclidean frame costs, normalised by
/// `rows(a) + rows(b)`. `band` limits |i·m/n − j| (Sakoe–Chiba) as a fraction of the longer length.
///
/// Returns `f64::INFINITY` when either sequence is empty or the widths differ.
pub fn dtw_distance(a: &DMatrix<f64>, b: &DMatrix<f64>, band: Option<f64>) -> f64 {
    let (n, m) = (a.nrows(), b.nrows());
    if n == 0 || m == 0 || a.ncols() != b.ncols() {
        return f64::INFINITY;
    }
    let at = a.transpose();
    let bt = b.transpose();
    let width = band.map(|fraction| ((fraction * n.max(m) as f64).ceil() as usize).max(1));
    let mut previous = vec![f64::INFINITY; m + 1];
    let mut current = vec![f64::INFINITY; m + 1];
    previous[0] = 0.0;
    for i in 1..=n {
        current.fill(f64::INFINITY);
        let centre = i * m / n;
        let (low, high) = match width {
            Some(w) => (centre.saturating_sub(w).max(1), (centre + w).min(m)),
            None => (1, m),
        };
        let row = at.column(i - 1);
        for j in low..=high {
            let cost = (row - bt.column(j - 1)).norm();
            let best = previous[j - 1].min(previous[j]).min(current[j - 1]);
            current[j] = cost + best;
        }
        std::mem::swap(&mut previous, &mut current);
    }
    previous[m] / (n + m) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_sequences_are_at_zero() {
        let a = DMatrix::from_fn(20, 3, |r, c| (r as f64 * 0.3 + c as f64).sin());
        assert_eq!(dtw_distance(&a, &a, Some(0.1)), 0.0);
    }

    #[test]
    fn a_time_stretched_copy_is_closer_than_a_different_signal() {
        let a = DMatrix::from_fn(40, 1, |r, _| (r as f64 * 0.2).sin());
        let stretched = DMatrix::from_fn(60, 1, |r, _| (r as f64 * 0.2 / 1.5).sin());
        let other = DMatrix::from_fn(40, 1, |r, _| (r as f64 * 0.2).cos() * 2.0);
        assert!(dtw_distance(&a, &stretched, Some(0.2)) < dtw_distance(&a, &other, Some(0.2)));
    }

    #[test]
    fn hand_computed_distance() {
        // a = [0, 1], b = [0, 0, 1]: path (0,0),(0,1),(1,2) costs 0; normalised 0.
        let a = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
        assert_eq!(dtw_distance(&a, &b, None), 0.0);
        // [0, 2] against [1]: both frames match 1 → cost 1 + 1 = 2, over 3 frames.
        let d = dtw_distance(
            &DMatrix::from_row_slice(2, 1, &[0.0, 2.0]),
            &DMatrix::from_row_slice(1, 1, &[1.0]),
            None,
        );
        assert!((d - 2.0 / 3.0).abs() < 1e-12, "{d}");
    }
}
