//! Euler-angle decomposition of rotation matrices, for any Tait-Bryan order.

use crate::mocap::AxisOrder;
use nalgebra::Matrix3;

/// Angles `[θx, θy, θz]` in radians with `R = R_{a2}(θ) R_{a1}(θ) R_{a0}(θ)` for
/// `order = [a0, a1, a2]` (the first axis of `order` applies first, as in
/// [`crate::mocap::euler_rotation`]). The middle angle lies in `[-π/2, π/2]`; at gimbal lock the
/// first-applied angle is set to 0.
pub fn euler_angles(order: AxisOrder, rotation: &Matrix3<f64>) -> [f64; 3] {
    let [k, j, i] = order.0;
    // Sign of the permutation (i, j, k) of (0, 1, 2).
    let sign = if (i + 1) % 3 == j { 1.0 } else { -1.0 };
    let r = |row: usize, col: usize| rotation[(row, col)];
    let sin_middle = (sign * r(i, k)).clamp(-1.0, 1.0);
    let middle = sin_middle.asin();
    let (outer, inner);
    if sin_middle.abs() < 1.0 - 1e-12 {
        outer = (-sign * r(j, k)).atan2(r(k, k));
        inner = (-sign * r(i, j)).atan2(r(i, i));
    } else {
        inner = 0.0;
        outer = (sign * r(k, j)).atan2(r(j, j));
    }
    let mut angles = [0.0; 3];
    angles[i] = outer;
    angles[j] = middle;
    angles[k] = inner;
    angles
}

/// Shifts `value` by whole turns (`period`) to lie within half a turn of `previous`.
pub fn unwrap_towards(value: f64, previous: f64, period: f64) -> f64 {
    value - period * ((value - previous) / period).round()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mocap::euler_rotation;

    const ORDERS: [&str; 6] = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"];

    #[test]
    fn decomposition_recomposes_for_every_order() {
        let samples = [
            [0.3, -0.7, 1.2],
            [-2.9, 0.2, 0.1],
            [1.0, 1.4, -3.0],
            [0.0, 0.0, 0.0],
        ];
        for token in ORDERS {
            let order = AxisOrder::parse(token).unwrap();
            for angles in samples {
                let rotation = euler_rotation(order, angles);
                let back = euler_angles(order, &rotation);
                let again = euler_rotation(order, back);
                assert!((again - rotation).abs().max() < 1e-12, "{token} {angles:?}");
            }
        }
    }

    #[test]
    fn gimbal_lock_still_recomposes() {
        for token in ORDERS {
            let order = AxisOrder::parse(token).unwrap();
            let mut angles = [0.4, 0.4, 0.4];
            angles[order.0[1]] = std::f64::consts::FRAC_PI_2;
            let rotation = euler_rotation(order, angles);
            let again = euler_rotation(order, euler_angles(order, &rotation));
            assert!((again - rotation).abs().max() < 1e-9, "{token}");
        }
    }

    #[test]
    fn unwrap_moves_by_whole_turns() {
        assert_eq!(unwrap_towards(-179.0, 179.0, 360.0), 181.0);
        assert_eq!(unwrap_towards(10.0, 0.0, 360.0), 10.0);
    }
}
