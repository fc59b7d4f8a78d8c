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

/// What the feature columns are, and so how they are computed from a walk.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeatureKind {
    /// Channels of the motion itself: the skeleton's joint angles (or plain data columns); a
    /// model in this layout scores walks of the same skeleton layout only.
    #[default]
    JointAngles,
    /// Directions of the body's segments from forward kinematics, the same for every rig
    /// ([`segment_layout`](super::segment_layout)).
    Segments,
}

impl FeatureKind {
    /// Its name in options (`joint-angles`, `segments`).
    pub fn name(self) -> &'static str {
        match self {
            FeatureKind::JointAngles => "joint-angles",
            FeatureKind::Segments => "segments",
        }
    }

    /// Whether this is the default kind (so that it is left out of model files).
    pub fn is_default(&self) -> bool {
        *self == FeatureKind::default()
    }
}

impl fmt::Display for FeatureKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for FeatureKind {
    type Err = String;

    fn from_str(text: &str) -> Result<FeatureKind, String> {
        match text.trim().replace('_', "-").to_ascii_lowercase().as_str() {
            "joint-angles" | "angles" => Ok(FeatureKind::JointAngles),
            "segments" => Ok(FeatureKind::Segments),
            _ => Err(format!(
                "unknown feature layout `{text}` (joint-angles or segments)"
            )),
        }
    }
}

/// The ordered feature channels; two walks are comparable only when their layouts are equal.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct FeatureLayout {
    /// Columns in order.
    pub channels: Vec<Channel>,
    /// What the columns are (joint angles when absent from a file).
    #[serde(default, skip_serializing_if = "FeatureKind::is_default")]
    pub kind: FeatureKind,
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
        FeatureLayout {
            channels,
            kind: FeatureKind::JointAngles,
        }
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
            kind: FeatureKind::JointAngles,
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
