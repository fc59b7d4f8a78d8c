//! Rig-independent gait features: the directions of the body's major segments in a
//! heading-aligned body frame, computed from joint positions by forward kinematics.
//!
//! Joint frames, rest poses and bone lengths differ from rig to rig (an ASF and its BVH
//! conversion share none of them), but where the hips, knees, ankles, toes, shoulders, elbows,
//! wrists, neck and head are is a fact of the capture. Each frame is turned into a body frame: up
//! (the rig's rest-pose trunk axis, snapped to a world axis), lateral (the right hip to the left
//! hip, made horizontal) and forward (lateral × up). Every segment contributes its unit direction
//! in that frame, a continuous representation without Euler singularities; the pelvis contributes
//! its tilt (the vertical part of its lateral line), the shoulder line the trunk's twist. Lengths
//! never enter. Components are in degree-equivalents (the unit vector times 180/π, so a small turn
//! of a segment moves a component by about its angle in degrees), the scale the training
//! normalisation's floors are set for.

use super::error::FeatureError;
use super::layout::{Channel, FeatureKind, FeatureLayout};
use crate::mocap::{Kinematics, Motion, Skeleton, segment_aliases, segment_bone};
use nalgebra::{DMatrix, Vector3};

/// A place on the body: where an ASF segment (or the bone playing it) starts or ends.
#[derive(Debug, Clone, Copy)]
enum Landmark {
    Start(&'static str),
    End(&'static str),
    /// Midway between where two segments start.
    MidStart(&'static str, &'static str),
}

/// One segment of the layout: its name, the landmarks it runs between, and which components of
/// its direction (0 lateral, 1 up, 2 forward) are features.
struct SegmentSpec {
    name: &'static str,
    from: Landmark,
    to: Landmark,
    components: &'static [usize],
}

use Landmark::{End, MidStart, Start};

const ALL: &[usize] = &[0, 1, 2];

/// The segments, in feature order.
const SEGMENTS: &[SegmentSpec] = &[
    SegmentSpec {
        name: "pelvis",
        from: Start("rfemur"),
        to: Start("lfemur"),
        components: &[1],
    },
    SegmentSpec {
        name: "shoulders",
        from: Start("rhumerus"),
        to: Start("lhumerus"),
        components: ALL,
    },
    SegmentSpec {
        name: "neck",
        from: Start("lowerneck"),
        to: Start("head"),
        components: ALL,
    },
    SegmentSpec {
        name: "head",
        from: Start("head"),
        to: End("head"),
        components: ALL,
    },
    SegmentSpec {
        name: "thigh_l",
        from: Start("lfemur"),
        to: Start("ltibia"),
        components: ALL,
    },
    SegmentSpec {
        name: "thigh_r",
        from: Start("rfemur"),
        to: Start("rtibia"),
        components: ALL,
    },
    SegmentSpec {
        name: "shank_l",
        from: Start("ltibia"),
        to: Start("lfoot"),
        components: ALL,
    },
    SegmentSpec {
        name: "shank_r",
        from: Start("rtibia"),
        to: Start("rfoot"),
        components: ALL,
    },
    SegmentSpec {
        name: "foot_l",
        from: Start("lfoot"),
        to: End("lfoot"),
        components: ALL,
    },
    SegmentSpec {
        name: "foot_r",
        from: Start("rfoot"),
        to: End("rfoot"),
        components: ALL,
    },
    SegmentSpec {
        name: "upper_arm_l",
        from: Start("lhumerus"),
        to: Start("lradius"),
        components: ALL,
    },
    SegmentSpec {
        name: "upper_arm_r",
        from: Start("rhumerus"),
        to: Start("rradius"),
        components: ALL,
    },
    SegmentSpec {
        name: "forearm_l",
        from: Start("lradius"),
        to: End("lradius"),
        components: ALL,
    },
    SegmentSpec {
        name: "forearm_r",
        from: Start("rradius"),
        to: End("rradius"),
        components: ALL,
    },
];

/// The rest pose's up runs from between the hips to the base of the neck. That line is no
/// feature: where a rig puts the base of the neck depends on how it divides the spine (Hahne's
/// conversions fold the ASF's thorax away, moving it by the thorax's length), whereas every
/// segment of the layout runs between joints that all rigs place alike.
const UP_FROM: Landmark = MidStart("lfemur", "rfemur");
const UP_TO: Landmark = Start("lowerneck");

/// Names of the direction components.
const COMPONENTS: [&str; 3] = ["lateral", "up", "forward"];

/// Degree-equivalents per unit of a direction component.
const DEGREES_PER_UNIT: f64 = 180.0 / std::f64::consts::PI;

/// Shortest rest-pose distance (metres) between a segment's landmarks: below it the segment has
/// no direction.
const MIN_SEGMENT_M: f64 = 1e-4;

/// What each ASF segment is called in words, for errors.
fn describe(segment: &str) -> &'static str {
    match segment {
        "lfemur" => "left thigh",
        "rfemur" => "right thigh",
        "ltibia" => "left shank",
        "rtibia" => "right shank",
        "lfoot" => "left foot",
        "rfoot" => "right foot",
        "lowerneck" => "neck",
        "head" => "head",
        "lhumerus" => "left upper arm",
        "rhumerus" => "right upper arm",
        "lradius" => "left forearm",
        "rradius" => "right forearm",
        _ => "segment",
    }
}

/// The segment-direction layout (40 channels), the same for every rig.
pub fn segment_layout() -> FeatureLayout {
    let channels = SEGMENTS
        .iter()
        .flat_map(|segment| {
            segment.components.iter().map(|&c| Channel {
                bone: format!("{}.{}", segment.name, COMPONENTS[c]),
                dof: None,
            })
        })
        .collect();
    FeatureLayout {
        channels,
        kind: FeatureKind::Segments,
    }
}

/// A skeleton's landmarks resolved to joint indices of its [`Kinematics`] poses.
#[derive(Debug, Clone)]
pub struct SegmentRig {
    kinematics: Kinematics,
    /// Per segment, its from and to landmarks (each one or two joints to average).
    ends: Vec<([usize; 2], [usize; 2])>,
    up: Vector3<f64>,
}

impl SegmentRig {
    /// Finds the segments the layout needs in `skeleton` (under ASF or other rigs' names); a
    /// missing segment, or one of no length, is refused by name.
    pub fn new(skeleton: &Skeleton, motion: &Motion) -> Result<SegmentRig, FeatureError> {
        let bone = |segment: &'static str| {
            segment_bone(skeleton, segment).ok_or_else(|| FeatureError::MissingSegment {
                segment: describe(segment).to_string(),
                names: std::iter::once(segment)
                    .chain(segment_aliases(segment).iter().copied())
                    .map(str::to_string)
                    .collect(),
            })
        };
        let start = |segment| -> Result<usize, FeatureError> {
            Ok(skeleton.bones[bone(segment)?].parent.map_or(0, |p| p + 1))
        };
        let joints = |landmark: Landmark| -> Result<[usize; 2], FeatureError> {
            Ok(match landmark {
                Start(segment) => [start(segment)?; 2],
                End(segment) => [bone(segment)? + 1; 2],
                MidStart(a, b) => [start(a)?, start(b)?],
            })
        };
        let ends = SEGMENTS
            .iter()
            .map(|segment| Ok((joints(segment.from)?, joints(segment.to)?)))
            .collect::<Result<Vec<_>, FeatureError>>()?;
        let kinematics = Kinematics::new(skeleton, &motion.layout);
        let rest = kinematics.rest_pose().positions;
        for (segment, (from, to)) in SEGMENTS.iter().zip(&ends) {
            if (place(&rest, *to) - place(&rest, *from)).norm() < MIN_SEGMENT_M {
                return Err(FeatureError::SegmentWithoutLength(segment.name.to_string()));
            }
        }
        let up = snap_to_axis(place(&rest, joints(UP_TO)?) - place(&rest, joints(UP_FROM)?));
        Ok(SegmentRig {
            kinematics,
            ends,
            up,
        })
    }

    /// The features of every frame of `motion` (rows = frames, columns = [`segment_layout`]).
    pub fn features(&self, motion: &Motion) -> DMatrix<f64> {
        let width: usize = SEGMENTS.iter().map(|s| s.components.len()).sum();
        let mut features = DMatrix::zeros(motion.frames(), width);
        let mut lateral_previous = any_perpendicular(self.up);
        for (row, frame) in motion.iter_frames().enumerate() {
            let positions = self.kinematics.pose(frame, motion.angle_unit).positions;
            let (from, to) = self.ends[0];
            let hips = place(&positions, to) - place(&positions, from);
            let horizontal = hips - self.up * hips.dot(&self.up);
            let lateral = horizontal.try_normalize(1e-9).unwrap_or(lateral_previous);
            lateral_previous = lateral;
            let forward = lateral.cross(&self.up);
            let axes = [lateral, self.up, forward];
            let mut column = 0;
            for (segment, (from, to)) in SEGMENTS.iter().zip(&self.ends) {
                let span = place(&positions, *to) - place(&positions, *from);
                let direction = span.try_normalize(1e-12).unwrap_or(self.up);
                for &c in segment.components {
                    features[(row, column)] = direction.dot(&axes[c]) * DEGREES_PER_UNIT;
                    column += 1;
                }
            }
        }
        features
    }
}

/// The segment features of a walk on its own skeleton.
pub fn segment_features(
    skeleton: &Skeleton,
    motion: &Motion,
) -> Result<DMatrix<f64>, FeatureError> {
    Ok(SegmentRig::new(skeleton, motion)?.features(motion))
}

fn place(positions: &[Vector3<f64>], joints: [usize; 2]) -> Vector3<f64> {
    let at = |j: usize| positions.get(j).copied().unwrap_or_else(Vector3::zeros);
    (at(joints[0]) + at(joints[1])) * 0.5
}

/// The world axis (with sign) nearest to `v`.
fn snap_to_axis(v: Vector3<f64>) -> Vector3<f64> {
    let axis = v.iamax();
    let mut snapped = Vector3::zeros();
    snapped[axis] = if v[axis] < 0.0 { -1.0 } else { 1.0 };
    snapped
}

/// A unit vector perpendicular to the axis `up`.
fn any_perpendicular(up: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(up.y.abs(), up.z.abs(), up.x.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_names_every_component_once() {
        let layout = segment_layout();
        assert_eq!(layout.len(), 40);
        let mut names: Vec<String> = layout.channels.iter().map(|c| c.bone.clone()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), 40);
        assert_eq!(layout.kind, FeatureKind::Segments);
    }

    #[test]
    fn up_snaps_to_the_nearest_axis() {
        assert_eq!(snap_to_axis(Vector3::new(0.1, -0.9, 0.2)), -Vector3::y());
        assert_eq!(any_perpendicular(Vector3::y()).dot(&Vector3::y()), 0.0);
        assert_eq!(any_perpendicular(Vector3::z()).dot(&Vector3::z()), 0.0);
    }
}
