//! The validated Acclaim skeleton (ASF): units, root, bones and their hierarchy.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Metres per CMU file length unit: (1 / 0.45) inch.
pub const CMU_METRES_PER_UNIT: f64 = 0.0254 / 0.45;

/// Unit of angles in an ASF or AMC file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AngleUnit {
    /// Degrees (`deg`, `:DEGREES`).
    Degrees,
    /// Radians (`rad`, `:RADIANS`).
    Radians,
}

impl AngleUnit {
    /// Converts a value in this unit to radians.
    pub fn to_radians(self, value: f64) -> f64 {
        match self {
            AngleUnit::Degrees => value.to_radians(),
            AngleUnit::Radians => value,
        }
    }
}

/// One degree of freedom: a rotation about, or translation along, an axis, or a length change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dof {
    /// Translation along x.
    Tx,
    /// Translation along y.
    Ty,
    /// Translation along z.
    Tz,
    /// Rotation about x.
    Rx,
    /// Rotation about y.
    Ry,
    /// Rotation about z.
    Rz,
    /// Change of bone length.
    L,
}

impl Dof {
    /// Parses a dof token, case-insensitively (`rx`, `TX`, `l`).
    pub fn parse(token: &str) -> Option<Dof> {
        let dof = match token.to_ascii_lowercase().as_str() {
            "tx" => Dof::Tx,
            "ty" => Dof::Ty,
            "tz" => Dof::Tz,
            "rx" => Dof::Rx,
            "ry" => Dof::Ry,
            "rz" => Dof::Rz,
            "l" => Dof::L,
            _ => return None,
        };
        Some(dof)
    }

    /// The lower-case token, as CMU writes bone dofs.
    pub fn as_str(self) -> &'static str {
        match self {
            Dof::Tx => "tx",
            Dof::Ty => "ty",
            Dof::Tz => "tz",
            Dof::Rx => "rx",
            Dof::Ry => "ry",
            Dof::Rz => "rz",
            Dof::L => "l",
        }
    }

    /// The rotation axis (0 = x, 1 = y, 2 = z) when this is a rotation.
    pub fn rotation_axis(self) -> Option<usize> {
        match self {
            Dof::Rx => Some(0),
            Dof::Ry => Some(1),
            Dof::Rz => Some(2),
            _ => None,
        }
    }

    /// The translation axis (0 = x, 1 = y, 2 = z) when this is a translation.
    pub fn translation_axis(self) -> Option<usize> {
        match self {
            Dof::Tx => Some(0),
            Dof::Ty => Some(1),
            Dof::Tz => Some(2),
            _ => None,
        }
    }

    /// Whether the value is an angle (and so in the file's angle unit).
    pub fn is_rotation(self) -> bool {
        self.rotation_axis().is_some()
    }
}

impl fmt::Display for Dof {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The order of three Euler rotations, e.g. `XYZ`: the token names the axes in application order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct AxisOrder(pub [usize; 3]);

impl AxisOrder {
    /// `XYZ`, CMU's order for every bone and the root.
    pub const XYZ: AxisOrder = AxisOrder([0, 1, 2]);

    /// Parses a three-letter token such as `XYZ` or `zyx` (each axis once).
    pub fn parse(token: &str) -> Option<AxisOrder> {
        let bytes = token.as_bytes();
        if bytes.len() != 3 {
            return None;
        }
        let mut axes = [0usize; 3];
        for (slot, byte) in axes.iter_mut().zip(bytes) {
            *slot = match byte.to_ascii_uppercase() {
                b'X' => 0,
                b'Y' => 1,
                b'Z' => 2,
                _ => return None,
            };
        }
        let distinct = axes[0] != axes[1] && axes[1] != axes[2] && axes[0] != axes[2];
        distinct.then_some(AxisOrder(axes))
    }
}

impl fmt::Display for AxisOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for axis in self.0 {
            f.write_str(["X", "Y", "Z"][axis])?;
        }
        Ok(())
    }
}

/// The `:units` section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Units {
    /// Mass multiplier.
    pub mass: f64,
    /// Length multiplier: one file unit is `1 / length` inch (CMU: 0.45).
    pub length: f64,
    /// Unit of `axis`, `orientation` and `limits`.
    pub angle: AngleUnit,
}

impl Units {
    /// Metres per file length unit.
    pub fn metres_per_unit(&self) -> f64 {
        0.0254 / self.length
    }
}

impl Default for Units {
    fn default() -> Self {
        Units {
            mass: 1.0,
            length: 1.0,
            angle: AngleUnit::Degrees,
        }
    }
}

/// The `:root` section: the six root channels and the root's rest placement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Root {
    /// Order of the values on an AMC `root` line (e.g. `TX TY TZ RX RY RZ`); rotations apply in this order.
    pub order: Vec<Dof>,
    /// Euler order of `orientation`.
    pub axis: AxisOrder,
    /// Rest position, in file length units.
    pub position: [f64; 3],
    /// Rest orientation, in the skeleton's angle unit.
    pub orientation: [f64; 3],
}

/// One bone of `:bonedata`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bone {
    /// The `id` value (informative only).
    pub id: Option<i64>,
    /// Unique bone name.
    pub name: String,
    /// Unit direction in global rest-pose coordinates.
    pub direction: [f64; 3],
    /// Length in file units.
    pub length: f64,
    /// Local frame as Euler angles, in the skeleton's angle unit.
    pub axis: [f64; 3],
    /// Euler order of `axis`.
    pub axis_order: AxisOrder,
    /// Degrees of freedom, in the order of their values on an AMC line.
    pub dofs: Vec<Dof>,
    /// One `(min, max)` pair per dof, in the skeleton's angle unit for rotations.
    pub limits: Vec<(f64, f64)>,
    /// Optional `bodymass`.
    pub bodymass: Option<f64>,
    /// Optional `cofmass`.
    pub cofmass: Option<f64>,
    /// Index of the parent bone, `None` when the parent is the root.
    pub parent: Option<usize>,
}

/// Which node a motion channel or hierarchy entry refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Segment {
    /// The root.
    Root,
    /// A bone, by index into [`Skeleton::bones`].
    Bone(usize),
}

/// A validated ASF skeleton: every bone is reachable from the root exactly once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    /// `:version`.
    pub version: Option<String>,
    /// `:name`.
    pub name: Option<String>,
    /// `:units`.
    pub units: Units,
    /// `:documentation` lines.
    pub documentation: Vec<String>,
    /// `:root`.
    pub root: Root,
    /// Bones in file order.
    pub bones: Vec<Bone>,
    /// Bone indices in an order where every parent comes before its children.
    pub topological_order: Vec<usize>,
}

impl Skeleton {
    /// The index of the bone called `name`.
    pub fn bone_index(&self, name: &str) -> Option<usize> {
        self.bones.iter().position(|bone| bone.name == name)
    }

    /// The segment called `name` (`root` or a bone).
    pub fn segment(&self, name: &str) -> Option<Segment> {
        if name == "root" {
            Some(Segment::Root)
        } else {
            self.bone_index(name).map(Segment::Bone)
        }
    }

    /// The name of a segment.
    pub fn segment_name(&self, segment: Segment) -> &str {
        match segment {
            Segment::Root => "root",
            Segment::Bone(index) => &self.bones[index].name,
        }
    }

    /// The dofs of a segment, in AMC value order.
    pub fn segment_dofs(&self, segment: Segment) -> &[Dof] {
        match segment {
            Segment::Root => &self.root.order,
            Segment::Bone(index) => &self.bones[index].dofs,
        }
    }

    /// The segments that carry values in an AMC frame: the root, then bones with dofs in file order.
    pub fn animated_segments(&self) -> Vec<Segment> {
        std::iter::once(Segment::Root)
            .chain(
                self.bones
                    .iter()
                    .enumerate()
                    .filter(|(_, bone)| !bone.dofs.is_empty())
                    .map(|(index, _)| Segment::Bone(index)),
            )
            .collect()
    }

    /// Indices of the bones whose parent is `parent`.
    pub fn children(&self, parent: Segment) -> impl Iterator<Item = usize> + '_ {
        let wanted = match parent {
            Segment::Root => None,
            Segment::Bone(index) => Some(index),
        };
        self.bones
            .iter()
            .enumerate()
            .filter(move |(_, bone)| bone.parent == wanted)
            .map(|(index, _)| index)
    }
}
