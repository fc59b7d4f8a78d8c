//! Our generator: explicit state durations, a smooth phase-aligned cycle, root motion integrated in
//! the heading frame, seeded per-cycle variety, footskate cleanup; the clip loops without a seam.
//!
//! 1. Each cycle's duration is drawn from the subject's complete training cycles (within their
//!    observed range) and split over the states in proportion to their median durations: the
//!    spread of single state runs is mostly the alignment's boundary jitter, which makes no limb
//!    faster in a real walk, so only the tempo varies from cycle to cycle. (Models without cycle
//!    durations draw each state's duration from its own distribution.) The state
//!    boundaries become phase anchors and a monotone cubic gives a smooth phase for every frame
//!    (periodic over the whole clip, so the last frame leads into the first).
//! 2. The joint angles are the style's mean cycle at that phase, plus the walk's posture (the
//!    constant part of one training cycle's deviation) and a per-cycle deviation (a random
//!    unit-length mixture of the shapes of the training cycles' deviations) blended smoothly
//!    into the next cycle's (the last cycle blends into the first), plus the walk's own path of the
//!    style's frame-to-frame jitter on the arms alone ([`super::jitter`]; none with `smooth`), then
//!    softly clamped into the subject's range ([`super::joint_range`]).
//! 3. The root's height and tilt come from the cycle, with the same posture and mixture of the
//!    training cycles' root deviations (so the body's bob, sway and speed vary with the limbs);
//!    its heading-frame velocity and turn rate (per unit phase) are integrated into a path. The
//!    mean turn is removed so the walk runs straight.
//! 4. Stance phases are found from foot height, speed and the gait phase ([`super::plants`]) and
//!    the stance feet held in place by leg IK, the root left alone ([`super::footskate`]).

use super::body::{Leg, Legs, trunk_bones};
use super::error::GenerationError;
use super::footskate::{Footing, clean_footskate};
use super::generate::{GenerateOptions, GeneratedWalk, GenerationInput};
use super::jitter::{Jitter, JitterPath};
use super::joint_range::JointRanges;
use super::paper::feature_indices;
use super::phase::monotone_phase;
use super::root::{RootWriter, compose};
use super::style::{GaitStyle, ROOT_VARIED};
use super::style_bounds::MAX_STATE_FRAMES;
use crate::mocap::{MotionLayout, Segment, axis_rotation};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// `frames` split over the states of a cycle in proportion to `shares` (each state at least 2
/// frames, the boundaries rounded from the cumulative shares so the lengths add up).
fn split_cycle(frames: usize, shares: &[f64]) -> Vec<usize> {
    let mut shares: Vec<f64> = shares
        .iter()
        .map(|s| if s.is_finite() { s.max(0.0) } else { 0.0 })
        .collect();
    if shares.iter().sum::<f64>() <= 0.0 {
        shares.iter_mut().for_each(|s| *s = 1.0);
    }
    let total: f64 = shares.iter().sum();
    let k = shares.len();
    let frames = frames.max(2 * k);
    let mut out = Vec::with_capacity(k);
    let (mut cumulative, mut previous) = (0.0, 0usize);
    for (i, share) in shares.iter().enumerate() {
        cumulative += share;
        let boundary = if i + 1 == k {
            frames
        } else {
            ((frames as f64 * cumulative / total).round() as usize)
                .clamp(previous + 2, frames - 2 * (k - 1 - i))
        };
        out.push(boundary - previous);
        previous = boundary;
    }
    out
}

/// The constant part of one random training cycle's deviation (joint angles, then the varied
/// root channels) times `variety`, each channel kept inside the second-lowest to second-highest
/// such constant of all cycles, so one cycle's odd offset does not become a whole walk's posture
/// (the flips [`super::glitches`] removes are the worst of them; this also holds the root
/// channels and the offsets below its bound).
fn posture(style: &GaitStyle, d: usize, variety: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let n = style.cycle_deviations.len();
    let mut posture = vec![0.0; d + ROOT_VARIED];
    if n == 0 {
        return posture;
    }
    let constants = |k: usize| -> Vec<f64> {
        let joints = style.cycle_deviations[k].coefficients.iter();
        let root = style.root_deviations.get(k).into_iter();
        joints
            .chain(root.flat_map(|r| r.coefficients.iter()))
            .map(|terms| terms.first().copied().unwrap_or(0.0))
            .collect()
    };
    let all: Vec<Vec<f64>> = (0..n).map(constants).collect();
    let source = rng.random_range(0..n);
    for (c, offset) in posture.iter_mut().enumerate() {
        let mut values: Vec<f64> = all.iter().filter_map(|v| v.get(c).copied()).collect();
        let Some(&value) = all[source].get(c) else {
            continue;
        };
        values.sort_by(f64::total_cmp);
        let trim = usize::from(values.len() >= 4);
        let (lo, hi) = (values[trim], values[values.len() - 1 - trim]);
        *offset = variety * value.clamp(lo, hi);
    }
    posture
}

/// The style's jitter on the arms alone. A planted foot's captured joints wobble together so that
/// the foot stays put, and independent wobble of each would make the foot skate. The spine and
/// neck angles wobble together too, leaving the head steady: independent wobble of each adds up
/// along the chain and shook generated heads faster than any of their subject's real walks.
fn on_the_arms(input: GenerationInput<'_>, jitter: &[Jitter]) -> Vec<Jitter> {
    let mut still = trunk_bones(input.skeleton);
    if let Ok(legs) = Legs::find(input.skeleton) {
        still.extend(legs.both().iter().flat_map(Leg::bones));
    }
    jitter
        .iter()
        .zip(&input.layout.channels)
        .map(|(j, channel)| match input.skeleton.segment(&channel.bone) {
            Some(Segment::Bone(bone)) if still.contains(&bone) => Jitter { sd_deg: 0.0, ..*j },
            _ => *j,
        })
        .collect()
}

fn root_position(writer: &RootWriter, frame: &[f64]) -> Vector3<f64> {
    writer.position(frame)
}

/// Generates `options.cycles` cycles with our method.
pub fn generate(
    input: GenerationInput<'_>,
    options: &GenerateOptions,
) -> Result<GeneratedWalk, GenerationError> {
    let style = input.style;
    let d = input.layout.len();
    let k = style.state_order.len();
    if k == 0 || style.durations.len() != k {
        return Err(GenerationError::Inconsistent(
            "style has no state durations".into(),
        ));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let n_cycles = options.cycles;
    // 1. Durations and phase.
    let mut lengths = Vec::with_capacity(n_cycles * k);
    let shares: Vec<f64> = style
        .state_order
        .iter()
        .map(|&state| style.durations[state].log_mean.exp())
        .collect();
    for _ in 0..n_cycles {
        match &style.cycle_duration {
            Some(cycle) => {
                let frames = cycle.sample_observed(&mut rng, k * MAX_STATE_FRAMES);
                lengths.extend(split_cycle(frames, &shares));
            }
            None => {
                for &state in &style.state_order {
                    lengths.push(style.durations[state].sample(&mut rng));
                }
            }
        }
    }
    let total: usize = lengths.iter().sum();
    options.check_length(total)?;
    let m = lengths.len();
    let mut anchor_t = Vec::with_capacity(m + 2 * k + 1);
    let mut anchor_phase = Vec::with_capacity(m + 2 * k + 1);
    // One wrapped cycle before and after keeps the phase curve periodic over the clip.
    let mut t = 0.0;
    for j in (0..k).rev() {
        t -= lengths[(m - k + j) % m] as f64;
    }
    for j in 0..m + 2 * k + 1 {
        let index = j as i64 - k as i64;
        anchor_t.push(t);
        anchor_phase.push(index as f64 / k as f64);
        t += lengths[(index.rem_euclid(m as i64)) as usize] as f64;
    }
    let times: Vec<f64> = (0..=total).map(|f| f as f64).collect();
    let phase = monotone_phase(&anchor_t, &anchor_phase, &times);
    // 2. Per-cycle deviations: a random direction in the span of the training cycles' deviations,
    // scaled to unit length, so every cycle departs from the mean about as far as a typical
    // training cycle (a plain Gaussian draw has a long tail of cycles further out than any real
    // one). The constant part of a deviation is a walk's posture, not a cycle's: the walk takes
    // it from one training cycle, and each cycle contributes only its shape.
    let n_dev = style.cycle_deviations.len();
    let weights: Vec<Vec<f64>> = (0..n_cycles)
        .map(|_| {
            let z: Vec<f64> = (0..n_dev)
                .map(|_| StandardNormal.sample(&mut rng))
                .collect();
            let length = z.iter().map(|v| v * v).sum::<f64>().sqrt();
            if length > 0.0 {
                z.iter().map(|v| options.variety * v / length).collect()
            } else {
                vec![0.0; n_dev]
            }
        })
        .collect();
    // Joint angles, then the varied root channels (zero for models without root deviations).
    let posture = posture(style, d, options.variety, &mut rng);
    // Jitter blended into the walk's start over a quarter of a second.
    let seam = (style.frame_rate_hz / 4.0).round() as usize;
    let arm_jitter = on_the_arms(input, &style.jitter);
    let jitter_scale = if options.smooth { 0.0 } else { options.variety };
    let mut jitter = JitterPath::new(&arm_jitter, total, seam, jitter_scale, &mut rng);
    let mut wobble = vec![0.0; style.jitter.len()];
    let deviation = |cycle: usize, p: f64| -> Vec<f64> {
        let mut out = vec![0.0; posture.len()];
        for (w, series) in weights[cycle].iter().zip(&style.cycle_deviations) {
            for (c, (o, v)) in out.iter_mut().zip(series.eval(p)).enumerate() {
                *o += w * (v - series.mean(c));
            }
        }
        for (w, series) in weights[cycle].iter().zip(&style.root_deviations) {
            for (c, (o, v)) in out[d..].iter_mut().zip(series.eval(p)).enumerate() {
                *o += w * (v - series.mean(c));
            }
        }
        out
    };
    let layout = MotionLayout::for_skeleton(input.skeleton);
    let indices = feature_indices(input.skeleton, &layout, input.layout)?;
    let root_writer = RootWriter::new(input.skeleton, &layout);
    let ranges = JointRanges::new(input.skeleton, &layout, &indices, style);
    let mean_turn = style.cycle.mean(d + 6);
    let mut position = Vector3::new(0.0, 0.0, 0.0);
    let mut psi = 0.0f64;
    let mut frames: Vec<Vec<f64>> = Vec::with_capacity(total);
    let mut cycle_starts = Vec::with_capacity(n_cycles);
    for f in 0..total {
        let cumulative = phase[f];
        let cycle = (cumulative.floor().max(0.0) as usize).min(n_cycles - 1);
        let p = (cumulative - cycle as f64).clamp(0.0, 1.0);
        if cycle_starts.len() <= cycle {
            cycle_starts.push(f);
        }
        // A blend of two independent deviations that keeps their variance: weights (1 − s, s)
        // over their root-sum-square (a plain average would halve it mid-cycle, pulling every
        // generated cycle towards the mean).
        let s = p * p * (3.0 - 2.0 * p);
        let norm = ((1.0 - s).powi(2) + s * s).sqrt();
        let here = deviation(cycle, p);
        let next = deviation((cycle + 1) % n_cycles, p);
        let blend: Vec<f64> = here
            .iter()
            .zip(&next)
            .zip(&posture)
            .map(|((a, b), offset)| offset + ((1.0 - s) * a + s * b) / norm)
            .collect();
        let mut values = style.cycle.eval(p);
        for (v, b) in values.iter_mut().zip(&blend) {
            *v += b;
        }
        jitter.next_frame(&mut rng, &mut wobble);
        for (v, w) in values.iter_mut().zip(&wobble) {
            *v += w;
        }
        let mut frame = vec![0.0; layout.width()];
        for (c, &index) in indices.iter().enumerate() {
            frame[index] = ranges.clamp(index, values[c] + ranges.offset(index));
        }
        // 3. Root.
        let tilt = Vector3::new(values[d + 1], values[d + 2], values[d + 3]);
        position.y = values[d];
        let rotation = compose(psi, &tilt);
        root_writer.write(
            &mut frame,
            &position,
            &rotation,
            frames.last().map(Vec::as_slice),
        );
        let rate = phase[f + 1] - phase[f];
        let mid = style.cycle.eval((p + rate / 2.0).rem_euclid(1.0));
        let travel = |c: usize| mid[c] + blend[c];
        let local = Vector3::new(travel(d + 4) * rate, 0.0, travel(d + 5) * rate);
        position += axis_rotation(1, psi) * local;
        psi += (mid[d + 6] - mean_turn) * rate;
        frames.push(frame);
    }
    // 4. Footplants, on the clip extended by wrapped copies so plants across the wrap stay consistent.
    if options.footskate_cleanup {
        let start = frames
            .first()
            .map(|f| root_position(&root_writer, f))
            .unwrap_or_default();
        let shift = position - start;
        let margin = (total / 2).min(160);
        let mut extended = Vec::with_capacity(total + 2 * margin);
        for f in &frames[total - margin..] {
            extended.push(root_writer.translated(f, &(-shift)));
        }
        extended.extend(frames.iter().cloned());
        for f in &frames[..margin] {
            extended.push(root_writer.translated(f, &shift));
        }
        let extended_phase: Vec<f64> = (total - margin..total)
            .chain(0..total)
            .chain(0..margin)
            .map(|f| phase[f])
            .collect();
        clean_footskate(
            input.skeleton,
            &layout,
            &Footing {
                ground_m: style.ground_m,
                stance_drift_m: style.stance_drift_m.unwrap_or(0.0),
            },
            &ranges,
            style.frame_rate_hz,
            Some(&extended_phase),
            &mut extended,
        )?;
        for (frame, cleaned) in frames.iter_mut().zip(&extended[margin..]) {
            frame.clone_from(cleaned);
        }
    }
    Ok(GeneratedWalk::new(
        layout,
        style.frame_rate_hz,
        cycle_starts,
        frames,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cycle_splits_in_proportion_and_adds_up() {
        assert_eq!(split_cycle(100, &[1.0, 1.0, 2.0]), vec![25, 25, 50]);
        assert_eq!(split_cycle(10, &[1.0, 0.0, 1.0]), vec![5, 2, 3]);
        assert_eq!(split_cycle(3, &[1.0, 1.0]), vec![2, 2]);
        assert_eq!(split_cycle(9, &[f64::NAN, -1.0]), vec![5, 4]);
    }
}
