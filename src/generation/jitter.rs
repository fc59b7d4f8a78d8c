//! Frame-to-frame jitter: what a training cycle's low-order series leaves out of its frames.
//!
//! Captured hands and thumbs wobble by degrees from one frame to the next on top of their cycle
//! (07's right thumb: about 2° around its cycle, correlated 0.7 with the next frame and not at all
//! three frames on). A smooth series drops that, and a walk without it sweeps less than every real
//! one. Each joint angle's residual is modelled as a stationary Gaussian AR(2) process, fitted by
//! Yule–Walker to its first two autocorrelations (an AR(1) of the same lag-one correlation would
//! wander further than the capture does) with its spread from the typical frame-to-frame step, and
//! generation draws a fresh path per walk, looped without a seam.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Standard deviation of a Gaussian over its median absolute value.
const MAD_TO_SD: f64 = 1.482_602_218_505_602;
/// Largest lag-one autocorrelation a style may hold.
pub const MAX_LAG1: f64 = 0.99;
/// Largest jitter standard deviation a style may hold (degrees).
pub const MAX_SD_DEG: f64 = 90.0;

/// One joint angle's jitter: the residual's spread and first two autocorrelations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Jitter {
    /// Standard deviation (degrees).
    pub sd_deg: f64,
    /// Correlation of frames one apart.
    pub lag1: f64,
    /// Correlation of frames two apart.
    pub lag2: f64,
}

impl Jitter {
    /// Whether `(lag1, lag2)` are the autocorrelations of a stationary process: `|lag1|` at most
    /// 0.99 and the 3×3 autocorrelation matrix positive definite.
    pub fn is_stationary(&self) -> bool {
        let (r1, r2) = (self.lag1, self.lag2);
        r1.is_finite()
            && r2.is_finite()
            && r1.abs() <= MAX_LAG1
            && r2 < 1.0
            && r2 > 2.0 * r1 * r1 - 1.0
    }

    /// The AR(2) coefficients `(φ1, φ2)` and the innovation's standard deviation (unit variance).
    fn recursion(&self) -> Recursion {
        let (r1, r2) = (self.lag1, self.lag2);
        let det = 1.0 - r1 * r1;
        let phi1 = r1 * (1.0 - r2) / det;
        let phi2 = (r2 - r1 * r1) / det;
        let innovation = (1.0 - phi1 * r1 - phi2 * r2).max(0.0).sqrt();
        Recursion {
            phi1,
            phi2,
            innovation,
        }
    }
}

/// One channel's unit-variance AR(2) recursion.
#[derive(Debug, Clone, Copy)]
struct Recursion {
    phi1: f64,
    phi2: f64,
    innovation: f64,
}

impl Recursion {
    /// The next value from the last two (most recent first).
    fn step<R: Rng>(&self, recent: [f64; 2], rng: &mut R) -> f64 {
        self.phi1 * recent[0] + self.phi2 * recent[1] + self.innovation * normal(rng)
    }
}

/// Sums over the residual frames of the training cycles, channel by channel.
#[derive(Debug, Clone)]
pub struct JitterEstimate {
    /// Per channel: `Σ x_t²`, `Σ x_t x_{t-1}` and `Σ x_t x_{t-2}` over all cycles.
    sums: Vec<[f64; 3]>,
    /// Per channel: each cycle's variance of a frame-to-frame step, from its median absolute step.
    step_variances: Vec<Vec<f64>>,
}

impl JitterEstimate {
    /// An estimate over `channels` joint angles.
    pub fn new(channels: usize) -> Self {
        JitterEstimate {
            sums: vec![[0.0; 3]; channels],
            step_variances: vec![Vec::new(); channels],
        }
    }

    /// Adds one cycle's consecutive residual frames (only the first `channels` values of each
    /// row are read); a cycle of fewer than three frames adds nothing.
    pub fn add_cycle(&mut self, residual: &[Vec<f64>]) {
        if residual.len() < 3 {
            return;
        }
        for (c, (sums, step_variances)) in self
            .sums
            .iter_mut()
            .zip(&mut self.step_variances)
            .enumerate()
        {
            let value = |t: usize| residual[t].get(c).copied().unwrap_or(0.0);
            let mut steps = Vec::with_capacity(residual.len());
            for t in 0..residual.len() {
                let x = value(t);
                sums[0] += x * x;
                if t >= 1 {
                    sums[1] += x * value(t - 1);
                    steps.push((x - value(t - 1)).abs());
                }
                if t >= 2 {
                    sums[2] += x * value(t - 2);
                }
            }
            let typical = MAD_TO_SD * super::metrics::quantile(&steps, 0.5);
            step_variances.push(typical * typical);
        }
    }

    /// Each channel's jitter (empty if no cycle was added). The correlations are pooled over all
    /// cycles. The spread is set by the typical frame-to-frame step (each cycle's median absolute
    /// step, the median cycle's): captured jitter is mostly small steps with rare jumps (07's right
    /// hand: median step 0.5°, 99th percentile 4–11°), and a spread from the mean square would make
    /// every frame wobble like the jumps.
    pub fn finish(&self) -> Vec<Jitter> {
        if self.step_variances.first().is_none_or(Vec::is_empty) {
            return Vec::new();
        }
        self.sums
            .iter()
            .zip(&self.step_variances)
            .map(|(sums, step_variances)| {
                let step_variance = super::metrics::quantile(step_variances, 0.5);
                let jitter = if sums[0] > 0.0 {
                    let lag1 = (sums[1] / sums[0]).clamp(-MAX_LAG1, MAX_LAG1);
                    // A stationary process's step has variance 2 σ² (1 − lag1).
                    Jitter {
                        sd_deg: (step_variance.max(0.0) / (2.0 * (1.0 - lag1)))
                            .sqrt()
                            .min(MAX_SD_DEG),
                        lag1,
                        lag2: sums[2] / sums[0],
                    }
                } else {
                    Jitter {
                        sd_deg: 0.0,
                        lag1: 0.0,
                        lag2: 0.0,
                    }
                };
                if jitter.is_stationary() {
                    jitter
                } else {
                    // Rounding at the edge of stationarity: keep the lag-one correlation, AR(1).
                    Jitter {
                        lag2: jitter.lag1 * jitter.lag1,
                        ..jitter
                    }
                }
            })
            .collect()
    }
}

/// A walk's jitter, frame by frame: one AR(2) path per channel over `frames` frames whose last
/// frames blend into a second path that runs backwards from the first two frames, so the walk's
/// last frame leads into its first as any two consecutive frames do.
pub struct JitterPath {
    jitter: Vec<Jitter>,
    recursions: Vec<Recursion>,
    scale: f64,
    frames: usize,
    /// Per channel: the last two values, most recent first.
    recent: Vec<[f64; 2]>,
    /// Frames −blend … −1 of the backward path, per channel.
    lead_in: Vec<Vec<f64>>,
    frame: usize,
}

impl JitterPath {
    /// A path of `frames` frames scaled by `scale`, blended into its start over `blend` frames
    /// (at most half the walk). The jitter must be stationary ([`Jitter::is_stationary`]).
    pub fn new<R: Rng>(
        jitter: &[Jitter],
        frames: usize,
        blend: usize,
        scale: f64,
        rng: &mut R,
    ) -> Self {
        let blend = blend.min(frames / 2);
        let recursions: Vec<Recursion> = jitter.iter().map(Jitter::recursion).collect();
        // Frames 0 and 1 from their joint stationary distribution.
        let start: Vec<[f64; 2]> = jitter
            .iter()
            .map(|j| {
                let x0 = normal(rng);
                let x1 = j.lag1 * x0 + (1.0 - j.lag1 * j.lag1).max(0.0).sqrt() * normal(rng);
                [x0, x1]
            })
            .collect();
        // A stationary Gaussian process is reversible: the same recursion run backwards from
        // frames 1 and 0 gives frames −1, −2, …, −blend.
        let mut lead_in = vec![vec![0.0; jitter.len()]; blend];
        let mut state = start.clone();
        for slot in lead_in.iter_mut().rev() {
            for ((s, r), out) in state.iter_mut().zip(&recursions).zip(slot.iter_mut()) {
                let value = r.step(*s, rng);
                *s = [value, s[0]];
                *out = value;
            }
        }
        JitterPath {
            jitter: jitter.to_vec(),
            recursions,
            scale,
            frames,
            // Before frame 0 the recursion is primed so that its first two outputs are `start`.
            recent: start.iter().map(|&[x0, x1]| [x1, x0]).collect(),
            lead_in,
            frame: 0,
        }
    }

    /// Writes the next frame's jitter per channel (degrees) into `out`; past the last frame the
    /// path simply goes on.
    pub fn next_frame<R: Rng>(&mut self, rng: &mut R, out: &mut [f64]) {
        let blend = self.lead_in.len();
        let into_start = (self.frame + blend)
            .checked_sub(self.frames)
            .filter(|&k| k < blend);
        for (c, (o, j)) in out.iter_mut().zip(&self.jitter).enumerate() {
            let recent = &mut self.recent[c];
            let mut value = match self.frame {
                0 => recent[1],
                1 => recent[0],
                _ => {
                    let value = self.recursions[c].step(*recent, rng);
                    *recent = [value, recent[0]];
                    value
                }
            };
            if let Some(k) = into_start {
                // Frame k of the blend (0 .. blend − 1) ends on the lead-in's frame −1; the
                // weights keep the variance of the two independent paths.
                let s = (k + 1) as f64 / blend as f64;
                let s = s * s * (3.0 - 2.0 * s);
                let norm = ((1.0 - s).powi(2) + s * s).sqrt();
                value = ((1.0 - s) * value + s * self.lead_in[k][c]) / norm;
            }
            *o = self.scale * j.sd_deg * value;
        }
        self.frame += 1;
    }
}

fn normal<R: Rng>(rng: &mut R) -> f64 {
    StandardNormal.sample(rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn path(jitter: &[Jitter], frames: usize, blend: usize) -> Vec<Vec<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut path = JitterPath::new(jitter, frames, blend, 1.0, &mut rng);
        (0..frames)
            .map(|_| {
                let mut out = vec![0.0; jitter.len()];
                path.next_frame(&mut rng, &mut out);
                out
            })
            .collect()
    }

    #[test]
    fn learning_recovers_the_process() {
        let truth = [
            Jitter {
                sd_deg: 2.0,
                lag1: 0.7,
                lag2: 0.3,
            },
            Jitter {
                sd_deg: 0.5,
                lag1: 0.9,
                lag2: 0.81,
            },
        ];
        let frames = path(&truth, 60_000, 0);
        let mut estimate = JitterEstimate::new(2);
        for cycle in frames.chunks(120) {
            estimate.add_cycle(cycle);
        }
        let learnt = estimate.finish();
        for (l, t) in learnt.iter().zip(&truth) {
            assert!((l.sd_deg / t.sd_deg - 1.0).abs() < 0.06, "{l:?} vs {t:?}");
            assert!((l.lag1 - t.lag1).abs() < 0.03, "{l:?} vs {t:?}");
            assert!((l.lag2 - t.lag2).abs() < 0.04, "{l:?} vs {t:?}");
        }
    }

    #[test]
    fn one_glitchy_cycle_does_not_set_the_spread() {
        let learn = |amplitudes: &[f64]| {
            let mut estimate = JitterEstimate::new(1);
            for &amplitude in amplitudes {
                let cycle: Vec<Vec<f64>> = (0..50)
                    .map(|t| vec![if t % 2 == 0 { amplitude } else { -amplitude }])
                    .collect();
                estimate.add_cycle(&cycle);
            }
            estimate.finish()[0]
        };
        let (clean, glitchy) = (learn(&[1.0; 4]), learn(&[1.0, 1.0, 1.0, 20.0]));
        assert!((clean.sd_deg - glitchy.sd_deg).abs() < 1e-9, "{glitchy:?}");
        assert!(glitchy.is_stationary());
    }

    #[test]
    fn the_path_loops_without_a_seam() {
        let jitter = [Jitter {
            sd_deg: 1.0,
            lag1: 0.95,
            lag2: 0.86,
        }];
        let frames = path(&jitter, 600, 40);
        let steps: Vec<f64> = frames
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).abs())
            .collect();
        let seam = (frames[0][0] - frames[599][0]).abs();
        let largest = steps.iter().copied().fold(0.0, f64::max);
        assert!(seam <= largest, "seam {seam} against steps up to {largest}");
        let sd = (frames.iter().map(|f| f[0] * f[0]).sum::<f64>() / 600.0).sqrt();
        assert!((0.6..1.4).contains(&sd), "sd {sd}");
    }

    #[test]
    fn stationarity_is_checked() {
        let j = |lag1, lag2| Jitter {
            sd_deg: 1.0,
            lag1,
            lag2,
        };
        assert!(j(0.7, 0.3).is_stationary());
        assert!(!j(0.9, 0.5).is_stationary());
        assert!(!j(1.0, 1.0).is_stationary());
        assert!(!j(f64::NAN, 0.0).is_stationary());
    }
}
