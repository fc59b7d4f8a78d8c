//! A two-sample test on short windows of joint positions: how well does a nearest-neighbour
//! classifier tell generated walks from real ones of the same person? 0.5 is chance.
//!
//! A window is [`WINDOW_POSES`] poses [`POSE_SPACING_S`] apart: every joint relative to the root,
//! turned into the heading of the window's first pose, plus the root's travel and height, so both
//! the pose and how fast it changes count. Each window is classified by its nearest neighbour among
//! the windows of *other* walks (overlapping windows of one walk would give each other away), with
//! both classes subsampled evenly to the same number of windows.

use crate::generation::root::heading;
use crate::mocap::Pose;
use nalgebra::Vector3;

/// Poses per window.
pub const WINDOW_POSES: usize = 5;
/// Time between the poses of a window (s).
pub const POSE_SPACING_S: f64 = 0.05;
/// Time between the starts of consecutive windows (s).
pub const WINDOW_STRIDE_S: f64 = 0.1;

/// The windows of one walk, from the pose of each frame ([`walk_poses`](super::walk_poses)).
pub fn position_windows(poses: &[Pose], frame_rate_hz: f64) -> Vec<Vec<f64>> {
    let spacing = ((POSE_SPACING_S * frame_rate_hz).round() as usize).max(1);
    let stride = ((WINDOW_STRIDE_S * frame_rate_hz).round() as usize).max(1);
    let span = spacing * (WINDOW_POSES - 1);
    if poses.len() <= span {
        return Vec::new();
    }
    (0..poses.len() - span)
        .step_by(stride)
        .map(|start| {
            let first = &poses[start];
            let psi = heading(&first.rotations[0]);
            let (s, c) = psi.sin_cos();
            // Into the heading frame: rotate by -psi about y.
            let turn = |v: Vector3<f64>| Vector3::new(c * v.x - s * v.z, v.y, s * v.x + c * v.z);
            let origin = Vector3::new(first.positions[0].x, 0.0, first.positions[0].z);
            let mut out = Vec::new();
            for k in 0..WINDOW_POSES {
                let pose = &poses[start + k * spacing];
                let root = pose.positions[0];
                let travel = turn(root - origin);
                out.extend([travel.x, travel.y, travel.z]);
                for p in pose.positions.iter().skip(1) {
                    let local = turn(p - root);
                    out.extend([local.x, local.y, local.z]);
                }
            }
            out
        })
        .collect()
}

/// Every `len / keep`-th window index of `n` windows, `keep` of them.
fn even_subsample(n: usize, keep: usize) -> Vec<usize> {
    if keep >= n {
        return (0..n).collect();
    }
    (0..keep).map(|i| i * n / keep).collect()
}

fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum()
}

/// `(class, walk, window)` of every window of one side.
fn flatten(side: &[Vec<Vec<f64>>], class: usize, offset: usize) -> Vec<(usize, usize, &Vec<f64>)> {
    side.iter()
        .enumerate()
        .flat_map(|(w, windows)| windows.iter().map(move |x| (class, offset + w, x)))
        .collect()
}

/// Leave-one-walk-out 1-NN accuracy at telling `generated` windows from `real` ones, each given as
/// windows per walk; `None` unless both sides have windows from at least two walks.
pub fn nearest_neighbour_accuracy(
    real: &[Vec<Vec<f64>>],
    generated: &[Vec<Vec<f64>>],
) -> Option<f64> {
    let walks_with_windows = |side: &[Vec<Vec<f64>>]| side.iter().filter(|w| !w.is_empty()).count();
    if walks_with_windows(real) < 2 || walks_with_windows(generated) < 2 {
        return None;
    }
    // (class, walk, window)
    let real_all = flatten(real, 0, 0);
    let generated_all = flatten(generated, 1, real.len());
    let keep = real_all.len().min(generated_all.len());
    let mut pool: Vec<(usize, usize, &Vec<f64>)> = Vec::with_capacity(2 * keep);
    for side in [&real_all, &generated_all] {
        pool.extend(
            even_subsample(side.len(), keep)
                .into_iter()
                .map(|i| side[i]),
        );
    }
    let correct = pool
        .iter()
        .filter(|(class, walk, x)| {
            pool.iter()
                .filter(|(_, other, _)| other != walk)
                .min_by(|a, b| squared_distance(x, a.2).total_cmp(&squared_distance(x, b.2)))
                .is_some_and(|nearest| nearest.0 == *class)
        })
        .count();
    Some(correct as f64 / pool.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walks(centre: f64, count: usize) -> Vec<Vec<Vec<f64>>> {
        (0..count)
            .map(|w| {
                (0..20)
                    .map(|i| vec![centre + 0.01 * ((i * 7 + w * 3) % 11) as f64])
                    .collect()
            })
            .collect()
    }

    #[test]
    fn separated_samples_are_told_apart_and_equal_ones_are_not() {
        let apart = nearest_neighbour_accuracy(&walks(0.0, 3), &walks(5.0, 3)).unwrap();
        assert_eq!(apart, 1.0);
        let same = nearest_neighbour_accuracy(&walks(0.0, 3), &walks(0.0, 3)).unwrap();
        assert!(same < 0.7, "{same}");
        assert!(nearest_neighbour_accuracy(&walks(0.0, 1), &walks(0.0, 3)).is_none());
    }
}
