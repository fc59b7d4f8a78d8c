//! K-means on frames (d x N, frames as columns): random-frame and k-means++ seeding, Lloyd iterations.
//! Deterministic for a seeded RNG: fixed summation order, ties go to the lowest index.

use nalgebra::DMatrix;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::emission::squared_distance;

/// Result of Lloyd's algorithm.
#[derive(Debug, Clone)]
pub(crate) struct Clustering {
    /// d x k.
    pub centres: DMatrix<f64>,
    /// Cluster of every frame.
    pub labels: Vec<usize>,
    /// Sum of squared distances to the assigned centres.
    pub inertia: f64,
}

fn frame(data: &DMatrix<f64>, i: usize) -> &[f64] {
    let d = data.nrows();
    &data.as_slice()[i * d..(i + 1) * d]
}

/// `k` distinct random frames as centres (partial Fisher-Yates).
pub(crate) fn random_frames(data: &DMatrix<f64>, k: usize, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
    let n = data.ncols();
    let mut idx: Vec<usize> = (0..n).collect();
    let mut centres = DMatrix::zeros(data.nrows(), k);
    for c in 0..k.min(n) {
        let r = rng.random_range(c..n);
        idx.swap(c, r);
        centres.column_mut(c).copy_from_slice(frame(data, idx[c]));
    }
    centres
}

/// k-means++ seeding: the first centre uniformly, then each next frame with probability
/// proportional to its squared distance to the nearest chosen centre.
pub(crate) fn kmeans_plus_plus(
    data: &DMatrix<f64>,
    k: usize,
    rng: &mut ChaCha8Rng,
) -> DMatrix<f64> {
    let n = data.ncols();
    let mut centres = DMatrix::zeros(data.nrows(), k);
    if n == 0 || k == 0 {
        return centres;
    }
    let first = rng.random_range(0..n);
    centres.column_mut(0).copy_from_slice(frame(data, first));
    let mut dist: Vec<f64> = (0..n)
        .map(|i| squared_distance(frame(data, i), frame(data, first)))
        .collect();
    for c in 1..k {
        let total: f64 = dist.iter().sum();
        let pick = if total > 0.0 && total.is_finite() {
            let u = rng.random::<f64>() * total;
            let mut acc = 0.0;
            let mut pick = n - 1;
            for (i, &w) in dist.iter().enumerate() {
                acc += w;
                if u < acc && w > 0.0 {
                    pick = i;
                    break;
                }
            }
            pick
        } else {
            rng.random_range(0..n)
        };
        centres.column_mut(c).copy_from_slice(frame(data, pick));
        for (i, di) in dist.iter_mut().enumerate() {
            let v = squared_distance(frame(data, i), frame(data, pick));
            if v < *di {
                *di = v;
            }
        }
    }
    centres
}

fn assign(
    data: &DMatrix<f64>,
    centres: &DMatrix<f64>,
    labels: &mut [usize],
    dists: &mut [f64],
) -> bool {
    let k = centres.ncols();
    let mut changed = false;
    for i in 0..data.ncols() {
        let x = frame(data, i);
        let mut best = f64::INFINITY;
        let mut arg = 0;
        for c in 0..k {
            let v = squared_distance(x, frame(centres, c));
            if v < best {
                best = v;
                arg = c;
            }
        }
        if labels[i] != arg {
            changed = true;
            labels[i] = arg;
        }
        dists[i] = best;
    }
    changed
}

/// Lloyd iterations from `centres` until the labels stop changing or `max_iter` updates are done.
/// An empty cluster keeps its centre (`reseed_empty = false`, the paper) or moves to the frame
/// farthest from its centre.
pub(crate) fn lloyd(
    data: &DMatrix<f64>,
    mut centres: DMatrix<f64>,
    max_iter: usize,
    reseed_empty: bool,
) -> Clustering {
    let (d, n) = data.shape();
    let k = centres.ncols();
    let mut labels = vec![usize::MAX; n];
    let mut dists = vec![0.0; n];
    assign(data, &centres, &mut labels, &mut dists);
    for _ in 0..max_iter {
        let mut sums = DMatrix::<f64>::zeros(d, k);
        let mut counts = vec![0usize; k];
        for i in 0..n {
            let c = labels[i];
            counts[c] += 1;
            let col = &mut sums.as_mut_slice()[c * d..(c + 1) * d];
            for (s, x) in col.iter_mut().zip(frame(data, i)) {
                *s += x;
            }
        }
        for c in 0..k {
            if counts[c] > 0 {
                let inv = 1.0 / counts[c] as f64;
                for r in 0..d {
                    centres[(r, c)] = sums[(r, c)] * inv;
                }
            } else if reseed_empty {
                let mut far = 0;
                for i in 1..n {
                    if dists[i] > dists[far] {
                        far = i;
                    }
                }
                centres.column_mut(c).copy_from_slice(frame(data, far));
                dists[far] = 0.0;
            }
        }
        if !assign(data, &centres, &mut labels, &mut dists) {
            break;
        }
    }
    let inertia = dists.iter().sum();
    Clustering {
        centres,
        labels,
        inertia,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn separates_two_blobs() {
        let data = DMatrix::from_fn(2, 40, |r, i| {
            if i < 20 {
                r as f64 + 0.01 * i as f64
            } else {
                10.0 + 0.01 * i as f64
            }
        });
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let c = lloyd(&data, kmeans_plus_plus(&data, 2, &mut rng), 100, true);
        assert!(c.labels[..20].iter().all(|&l| l == c.labels[0]));
        assert!(c.labels[20..].iter().all(|&l| l == c.labels[20]));
        assert_ne!(c.labels[0], c.labels[20]);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let r = random_frames(&data, 2, &mut rng);
        assert_eq!(r.ncols(), 2);
    }
}
