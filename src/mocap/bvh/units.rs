//! The length unit of a BVH rig, which the format does not record, judged from the rig's size.

use super::hierarchy::Bvh;
use crate::mocap::CMU_METRES_PER_UNIT;
use nalgebra::Vector3;

/// A length unit a BVH file may be written in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LengthUnit {
    /// Metres per file unit.
    pub metres: f64,
    /// Its name, for warnings and reports.
    pub name: &'static str,
}

/// Judges the unit from the largest extent of the rest pose (joints and end sites), taking a
/// person to be between about 0.3 and 3 m in size: under 5 units it is metres, under 60 the CMU
/// ASF unit (1/0.45 inch, as in Hahne's conversions), under 600 centimetres, else millimetres.
pub fn judge_length_unit(bvh: &Bvh) -> LengthUnit {
    let extent = rest_extent(bvh);
    let (metres, name) = if extent < 5.0 {
        (1.0, "metres")
    } else if extent < 60.0 {
        (CMU_METRES_PER_UNIT, "CMU units (1/0.45 inch)")
    } else if extent < 600.0 {
        (0.01, "centimetres")
    } else {
        (0.001, "millimetres")
    };
    LengthUnit { metres, name }
}

/// The largest side of the box around the rest pose.
fn rest_extent(bvh: &Bvh) -> f64 {
    let mut positions: Vec<Vector3<f64>> = Vec::with_capacity(bvh.joints.len());
    let mut low = Vector3::repeat(f64::INFINITY);
    let mut high = Vector3::repeat(f64::NEG_INFINITY);
    for joint in &bvh.joints {
        let at = joint.parent.map_or(Vector3::zeros(), |p| positions[p]) + joint.offset;
        positions.push(at);
        for point in std::iter::once(at).chain(joint.end_site.map(|e| at + e)) {
            low = low.inf(&point);
            high = high.sup(&point);
        }
    }
    (high - low).max().max(0.0)
}
