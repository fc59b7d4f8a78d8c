//! Motion to a feature matrix: one row per frame, joint angles in degrees, each channel unwrapped and
//! re-centred on its median.

use super::error::FeatureError;
use super::layout::FeatureLayout;
use crate::mocap::{AngleUnit, Motion};
use nalgebra::DMatrix;

/// Extracts the `layout` channels of every frame (degrees, unwrapped per channel).
pub fn extract_features(
    motion: &Motion,
    layout: &FeatureLayout,
) -> Result<DMatrix<f64>, FeatureError> {
    if layout.kind == super::layout::FeatureKind::Segments {
        return Err(FeatureError::NeedsSkeleton);
    }
    let mut columns = Vec::with_capacity(layout.len());
    let mut missing = Vec::new();
    for channel in &layout.channels {
        let found = motion
            .layout
            .segment_index(&channel.bone)
            .and_then(|index| {
                let segment = &motion.layout.segments[index];
                let position = segment.dofs.iter().position(|&d| Some(d) == channel.dof)?;
                Some(segment.offset + position)
            });
        match found {
            Some(index) => columns.push(index),
            None => missing.push(channel.clone()),
        }
    }
    if !missing.is_empty() {
        return Err(FeatureError::LayoutMismatch {
            missing,
            extra: Vec::new(),
        });
    }
    let to_degrees = |value: f64| match motion.angle_unit {
        AngleUnit::Degrees => value,
        AngleUnit::Radians => value.to_degrees(),
    };
    let frames = motion.frames();
    let mut features = DMatrix::from_fn(frames, columns.len(), |row, col| {
        to_degrees(motion.frame(row)[columns[col]])
    });
    for mut column in features.column_iter_mut() {
        unwrap_degrees(column.as_mut_slice());
        recentre_degrees(column.as_mut_slice());
    }
    Ok(features)
}

/// Shifts an unwrapped channel by whole turns so that its median lies in (−180°, 180°]: the same
/// posture then has the same value in every walk, whatever the first frame's wrap was.
pub fn recentre_degrees(values: &mut [f64]) {
    if values.is_empty() {
        return;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[(sorted.len() - 1) / 2];
    let turns = (median / 360.0).round();
    if turns != 0.0 {
        values.iter_mut().for_each(|v| *v -= 360.0 * turns);
    }
}

/// Removes ±360° jumps so consecutive values differ by at most 180°.
pub fn unwrap_degrees(values: &mut [f64]) {
    let mut shift = 0.0;
    for index in 1..values.len() {
        let raw_previous = values[index - 1] - shift;
        let step = values[index] - raw_previous;
        shift += -360.0 * (step / 360.0).round();
        values[index] += shift;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrap_removes_full_turns() {
        let mut values = vec![170.0, 179.0, -179.0, -170.0, 175.0];
        unwrap_degrees(&mut values);
        assert_eq!(values, vec![170.0, 179.0, 181.0, 190.0, 175.0]);
    }

    #[test]
    fn recentring_brings_the_median_within_half_a_turn() {
        let mut values = vec![400.0, 410.0, 30.0 + 360.0];
        recentre_degrees(&mut values);
        assert_eq!(values, vec![40.0, 50.0, 30.0]);
        let mut small = vec![-170.0, 170.0];
        recentre_degrees(&mut small);
        assert_eq!(small, vec![-170.0, 170.0]);
    }

    #[test]
    fn unwrap_keeps_smooth_signals() {
        let mut values = vec![-10.0, 0.0, 10.0, 20.0];
        unwrap_degrees(&mut values);
        assert_eq!(values, vec![-10.0, 0.0, 10.0, 20.0]);
    }
}
