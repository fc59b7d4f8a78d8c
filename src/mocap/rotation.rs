//! Euler-angle rotation matrices for column vectors, built in the order a token or channel list gives.

use super::skeleton::AxisOrder;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// The rotation by `angle_rad` about axis 0 (x), 1 (y) or 2 (z).
pub fn axis_rotation(axis: usize, angle_rad: f64) -> Matrix3<f64> {
    let unit = match axis {
        0 => Vector3::x_axis(),
        1 => Vector3::y_axis(),
        _ => Vector3::z_axis(),
    };
    *Rotation3::from_axis_angle(&unit, angle_rad).matrix()
}

/// `R = R_last … R_first`: the first axis of `order` is applied first (for `XYZ`: Rz Ry Rx).
pub fn euler_rotation(order: AxisOrder, angles_rad: [f64; 3]) -> Matrix3<f64> {
    order.0.iter().fold(Matrix3::identity(), |acc, &axis| {
        axis_rotation(axis, angles_rad[axis]) * acc
    })
}
