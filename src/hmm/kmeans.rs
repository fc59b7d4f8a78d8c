//! K-means on frames (d x N, frames as columns): random-frame and k-means++ seeding, Lloyd
//! iterations. Deterministic for a seeded RNG: fixed summation order, ties go to the lowest index.
//!
//! Lloyd's assignment step skips the frames whose nearest centre cannot have changed (Hamerly's
//! bounds: an upper bound on the distance to the assigned centre, a lower bound on the distance to
//! every other one, both moved by how far the centres moved). A frame is skipped only when its
//! bounds clear the decision by a margin far above rounding, so the labels, centres and inertia are
//! exactly those of the plain algorithm that measures every distance.

use nalgebra::DMatrix;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::distance::{Isa, sq_dist_with, sq_dists_with};

/// Skip margin of the bounds as a fraction of the data's diameter: distance errors are about
/// 1e-14 of it, and a gap of 2e-6 diameters separates squared distances by 4e-12 diameters^2,
/// far above their rounding (about 6e-15 diameters^2 for 56 features).
const MARGIN: f64 = 1e-6;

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

/// Frames prepared for clustering: the instruction set and the bounds' skip margin, computed once
/// and shared by every seeding and Lloyd run of a fit.
pub(crate) struct Frames<'a> {
    data: &'a DMatrix<f64>,
    isa: Isa,
    margin: f64,
}

impl<'a> Frames<'a> {
    pub(crate) fn new(data: &'a DMatrix<f64>) -> Self {
        let isa = Isa::detect();
        // Every centre is a frame or a mean of frames, so every distance is at most the diameter
        // of the data, which is at most twice the largest distance from the first frame.
        let radius = match data.ncols() {
            0 => 0.0,
            n => {
                let first = frame(data, 0);
                (1..n)
                    .map(|i| sq_dist_with(isa, frame(data, i), first))
                    .fold(0.0f64, f64::max)
                    .sqrt()
            }
        };
        Frames {
            data,
            isa,
            margin: MARGIN * 2.0 * radius,
        }
    }

    fn dist(&self, i: usize, centre: &[f64]) -> f64 {
        sq_dist_with(self.isa, frame(self.data, i), centre)
    }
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
pub(crate) fn kmeans_plus_plus(f: &Frames, k: usize, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
    let data = f.data;
    let n = data.ncols();
    let mut centres = DMatrix::zeros(data.nrows(), k);
    if n == 0 || k == 0 {
        return centres;
    }
    let first = rng.random_range(0..n);
    centres.column_mut(0).copy_from_slice(frame(data, first));
    let mut dist: Vec<f64> = (0..n).map(|i| f.dist(i, frame(data, first))).collect();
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
            let v = f.dist(i, frame(data, pick));
            if v < *di {
                *di = v;
            }
        }
    }
    centres
}

/// Nearest centre (first of equals) and its squared distance.
fn nearest(sq: &[f64]) -> (usize, f64) {
    let mut best = f64::INFINITY;
    let mut arg = 0;
    for (c, &v) in sq.iter().enumerate() {
        if v < best {
            best = v;
            arg = c;
        }
    }
    (arg, best)
}

/// Labels and Elkan's bounds (Euclidean, not squared) of every frame: an upper bound on the
/// distance to its centre and a lower bound on the distance to every centre (k per frame).
struct Assignment {
    k: usize,
    labels: Vec<usize>,
    upper: Vec<f64>,
    lower: Vec<f64>,
}

impl Assignment {
    /// Every distance measured.
    fn exact(f: &Frames, centres: &DMatrix<f64>) -> Self {
        let n = f.data.ncols();
        let k = centres.ncols();
        let mut a = Assignment {
            k,
            labels: vec![0; n],
            upper: vec![0.0; n],
            lower: vec![0.0; n * k],
        };
        let mut sq = vec![0.0; k];
        for i in 0..n {
            sq_dists_with(f.isa, frame(f.data, i), centres.as_slice(), &mut sq);
            let (arg, best) = nearest(&sq);
            a.labels[i] = arg;
            a.upper[i] = best.sqrt();
            for (l, v) in a.lower[i * k..(i + 1) * k].iter_mut().zip(&sq) {
                *l = v.sqrt();
            }
        }
        a
    }

    /// Squared distance of every frame to its centre.
    fn distances(&self, f: &Frames, centres: &DMatrix<f64>) -> Vec<f64> {
        (0..f.data.ncols())
            .map(|i| f.dist(i, frame(centres, self.labels[i])))
            .collect()
    }

    /// Reassign after the centres moved from `old` to `centres`; whether any label changed. A
    /// centre is measured only if the bounds cannot rule it out with the margin to spare, and the
    /// nearest of the measured ones (first of equals) is the one every distance would give.
    fn update(&mut self, f: &Frames, old: &DMatrix<f64>, centres: &DMatrix<f64>) -> bool {
        let k = self.k;
        let moved: Vec<f64> = (0..k)
            .map(|c| sq_dist_with(f.isa, frame(old, c), frame(centres, c)).sqrt())
            .collect();
        if moved.iter().all(|&p| p == 0.0) {
            return false;
        }
        // Half the distance between every pair of centres, and from each to its nearest other.
        let mut half = vec![f64::INFINITY; k * k];
        for a in 0..k {
            for b in 0..a {
                let h = 0.5 * sq_dist_with(f.isa, frame(centres, a), frame(centres, b)).sqrt();
                half[a * k + b] = h;
                half[b * k + a] = h;
            }
        }
        let nearest_half: Vec<f64> = half
            .chunks_exact(k)
            .map(|row| row.iter().copied().fold(f64::INFINITY, f64::min))
            .collect();
        let clear = 2.0 * f.margin;
        let mut changed = false;
        let mut sq = vec![f64::INFINITY; k];
        for i in 0..self.labels.len() {
            let a = self.labels[i];
            let lower = &mut self.lower[i * k..(i + 1) * k];
            for (l, p) in lower.iter_mut().zip(&moved) {
                *l -= p;
            }
            let mut upper = self.upper[i] + moved[a];
            self.upper[i] = upper;
            if upper + clear < nearest_half[a] {
                continue;
            }
            let open = |c: usize, upper: f64, lower: &[f64]| {
                c != a && upper + clear >= lower[c].max(half[a * k + c])
            };
            if !(0..k).any(|c| open(c, upper, lower)) {
                continue;
            }
            let x = frame(f.data, i);
            sq[a] = sq_dist_with(f.isa, x, frame(centres, a));
            upper = sq[a].sqrt();
            lower[a] = upper;
            let mut best = a;
            for c in 0..k {
                if open(c, upper, lower) {
                    sq[c] = sq_dist_with(f.isa, x, frame(centres, c));
                    lower[c] = sq[c].sqrt();
                    if sq[c] < sq[best] || (sq[c] == sq[best] && c < best) {
                        best = c;
                    }
                }
            }
            self.upper[i] = sq[best].sqrt();
            if best != a {
                self.labels[i] = best;
                changed = true;
            }
        }
        changed
    }
}

/// Sum and count of the frames of every cluster, each sum in frame order (d x k, column-major).
pub(crate) fn cluster_sums(
    isa: Isa,
    data: &DMatrix<f64>,
    labels: &[usize],
    k: usize,
) -> (Vec<f64>, Vec<usize>) {
    #[inline(always)]
    fn body(xs: &[f64], d: usize, labels: &[usize], sums: &mut [f64], counts: &mut [usize]) {
        for (x, &c) in xs.chunks_exact(d).zip(labels) {
            counts[c] += 1;
            for (s, v) in sums[c * d..(c + 1) * d].iter_mut().zip(x) {
                *s += v;
            }
        }
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn body_avx512(xs: &[f64], d: usize, labels: &[usize], sums: &mut [f64], counts: &mut [usize]) {
        body(xs, d, labels, sums, counts)
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn body_avx2(xs: &[f64], d: usize, labels: &[usize], sums: &mut [f64], counts: &mut [usize]) {
        body(xs, d, labels, sums, counts)
    }
    let d = data.nrows().max(1);
    let mut sums = vec![0.0f64; d * k];
    let mut counts = vec![0usize; k];
    let xs = data.as_slice();
    match isa {
        // SAFETY: `Isa::detect` returned this variant, so the CPU has the feature. Vector lanes
        // run over features, so every sum keeps its order: the same bits as the portable loop.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { body_avx512(xs, d, labels, &mut sums, &mut counts) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { body_avx2(xs, d, labels, &mut sums, &mut counts) },
        _ => body(xs, d, labels, &mut sums, &mut counts),
    }
    (sums, counts)
}

/// Lloyd iterations from `centres` until the labels stop changing or `max_iter` updates are done.
/// An empty cluster keeps its centre (`reseed_empty = false`, the paper) or moves to the frame
/// farthest from its centre.
pub(crate) fn lloyd(
    f: &Frames,
    mut centres: DMatrix<f64>,
    max_iter: usize,
    reseed_empty: bool,
) -> Clustering {
    let data = f.data;
    let (d, n) = data.shape();
    let k = centres.ncols();
    let mut assigned = Assignment::exact(f, &centres);
    for _ in 0..max_iter {
        let old = centres.clone();
        let (sums, counts) = cluster_sums(f.isa, data, &assigned.labels, k);
        // Distances to the centres of the last assignment, measured only if a cluster is empty.
        let mut dists: Option<Vec<f64>> = None;
        for c in 0..k {
            if counts[c] > 0 {
                let inv = 1.0 / counts[c] as f64;
                for r in 0..d {
                    centres[(r, c)] = sums[c * d + r] * inv;
                }
            } else if reseed_empty {
                let dists = dists.get_or_insert_with(|| assigned.distances(f, &old));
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
        if !assigned.update(f, &old, &centres) {
            break;
        }
    }
    let inertia = assigned.distances(f, &centres).iter().sum();
    Clustering {
        centres,
        labels: assigned.labels,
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
        let f = Frames::new(&data);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let c = lloyd(&f, kmeans_plus_plus(&f, 2, &mut rng), 100, true);
        assert!(c.labels[..20].iter().all(|&l| l == c.labels[0]));
        assert!(c.labels[20..].iter().all(|&l| l == c.labels[20]));
        assert_ne!(c.labels[0], c.labels[20]);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let r = random_frames(&data, 2, &mut rng);
        assert_eq!(r.ncols(), 2);
    }

    /// Lloyd measuring every distance: the reference the bounded version must equal exactly.
    fn plain_lloyd(data: &DMatrix<f64>, mut centres: DMatrix<f64>, max_iter: usize) -> Clustering {
        let (d, n) = data.shape();
        let k = centres.ncols();
        let isa = Isa::detect();
        let assign = |centres: &DMatrix<f64>, labels: &mut Vec<usize>, dists: &mut Vec<f64>| {
            let mut changed = false;
            for i in 0..n {
                let sq: Vec<f64> = (0..k)
                    .map(|c| sq_dist_with(isa, frame(data, i), frame(centres, c)))
                    .collect();
                let (arg, best) = nearest(&sq);
                changed |= labels[i] != arg;
                labels[i] = arg;
                dists[i] = best;
            }
            changed
        };
        let mut labels = vec![usize::MAX; n];
        let mut dists = vec![0.0; n];
        assign(&centres, &mut labels, &mut dists);
        for _ in 0..max_iter {
            let mut sums = DMatrix::<f64>::zeros(d, k);
            let mut counts = vec![0usize; k];
            for i in 0..n {
                counts[labels[i]] += 1;
                for r in 0..d {
                    sums[(r, labels[i])] += data[(r, i)];
                }
            }
            for c in 0..k {
                if counts[c] > 0 {
                    let inv = 1.0 / counts[c] as f64;
                    for r in 0..d {
                        centres[(r, c)] = sums[(r, c)] * inv;
                    }
                } else {
                    let far = (0..n).fold(0, |f, i| if dists[i] > dists[f] { i } else { f });
                    centres.column_mut(c).copy_from_slice(frame(data, far));
                    dists[far] = 0.0;
                }
            }
            if !assign(&centres, &mut labels, &mut dists) {
                break;
            }
        }
        Clustering {
            inertia: dists.iter().sum(),
            centres,
            labels,
        }
    }

    #[test]
    fn bounds_change_nothing() {
        // Overlapping clusters along a curve, with exact duplicates and ties.
        let n = 600;
        let data = DMatrix::from_fn(7, n, |r, i| {
            let t = (i % 300) as f64 * 0.05;
            (t * (r + 1) as f64 * 0.7).sin() * 2.0 + 0.1 * ((i * 31 + r * 7) % 13) as f64
        });
        let f = Frames::new(&data);
        for seed in 0..12 {
            for k in [1, 3, 4, 6] {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let start = kmeans_plus_plus(&f, k, &mut rng);
                let got = lloyd(&f, start.clone(), 100, true);
                let want = plain_lloyd(&data, start, 100);
                assert_eq!(got.labels, want.labels, "seed {seed} k {k}");
                assert_eq!(got.centres, want.centres, "seed {seed} k {k}");
                assert_eq!(got.inertia.to_bits(), want.inertia.to_bits());
            }
        }
    }
}
