//! Root motion in the heading frame: decomposing captured root poses, and turning a generated root
//! pose back into the skeleton's six AMC root channels.
//!
//! Heading `ψ` is the yaw of the pelvis's forward (+z) axis; the remaining tilt `Ry(−ψ) R` is kept
//! as a rotation vector. Velocities are expressed in the heading frame so they can be integrated
//! along any path.

use crate::mocap::bvh::{euler_angles, unwrap_towards};
use crate::mocap::{AxisOrder, MotionLayout, Segment, Skeleton, axis_rotation, euler_rotation};
use nalgebra::{Matrix3, Rotation3, Vector3};

/// Heading (rad) of a root rotation: the yaw of its +z axis.
pub fn heading(rotation: &Matrix3<f64>) -> f64 {
    rotation[(0, 2)].atan2(rotation[(2, 2)])
}

/// The tilt left after removing heading `psi`, as a rotation vector.
pub fn tilt(rotation: &Matrix3<f64>, psi: f64) -> Vector3<f64> {
    let local = axis_rotation(1, -psi) * rotation;
    Rotation3::from_matrix_unchecked(local).scaled_axis()
}

/// The rotation with heading `psi` and tilt `tilt`.
pub fn compose(psi: f64, tilt: &Vector3<f64>) -> Matrix3<f64> {
    axis_rotation(1, psi) * *Rotation3::from_scaled_axis(*tilt).matrix()
}

/// Writes a root pose (position in metres, global rotation) into a frame's root channels.
#[derive(Debug, Clone)]
pub struct RootWriter {
    translations: Vec<(usize, usize)>,
    rotations: Vec<(usize, usize)>,
    order: Option<AxisOrder>,
    axis_frame: Matrix3<f64>,
    rest_m: Vector3<f64>,
    metres_per_unit: f64,
    to_unit: f64,
}

impl RootWriter {
    /// Prepares the root channels of `layout` for `skeleton`.
    pub fn new(skeleton: &Skeleton, layout: &MotionLayout) -> RootWriter {
        let units = skeleton.units;
        let mut translations = Vec::new();
        let mut rotations = Vec::new();
        let mut axes = Vec::new();
        for &dof in &skeleton.root.order {
            if let Some(index) = layout.channel(Segment::Root, dof) {
                if let Some(axis) = dof.translation_axis() {
                    translations.push((axis, index));
                } else if let Some(axis) = dof.rotation_axis() {
                    rotations.push((axis, index));
                    axes.push(axis);
                }
            }
        }
        let order = (axes.len() == 3).then(|| AxisOrder([axes[0], axes[1], axes[2]]));
        let radians = skeleton.root.orientation.map(|a| units.angle.to_radians(a));
        RootWriter {
            translations,
            rotations,
            order,
            axis_frame: euler_rotation(skeleton.root.axis, radians),
            rest_m: Vector3::from(skeleton.root.position) * units.metres_per_unit(),
            metres_per_unit: units.metres_per_unit(),
            to_unit: 1.0,
        }
        .with_degrees()
    }

    fn with_degrees(mut self) -> Self {
        self.to_unit = 180.0 / std::f64::consts::PI;
        self
    }

    /// The root position (metres) stored in a frame's translation channels.
    pub fn position(&self, frame: &[f64]) -> Vector3<f64> {
        let mut p = self.rest_m;
        for &(axis, index) in &self.translations {
            p[axis] += frame[index] * self.metres_per_unit;
        }
        p
    }

    /// A copy of `frame` with the root moved horizontally by `shift_m` (its y is ignored).
    pub fn translated(&self, frame: &[f64], shift_m: &Vector3<f64>) -> Vec<f64> {
        let mut out = frame.to_vec();
        for &(axis, index) in &self.translations {
            if axis != 1 {
                out[index] += shift_m[axis] / self.metres_per_unit;
            }
        }
        out
    }

    /// Sets the root channels of `frame` (degrees); rotations are unwrapped towards `previous`.
    pub fn write(
        &self,
        frame: &mut [f64],
        position_m: &Vector3<f64>,
        rotation: &Matrix3<f64>,
        previous: Option<&[f64]>,
    ) {
        for &(axis, index) in &self.translations {
            frame[index] = (position_m[axis] - self.rest_m[axis]) / self.metres_per_unit;
        }
        let Some(order) = self.order else {
            return;
        };
        let local = self.axis_frame.transpose() * rotation * self.axis_frame;
        let angles = euler_angles(order, &local);
        for &(axis, index) in &self.rotations {
            let value = angles[axis] * self.to_unit;
            frame[index] = match previous {
                Some(p) => unwrap_towards(value, p[index], 360.0),
                None => value,
            };
        }
    }
}
