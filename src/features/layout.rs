//! The feature channel layout: which bone and dof each feature column holds.

use crate::mocap::{Segment, Skeleton};
use serde::{Deserialize, Serialize};
use std::fmt;

/// One feature column: a rotation dof of a named bone, or a plain named data column.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Channel {
    /// Bone name, as in the ASF (or the column's name for plain feature matrices).
    pub bone: String,
    /// Dof token (`rx`, `ry`, `rz`); `None` for a plain data column.
    pub dof: Option<crate::mocap::Dof>,
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.dof {
            Some(dof) => write!(f, "{}.{}", self.bone, dof),
            None => f.write_str(&self.bone),
        }
    }
}

/// The ordered feature channels; two walks are comparable only when their layouts are equal.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct FeatureLayout {
    /// Columns in order.
    pub channels: Vec<Channel>,
}

impl FeatureLayout {
    /// The joint-angle layout of a skeleton: every rotation dof of every bone, root excluded,
    /// in skeleton bone order then dof order (56 channels for CMU skeletons).
    pub fn joint_angles(skeleton: &Skeleton) -> FeatureLayout {
        let channels = skeleton
            .animated_segments()
            .into_iter()
            .filter_map(|segment| match segment {
                Segment::Root => None,
                Segment::Bone(index) => Some(&skeleton.bones[index]),
            })
            .flat_map(|bone| {
                bone.dofs
                    .iter()
                    .filter(|dof| dof.is_rotation())
                    .map(|&dof| Channel {
                        bone: bone.name.clone(),
                        dof: Some(dof),
                    })
            })
            .collect();
        FeatureLayout { channels }
    }

    /// `columns` plain data columns named `c0`, `c1`, … (for feature matrices from files).
    pub fn columns(columns: usize) -> FeatureLayout {
        FeatureLayout {
            channels: (0..columns)
                .map(|i| Channel {
                    bone: format!("c{i}"),
                    dof: None,
                })
                .collect(),
        }
    }

    /// Number of feature dimensions.
    pub fn len(&self) -> usize {
        self.channels.len()
    }

    /// Whether the layout has no channels.
    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }

    /// Channels of `self` missing from `other`, and of `other` missing from `self`.
    pub fn difference(&self, other: &FeatureLayout) -> (Vec<Channel>, Vec<Channel>) {
        let missing = self
            .channels
            .iter()
            .filter(|c| !other.channels.contains(c))
            .cloned()
            .collect();
        let extra = other
            .channels
            .iter()
            .filter(|c| !self.channels.contains(c))
            .cloned()
            .collect();
        (missing, extra)
    }
}
