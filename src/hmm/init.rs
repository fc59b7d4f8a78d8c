//! Initialisers: the paper's K-means recipe, and the default (k-means++ with restarts, clusters
//! ordered along their observed transitions, covariances from the clusters with floors).

use nalgebra::{DMatrix, DVector};
use rand_chacha::ChaCha8Rng;

use super::covariance::{Covariance, CovarianceKind};
use super::distance::squared_distance;
use super::estimate::{Moments, Regularisation, estimate};
use super::kmeans::{Clustering, Frames, kmeans_plus_plus, lloyd, random_frames};

/// Frames per state in the sample the default initialiser seeds and clusters first (the best
/// clustering is then refined on every frame): enough for k-means, a fraction of a long recording.
const SAMPLE_FRAMES_PER_STATE: usize = 64;
use super::model::GaussianHmm;
use super::{FitOptions, HmmError, InitMethod, Topology};

/// Training data as one d x N matrix plus sequence boundaries.
pub(crate) struct Pooled {
    pub data: DMatrix<f64>,
    pub lengths: Vec<usize>,
    pub global_var: DVector<f64>,
    /// Every `stride`-th frame when there are more than twice the frames the default
    /// initialiser's sample needs (see [`Pooled::with_sample`]).
    pub sample: Option<DMatrix<f64>>,
}

impl Pooled {
    pub(crate) fn new(cols: &[DMatrix<f64>]) -> Self {
        let d = cols.first().map_or(0, |c| c.nrows());
        let lengths: Vec<usize> = cols.iter().map(|c| c.ncols()).collect();
        let n: usize = lengths.iter().sum();
        let mut data = DMatrix::zeros(d, n);
        let mut off = 0;
        for c in cols {
            data.as_mut_slice()[off * d..(off + c.ncols()) * d].copy_from_slice(c.as_slice());
            off += c.ncols();
        }
        // Plain slice loops (nalgebra's element iterators cost a branch per element); the mean
        // accumulates `x / n` in frame order like `column_mean`, so the bits are the same.
        let frames = data.as_slice().chunks_exact(d.max(1));
        let inv_n = 1.0 / n as f64;
        let mut mean = vec![0.0f64; d];
        for x in frames.clone() {
            for (m, xk) in mean.iter_mut().zip(x) {
                *m += inv_n * xk;
            }
        }
        let mut var = vec![0.0f64; d];
        for x in frames {
            for ((v, xk), mk) in var.iter_mut().zip(x).zip(&mean) {
                let r = xk - mk;
                *v += r * r;
            }
        }
        let global_var = DVector::from_vec(var) / n.max(1) as f64;
        Pooled {
            data,
            lengths,
            global_var,
            sample: None,
        }
    }

    /// Keep an evenly strided sample of about `SAMPLE_FRAMES_PER_STATE * n_states` frames for the
    /// default initialiser, when that is less than half of them.
    pub(crate) fn with_sample(mut self, n_states: usize) -> Self {
        let (d, n) = self.data.shape();
        let stride = n / SAMPLE_FRAMES_PER_STATE.saturating_mul(n_states).max(1);
        self.sample = (stride >= 2).then(|| {
            let picked = self.data.as_slice().chunks_exact(d.max(1)).step_by(stride);
            let values: Vec<f64> = picked.flatten().copied().collect();
            DMatrix::from_vec(d, values.len() / d.max(1), values)
        });
        self
    }

    /// Consecutive-frame label pairs within each sequence.
    fn pair_counts(&self, labels: &[usize], k: usize) -> DMatrix<f64> {
        let mut counts = DMatrix::zeros(k, k);
        let mut off = 0;
        for &len in &self.lengths {
            for t in off + 1..off + len {
                counts[(labels[t - 1], labels[t])] += 1.0;
            }
            off += len;
        }
        counts
    }

    fn first_labels(&self, labels: &[usize]) -> Vec<usize> {
        let mut out = Vec::new();
        let mut off = 0;
        for &len in &self.lengths {
            out.push(labels[off]);
            off += len;
        }
        out
    }
}

/// The frames k-means works on, prepared once per fit: all of them, and an evenly strided sample
/// when there are many more than the states need.
pub(crate) struct KmeansFrames<'a> {
    all: Frames<'a>,
    sample: Option<Frames<'a>>,
}

impl<'a> KmeansFrames<'a> {
    pub(crate) fn new(pooled: &'a Pooled) -> Self {
        KmeansFrames {
            all: Frames::new(&pooled.data),
            sample: pooled.sample.as_ref().map(Frames::new),
        }
    }
}

/// Build initial parameters with `options.init`.
pub(crate) fn initialise(
    pooled: &Pooled,
    frames: &KmeansFrames,
    options: &FitOptions,
    reg: &Regularisation,
    rng: &mut ChaCha8Rng,
) -> Result<GaussianHmm, HmmError> {
    match options.init {
        InitMethod::Paper => paper(pooled, frames, options, reg, rng),
        InitMethod::Default => default(pooled, frames, options, reg, rng),
    }
}

fn spherical_as(kind: CovarianceKind, v: f64, d: usize) -> Covariance {
    match kind {
        CovarianceKind::Spherical => Covariance::Spherical(v),
        CovarianceKind::Diagonal => Covariance::Diagonal(DVector::from_element(d, v)),
        CovarianceKind::Full => Covariance::Full(DMatrix::from_diagonal_element(d, d, v)),
        CovarianceKind::Ppca { latent_dims } => Covariance::Ppca {
            w: DMatrix::zeros(d, latent_dims),
            noise_var: v,
        },
    }
}

/// The paper: K-means from random frames (at most `kmeans_max_iter`, 100 by default, iterations;
/// an empty cluster keeps its centre), spherical variance = squared distance to the nearest other
/// mean (floored at the mean variance floor; a single state uses the mean global variance), uniform
/// start probabilities over the allowed starts, transitions = frequency counts of consecutive
/// labels masked by the topology and row-normalised. Allowed transitions never observed stay zero
/// (as in the paper, EM cannot revive them); a row with no allowed count becomes uniform over its
/// allowed entries.
fn paper(
    pooled: &Pooled,
    frames: &KmeansFrames,
    o: &FitOptions,
    reg: &Regularisation,
    rng: &mut ChaCha8Rng,
) -> Result<GaussianHmm, HmmError> {
    let k = o.n_states;
    let d = pooled.data.nrows();
    let c = lloyd(
        &frames.all,
        random_frames(&pooled.data, k, rng),
        o.kmeans_max_iter,
        false,
    );
    let floor = reg.floors.mean().max(f64::MIN_POSITIVE);
    let mut covs = Vec::with_capacity(k);
    for j in 0..k {
        let mut nearest = f64::INFINITY;
        for i in (0..k).filter(|&i| i != j) {
            nearest = nearest.min(squared_distance(
                c.centres.column(j).as_slice(),
                c.centres.column(i).as_slice(),
            ));
        }
        if !nearest.is_finite() {
            nearest = pooled.global_var.mean();
        }
        covs.push(spherical_as(o.covariance, nearest.max(floor), d));
    }
    let transmat = o
        .topology
        .mask_and_normalise(&pooled.pair_counts(&c.labels, k));
    let means = (0..k).map(|j| c.centres.column(j).into_owned()).collect();
    GaussianHmm::from_parts(
        o.topology.default_startprob(k),
        transmat,
        o.topology,
        means,
        covs,
    )
}

/// Default: best-inertia k-means++ over `kmeans_restarts`, clusters reordered along observed
/// transitions for left-right / cyclic models, covariances estimated from the clusters with floors
/// and fall-backs, start and transition counts with one pseudo-count per allowed entry.
fn default(
    pooled: &Pooled,
    frames: &KmeansFrames,
    o: &FitOptions,
    reg: &Regularisation,
    rng: &mut ChaCha8Rng,
) -> Result<GaussianHmm, HmmError> {
    let k = o.n_states;
    let seeded = frames.sample.as_ref().unwrap_or(&frames.all);
    let mut best: Option<Clustering> = None;
    for _ in 0..o.kmeans_restarts {
        let c = lloyd(
            seeded,
            kmeans_plus_plus(seeded, k, rng),
            o.kmeans_max_iter,
            true,
        );
        if best.as_ref().is_none_or(|b| c.inertia < b.inertia) {
            best = Some(c);
        }
    }
    let mut c = best.ok_or(HmmError::TooFewFrames {
        frames: 0,
        n_states: k,
    })?;
    if frames.sample.is_some() {
        c = lloyd(&frames.all, c.centres, o.kmeans_max_iter, true);
    }
    if o.topology != Topology::Ergodic {
        let counts = pooled.pair_counts(&c.labels, k);
        let perm = order_clusters(&counts, &pooled.first_labels(&c.labels), o.topology);
        let mut inverse = vec![0; k];
        for (new, &old) in perm.iter().enumerate() {
            inverse[old] = new;
        }
        c.labels.iter_mut().for_each(|l| *l = inverse[*l]);
        let old = c.centres.clone();
        for (new, &o_idx) in perm.iter().enumerate() {
            c.centres.set_column(new, &old.column(o_idx));
        }
    }
    let (means, covs) = cluster_gaussians(pooled, &c, o.covariance, reg);
    let mut counts = pooled.pair_counts(&c.labels, k);
    let mut start = DMatrix::<f64>::zeros(1, k);
    for l in pooled.first_labels(&c.labels) {
        start[(0, l)] += 1.0;
    }
    for i in 0..k {
        if o.topology.allows_start(i) {
            start[(0, i)] += 1.0;
        }
        for j in 0..k {
            if o.topology.allows(k, i, j) {
                counts[(i, j)] += 1.0;
            }
        }
    }
    let transmat = o.topology.mask_and_normalise(&counts);
    let start_total: f64 = (0..k)
        .filter(|&i| o.topology.allows_start(i))
        .map(|i| start[(0, i)])
        .sum();
    let startprob = DVector::from_fn(k, |i, _| {
        if o.topology.allows_start(i) {
            start[(0, i)] / start_total
        } else {
            0.0
        }
    });
    GaussianHmm::from_parts(startprob, transmat, o.topology, means, covs)
}

/// Mean and covariance of every cluster: sums and squared deviations in frame order (one pass
/// each over the frames), the full scatter as one product per cluster when the kind needs it. An
/// empty cluster keeps its centre and gets the global variance.
fn cluster_gaussians(
    pooled: &Pooled,
    c: &Clustering,
    kind: CovarianceKind,
    reg: &Regularisation,
) -> (Vec<DVector<f64>>, Vec<Covariance>) {
    let k = c.centres.ncols();
    let d = pooled.data.nrows();
    let frames = pooled.data.as_slice().chunks_exact(d.max(1));
    let mut counts = vec![0usize; k];
    let mut sums = vec![0.0f64; d * k];
    for (x, &l) in frames.clone().zip(&c.labels) {
        counts[l] += 1;
        for (s, v) in sums[l * d..(l + 1) * d].iter_mut().zip(x) {
            *s += v;
        }
    }
    for (j, &n) in counts.iter().enumerate() {
        let mean = &mut sums[j * d..(j + 1) * d];
        if n == 0 {
            mean.copy_from_slice(c.centres.column(j).as_slice());
        } else {
            mean.iter_mut().for_each(|m| *m /= n as f64);
        }
    }
    let means = sums;
    let mut squares = vec![0.0f64; d * k];
    for (x, &l) in frames.clone().zip(&c.labels) {
        let mu = &means[l * d..(l + 1) * d];
        for ((q, v), m) in squares[l * d..(l + 1) * d].iter_mut().zip(x).zip(mu) {
            let r = v - m;
            *q += r * r;
        }
    }
    let mut covs = Vec::with_capacity(k);
    for (j, &n) in counts.iter().enumerate() {
        let mu = &means[j * d..(j + 1) * d];
        let moments = if n == 0 {
            Moments {
                n: 0.0,
                var: pooled.global_var.clone(),
                cov: None,
            }
        } else {
            let cov = kind.needs_full_scatter().then(|| {
                let mut resid = DMatrix::zeros(d, n);
                let members = frames.clone().zip(&c.labels).filter(|&(_, &l)| l == j);
                for (col, (x, _)) in resid.as_mut_slice().chunks_exact_mut(d).zip(members) {
                    for ((r, v), m) in col.iter_mut().zip(x).zip(mu) {
                        *r = v - m;
                    }
                }
                &resid * resid.transpose() / n as f64
            });
            Moments {
                n: n as f64,
                var: DVector::from_fn(d, |r, _| squares[j * d + r] / n as f64),
                cov,
            }
        };
        covs.push(estimate(kind, &moments, reg).0);
    }
    let means = (0..k)
        .map(|j| DVector::from_column_slice(&means[j * d..(j + 1) * d]))
        .collect();
    (means, covs)
}

/// Order clusters so the chain edges i -> i+1 (and last -> first for cyclic) carry the most observed
/// transitions. Exhaustive for up to 8 states, greedy beyond; the first cluster is the one most
/// sequences start in. Returns `perm[new] = old`.
pub(crate) fn order_clusters(
    counts: &DMatrix<f64>,
    first_labels: &[usize],
    topology: Topology,
) -> Vec<usize> {
    let k = counts.nrows();
    let mut starts = vec![0usize; k];
    for &l in first_labels {
        starts[l] += 1;
    }
    let head = (0..k)
        .max_by(|&a, &b| starts[a].cmp(&starts[b]).then(b.cmp(&a)))
        .unwrap_or(0);
    let score = |perm: &[usize]| {
        let mut s: f64 = perm.windows(2).map(|w| counts[(w[0], w[1])]).sum();
        if topology == Topology::Cyclic && k > 1 {
            s += counts[(perm[k - 1], perm[0])];
        }
        s
    };
    if k <= 8 {
        let mut best: (f64, usize, Vec<usize>) = (f64::NEG_INFINITY, 0, Vec::new());
        let mut perm = Vec::with_capacity(k);
        let mut used = vec![false; k];
        let mut visit = |perm: &Vec<usize>| {
            let s = score(perm);
            // Cyclic: rotations score the same, so fix the head; left-right: prefer the head on ties.
            let head_ok = usize::from(perm[0] == head);
            if topology == Topology::Cyclic && perm[0] != head {
                return;
            }
            if s > best.0 || (s == best.0 && head_ok > best.1) {
                best = (s, head_ok, perm.clone());
            }
        };
        permutations(k, &mut perm, &mut used, &mut visit);
        return best.2;
    }
    let mut perm = vec![head];
    let mut used = vec![false; k];
    used[head] = true;
    while perm.len() < k {
        let cur = perm[perm.len() - 1];
        let next = (0..k)
            .filter(|&j| !used[j])
            .max_by(|&a, &b| {
                counts[(cur, a)]
                    .total_cmp(&counts[(cur, b)])
                    .then(b.cmp(&a))
            })
            .unwrap_or(0);
        used[next] = true;
        perm.push(next);
    }
    perm
}

fn permutations(
    k: usize,
    perm: &mut Vec<usize>,
    used: &mut [bool],
    visit: &mut impl FnMut(&Vec<usize>),
) {
    if perm.len() == k {
        visit(perm);
        return;
    }
    for i in 0..k {
        if !used[i] {
            used[i] = true;
            perm.push(i);
            permutations(k, perm, used, visit);
            perm.pop();
            used[i] = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pooled_moments_are_nalgebras_bit_for_bit() {
        let cols: Vec<DMatrix<f64>> = [37, 5, 80]
            .iter()
            .enumerate()
            .map(|(s, &t)| {
                DMatrix::from_fn(13, t, |r, c| {
                    ((r * 7 + c * 3 + s) as f64 * 0.37).sin() * 40.0 + 1e3 * (r % 3) as f64
                })
            })
            .collect();
        let pooled = Pooled::new(&cols);
        let mean = pooled.data.column_mean();
        let mut var = DVector::zeros(13);
        for x in pooled.data.column_iter() {
            var += (x - &mean).map(|r| r * r);
        }
        let want = var / pooled.data.ncols() as f64;
        assert_eq!(pooled.data.ncols(), 122);
        assert_eq!(pooled.global_var, want);
    }

    #[test]
    fn recovers_a_scrambled_cycle() {
        // True cycle over old labels: 2 -> 0 -> 3 -> 1 -> 2.
        let mut counts = DMatrix::zeros(4, 4);
        for (a, b) in [(2, 0), (0, 3), (3, 1), (1, 2)] {
            counts[(a, b)] = 10.0;
        }
        let perm = order_clusters(&counts, &[0], Topology::Cyclic);
        assert_eq!(perm, vec![0, 3, 1, 2]);
        let perm = order_clusters(&counts, &[2, 2], Topology::LeftRight);
        assert_eq!(perm, vec![2, 0, 3, 1]);
    }
}
