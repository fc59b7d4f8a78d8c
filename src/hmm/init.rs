//! Initialisers: the paper's K-means recipe, and the default (k-means++ with restarts, clusters
//! ordered along their observed transitions, covariances from the clusters with floors).

use nalgebra::{DMatrix, DVector};
use rand_chacha::ChaCha8Rng;

use super::covariance::{Covariance, CovarianceKind};
use super::emission::squared_distance;
use super::estimate::{Moments, Regularisation, estimate};
use super::kmeans::{Clustering, kmeans_plus_plus, lloyd, random_frames};
use super::model::GaussianHmm;
use super::{FitOptions, HmmError, InitMethod, Topology};

/// Training data as one d x N matrix plus sequence boundaries.
pub(crate) struct Pooled {
    pub data: DMatrix<f64>,
    pub lengths: Vec<usize>,
    pub global_var: DVector<f64>,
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
        let mean: DVector<f64> = data.column_mean();
        let mut var = DVector::zeros(d);
        for i in 0..n {
            for k in 0..d {
                let r = data[(k, i)] - mean[k];
                var[k] += r * r;
            }
        }
        let global_var = var / n.max(1) as f64;
        Pooled {
            data,
            lengths,
            global_var,
        }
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

/// Build initial parameters with `options.init`.
pub(crate) fn initialise(
    pooled: &Pooled,
    options: &FitOptions,
    reg: &Regularisation,
    rng: &mut ChaCha8Rng,
) -> Result<GaussianHmm, HmmError> {
    match options.init {
        InitMethod::Paper => paper(pooled, options, reg, rng),
        InitMethod::Default => default(pooled, options, reg, rng),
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
    o: &FitOptions,
    reg: &Regularisation,
    rng: &mut ChaCha8Rng,
) -> Result<GaussianHmm, HmmError> {
    let k = o.n_states;
    let d = pooled.data.nrows();
    let c = lloyd(
        &pooled.data,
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
    o: &FitOptions,
    reg: &Regularisation,
    rng: &mut ChaCha8Rng,
) -> Result<GaussianHmm, HmmError> {
    let k = o.n_states;
    let d = pooled.data.nrows();
    let mut best: Option<Clustering> = None;
    for _ in 0..o.kmeans_restarts {
        let c = lloyd(
            &pooled.data,
            kmeans_plus_plus(&pooled.data, k, rng),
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
    let mut means = Vec::with_capacity(k);
    let mut covs = Vec::with_capacity(k);
    for j in 0..k {
        let members: Vec<usize> = (0..c.labels.len()).filter(|&i| c.labels[i] == j).collect();
        let n = members.len();
        if n == 0 {
            means.push(c.centres.column(j).into_owned());
            let m = Moments {
                n: 0.0,
                var: pooled.global_var.clone(),
                cov: None,
            };
            covs.push(estimate(o.covariance, &m, reg).0);
            continue;
        }
        let mut mean = DVector::zeros(d);
        for &i in &members {
            mean += pooled.data.column(i);
        }
        mean /= n as f64;
        let mut resid = DMatrix::zeros(d, n);
        for (col, &i) in members.iter().enumerate() {
            resid.set_column(col, &(pooled.data.column(i) - &mean));
        }
        let var = DVector::from_fn(d, |r, _| resid.row(r).norm_squared() / n as f64);
        let cov = o
            .covariance
            .needs_full_scatter()
            .then(|| &resid * resid.transpose() / n as f64);
        covs.push(
            estimate(
                o.covariance,
                &Moments {
                    n: n as f64,
                    var,
                    cov,
                },
                reg,
            )
            .0,
        );
        means.push(mean);
    }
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
