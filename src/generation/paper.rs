//! The paper's generator (Adam & Amershi 2004, section 3.2), reproduced as published.
//!
//! States are visited in the order the transition matrix implies (each state's largest
//! off-diagonal entry names its successor); each state lasts `round(1 / (1 - a_ii))` frames, during
//! which the pose moves linearly from the state's mean to the next state's mean (in raw angles, via
//! the normalisation's inverse). The root's travel is re-inserted from a real training walk (its
//! displacement over one generated cycle, spread linearly), with the walk's mean height and
//! orientation. It slides and floats: that is the point of showing it.

use super::error::GenerationError;
use super::generate::{GenerateOptions, GeneratedWalk, GenerationInput};
use super::style::{paper_state_frames, state_order};
use crate::features::FeatureLayout;
use crate::mocap::{MotionLayout, Segment, Skeleton};

/// Index of each feature channel in `layout`.
pub fn feature_indices(
    skeleton: &Skeleton,
    layout: &MotionLayout,
    features: &FeatureLayout,
) -> Result<Vec<usize>, GenerationError> {
    features
        .channels
        .iter()
        .map(|c| {
            skeleton
                .segment(&c.bone)
                .zip(c.dof)
                .and_then(|(segment, dof)| layout.channel(segment, dof))
                .ok_or_else(|| GenerationError::MissingBone(c.to_string()))
        })
        .collect()
}

/// Generates `options.cycles` cycles with the paper's method.
pub fn generate(
    input: GenerationInput<'_>,
    options: &GenerateOptions,
) -> Result<GeneratedWalk, GenerationError> {
    let hmm = input.hmm;
    let k = hmm.n_states();
    let layout = MotionLayout::for_skeleton(input.skeleton);
    let indices = feature_indices(input.skeleton, &layout, input.layout)?;
    let means = input.normalisation.invert(&hmm.means().transpose())?;
    let order = state_order(hmm.transmat(), 0);
    let frames_per_state = paper_state_frames(hmm);
    let root = layout
        .segments
        .iter()
        .find(|s| s.segment == Segment::Root)
        .ok_or_else(|| GenerationError::Inconsistent("layout has no root".into()))?;
    let paper = &input.style.paper_root;
    if paper.start.len() != root.dofs.len() {
        return Err(GenerationError::Inconsistent(
            "style's root has other channels".into(),
        ));
    }
    let per_cycle: usize = order.iter().map(|&s| frames_per_state[s]).sum();
    options.check_length(per_cycle.saturating_mul(options.cycles))?;
    let mut frames = Vec::with_capacity(per_cycle * options.cycles);
    let mut cycle_starts = Vec::new();
    for _ in 0..options.cycles {
        cycle_starts.push(frames.len());
        for p in 0..order.len() {
            let (s, next) = (order[p], order[(p + 1) % order.len()]);
            let n = frames_per_state[s];
            for f in 0..n {
                let alpha = f as f64 / n as f64;
                let t = frames.len() as f64;
                let mut frame = vec![0.0; layout.width()];
                for (c, &index) in indices.iter().enumerate() {
                    frame[index] = means[(s, c)] + (means[(next, c)] - means[(s, c)]) * alpha;
                }
                for (j, dof) in root.dofs.iter().enumerate() {
                    frame[root.offset + j] = match dof.translation_axis() {
                        Some(1) | None => paper.mean[j],
                        Some(_) => paper.start[j] + paper.per_frame[j] * t,
                    };
                }
                frames.push(frame);
            }
        }
    }
    debug_assert!(k == order.len());
    Ok(GeneratedWalk::new(
        layout,
        input.style.frame_rate_hz,
        cycle_starts,
        frames,
    ))
}
