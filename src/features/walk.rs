//! A walk's features in any layout: joint angles read from its motion, segment directions from
//! its skeleton's forward kinematics.

use super::error::FeatureError;
use super::extract::extract_features;
use super::layout::{FeatureKind, FeatureLayout};
use super::segments::{segment_features, segment_layout};
use crate::mocap::{Motion, Skeleton};
use nalgebra::DMatrix;

/// The features of `motion` (captured on `skeleton`) in `layout`.
pub fn walk_features(
    skeleton: &Skeleton,
    motion: &Motion,
    layout: &FeatureLayout,
) -> Result<DMatrix<f64>, FeatureError> {
    match layout.kind {
        FeatureKind::JointAngles => extract_features(motion, layout),
        FeatureKind::Segments => {
            let own = segment_layout();
            if *layout != own {
                let (missing, extra) = layout.difference(&own);
                return Err(FeatureError::LayoutMismatch { missing, extra });
            }
            segment_features(skeleton, motion)
        }
    }
}
