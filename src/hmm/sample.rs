//! Sampling state paths and observations from cached factors with a caller-supplied seeded RNG.

use nalgebra::DMatrix;
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::emission::Factor;
use super::model::GaussianHmm;

/// Sampled frames (T x d, one row per frame) and the states that produced them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// T x d observations.
    pub observations: DMatrix<f64>,
    /// One state per frame.
    pub states: Vec<usize>,
}

/// Draw an index from a probability slice (falls back to the last positive entry on rounding).
fn categorical<R: Rng + ?Sized>(p: impl Iterator<Item = f64> + Clone, rng: &mut R) -> usize {
    let u: f64 = rng.random();
    let mut acc = 0.0;
    let mut last = 0;
    for (i, pi) in p.enumerate() {
        if pi > 0.0 {
            last = i;
            acc += pi;
            if u < acc {
                return i;
            }
        }
    }
    last
}

impl GaussianHmm {
    /// Sample `n_frames` frames: a state path from `startprob`/`transmat`, then one Gaussian draw
    /// per frame from the cached Cholesky / PPCA factors. Reproducible for a seeded RNG.
    pub fn sample<R: Rng + ?Sized>(&self, n_frames: usize, rng: &mut R) -> Sample {
        let d = self.n_features();
        let mut states = Vec::with_capacity(n_frames);
        let mut state = 0;
        for t in 0..n_frames {
            state = if t == 0 {
                categorical(self.startprob.iter().copied(), rng)
            } else {
                categorical(self.transmat.row(state).iter().copied(), rng)
            };
            states.push(state);
        }
        let mut out = DMatrix::zeros(d, n_frames);
        let mut z = vec![0.0; d];
        let mut zq: Vec<f64> = Vec::new();
        for (t, &j) in states.iter().enumerate() {
            for v in z.iter_mut() {
                *v = StandardNormal.sample(rng);
            }
            let mu = self.means.column(j);
            let col = &mut out.as_mut_slice()[t * d..(t + 1) * d];
            match &self.factors[j] {
                Factor::Spherical { sd, .. } => {
                    for k in 0..d {
                        col[k] = mu[k] + sd * z[k];
                    }
                }
                Factor::Diagonal { sd, .. } => {
                    for k in 0..d {
                        col[k] = mu[k] + sd[k] * z[k];
                    }
                }
                Factor::Full { chol, .. } => {
                    col.copy_from_slice(mu.as_slice());
                    // x = mu + L z, column-wise axpy over the lower triangle.
                    for c in 0..d {
                        let zc = z[c];
                        let lc = &chol.as_slice()[c * d..(c + 1) * d];
                        for r in c..d {
                            col[r] += lc[r] * zc;
                        }
                    }
                }
                Factor::Ppca { w, sd_noise, .. } => {
                    let q = w.ncols();
                    zq.clear();
                    for _ in 0..q {
                        zq.push(StandardNormal.sample(rng));
                    }
                    for k in 0..d {
                        col[k] = mu[k] + sd_noise * z[k];
                    }
                    for (c, &zc) in zq.iter().enumerate() {
                        let wc = &w.as_slice()[c * d..(c + 1) * d];
                        for k in 0..d {
                            col[k] += wc[k] * zc;
                        }
                    }
                }
            }
        }
        Sample {
            observations: out.transpose(),
            states,
        }
    }
}
