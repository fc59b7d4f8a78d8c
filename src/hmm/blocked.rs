//! Matrix products that skip known structure, by row blocks: a lower-triangular factor times a
//! matrix (the blocks above the diagonal are zeros) and `R R^T` (the blocks above the diagonal
//! mirror those below). For 56 features and blocks of 16 rows each does 63% of a full product.

use nalgebra::DMatrix;

/// Rows per block: large enough for the matrix kernel to run at speed, small enough to skip most
/// of the structured half.
const BLOCK: usize = 16;

/// `l * r` for a lower-triangular `l` (d x d, zeros above the diagonal, as the inverse Cholesky
/// factor from a triangular solve has exactly): the blocks above the diagonal blocks are skipped.
pub(crate) fn lower_triangular_times(l: &DMatrix<f64>, r: &DMatrix<f64>) -> DMatrix<f64> {
    let d = l.nrows();
    let mut y = DMatrix::zeros(d, r.ncols());
    for i0 in (0..d).step_by(BLOCK) {
        let h = BLOCK.min(d - i0);
        let i1 = i0 + h;
        y.rows_mut(i0, h)
            .gemm(1.0, &l.view((i0, 0), (h, i1)), &r.rows(0, i1), 0.0);
    }
    y
}

/// `r * rt` where `rt` is `r` transposed (d x T and T x d): the row blocks up to the diagonal,
/// the rest mirrored, so the result is exactly symmetric outside the diagonal blocks.
pub(crate) fn symmetric_product(r: &DMatrix<f64>, rt: &DMatrix<f64>) -> DMatrix<f64> {
    let d = r.nrows();
    let mut c = DMatrix::zeros(d, d);
    for i0 in (0..d).step_by(BLOCK) {
        let h = BLOCK.min(d - i0);
        let i1 = i0 + h;
        c.view_mut((i0, 0), (h, i1))
            .gemm(1.0, &r.rows(i0, h), &rt.columns(0, i1), 0.0);
    }
    for i0 in (0..d).step_by(BLOCK) {
        let i1 = (i0 + BLOCK).min(d);
        for j in i1..d {
            for i in i0..i1 {
                c[(i, j)] = c[(j, i)];
            }
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &DMatrix<f64>, b: &DMatrix<f64>) {
        let scale = b.amax().max(1.0);
        assert!((a - b).amax() <= 1e-12 * scale, "{}", (a - b).amax());
    }

    #[test]
    fn products_equal_the_dense_ones() {
        for d in [1, 5, 16, 17, 56] {
            let t = 37;
            let full = DMatrix::from_fn(d, d, |i, j| ((i * 7 + j * 3) as f64 * 0.31).sin());
            let l = full.lower_triangle();
            let r = DMatrix::from_fn(d, t, |i, j| ((i * 5 + j * 11) as f64 * 0.17).cos() * 3.0);
            close(&lower_triangular_times(&l, &r), &(&l * &r));
            let rt = r.transpose();
            let c = symmetric_product(&r, &rt);
            close(&c, &(&r * &rt));
            for i in 0..d {
                for j in (i / BLOCK + 1) * BLOCK..d {
                    assert_eq!(c[(i, j)].to_bits(), c[(j, i)].to_bits(), "d {d}");
                }
            }
        }
    }
}
