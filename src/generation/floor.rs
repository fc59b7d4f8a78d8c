//! The tilt of a capture's floor along the direction of travel, and the rotation that levels it.
//!
//! Some CMU sessions were calibrated a little off level: every walk of subject 07 climbs
//! about 2 cm per metre of travel, so its feet sit some 7 cm higher at the end of the walk than at
//! the start, and a flat ground height takes the late stances for swing. The floor is fitted to the
//! lowest foot point of every frame and the whole walk is rotated about it, so heights, contacts and
//! the root's height are measured from the floor the person walked on.

use super::body::Legs;
use crate::mocap::Pose;
use nalgebra::{Rotation3, Unit, Vector2, Vector3};

/// Shortest travel (m) over which a slope is fitted; shorter walks are taken as level.
pub const MIN_TRAVEL_M: f64 = 1.0;
/// Steepest rise (m per m) taken for a tilted floor; steeper fits (a ramp, stairs, a bad capture)
/// are left as they are.
pub const MAX_RISE: f64 = 0.05;
/// Passes of the fit that drop the upper half of the residuals (feet lifted in heel or toe roll).
const LOWER_HALF_PASSES: usize = 3;

/// A floor rising `rise` metres per metre along `direction` (horizontal, unit), level through
/// `pivot` (a point on the floor below the walk's mean root position).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorTilt {
    pivot: Vector3<f64>,
    direction: Vector2<f64>,
    rise: f64,
}

impl FloorTilt {
    /// A level floor: levelling changes nothing.
    pub const LEVEL: FloorTilt = FloorTilt {
        pivot: Vector3::new(0.0, 0.0, 0.0),
        direction: Vector2::new(0.0, 1.0),
        rise: 0.0,
    };

    /// Fits the floor under a walk's poses (metres, Y up, one per frame): the lowest ball or toe
    /// of each frame against its progress along the root's main horizontal direction. Walks that
    /// travel less than [`MIN_TRAVEL_M`], or whose fit is steeper than [`MAX_RISE`] or not
    /// finite, are level.
    pub fn fit(poses: &[Pose], legs: &Legs) -> FloorTilt {
        let roots: Vec<Vector2<f64>> = poses
            .iter()
            .filter_map(|p| p.positions.first().map(|r| Vector2::new(r.x, r.z)))
            .collect();
        if roots.len() < 2 {
            return FloorTilt::LEVEL;
        }
        let centre = roots.iter().sum::<Vector2<f64>>() / roots.len() as f64;
        let direction = main_direction(&roots, &centre);
        let progress = |p: &Vector3<f64>| (Vector2::new(p.x, p.z) - centre).dot(&direction);
        let (lo, hi) = roots
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
                let s = (r - centre).dot(&direction);
                (lo.min(s), hi.max(s))
            });
        if !(hi - lo).is_finite() || hi - lo < MIN_TRAVEL_M {
            return FloorTilt::LEVEL;
        }
        let feet = [
            legs.left.ball_joint,
            legs.left.toe_joint,
            legs.right.ball_joint,
            legs.right.toe_joint,
        ];
        let lowest: Vec<(f64, f64)> = poses
            .iter()
            .filter_map(|p| {
                feet.iter()
                    .filter_map(|&j| p.positions.get(j))
                    .min_by(|a, b| a.y.total_cmp(&b.y))
                    .map(|q| (progress(q), q.y))
            })
            .collect();
        let Some((height, rise)) = lower_line(&lowest) else {
            return FloorTilt::LEVEL;
        };
        if !rise.is_finite() || rise.abs() > MAX_RISE || !height.is_finite() {
            return FloorTilt::LEVEL;
        }
        FloorTilt {
            pivot: Vector3::new(centre.x, height, centre.y),
            direction,
            rise,
        }
    }

    /// Fits the floor under `poses` ([`FloorTilt::fit`]) and levels every one of them.
    pub fn level_walk(poses: &mut [Pose], legs: &Legs) -> FloorTilt {
        let tilt = FloorTilt::fit(poses, legs);
        for pose in poses {
            tilt.level(pose);
        }
        tilt
    }

    /// Rise of the floor in metres per metre of travel.
    pub fn rise(&self) -> f64 {
        self.rise
    }

    /// The rotation about the pivot that makes the floor level.
    fn rotation(&self) -> Rotation3<f64> {
        let up_hill = Vector3::new(self.direction.x, self.rise, self.direction.y);
        let level = Vector3::new(self.direction.x, 0.0, self.direction.y);
        Rotation3::rotation_between(&up_hill, &level).unwrap_or_else(Rotation3::identity)
    }

    /// Rotates a pose (joint positions and segment rotations) so that the floor is level.
    pub fn level(&self, pose: &mut Pose) {
        if self.rise == 0.0 {
            return;
        }
        self.level_positions(&mut pose.positions);
        let rotation = self.rotation();
        for r in &mut pose.rotations {
            *r = rotation.matrix() * *r;
        }
    }

    /// Rotates joint positions so that the floor is level.
    pub fn level_positions(&self, positions: &mut [Vector3<f64>]) {
        if self.rise == 0.0 {
            return;
        }
        let rotation = self.rotation();
        for p in positions {
            *p = self.pivot + rotation * (*p - self.pivot);
        }
    }
}

/// The unit horizontal direction along which `points` spread most (their first principal axis).
fn main_direction(points: &[Vector2<f64>], centre: &Vector2<f64>) -> Vector2<f64> {
    let (mut xx, mut xz, mut zz) = (0.0, 0.0, 0.0);
    for p in points {
        let d = p - centre;
        xx += d.x * d.x;
        xz += d.x * d.y;
        zz += d.y * d.y;
    }
    // Angle of the major axis of the 2 × 2 scatter.
    let angle = 0.5 * (2.0 * xz).atan2(xx - zz);
    let direction = Vector2::new(angle.cos(), angle.sin());
    Unit::try_new(direction, 1e-12).map_or(Vector2::new(0.0, 1.0), |u| u.into_inner())
}

/// Intercept and slope of a line under `(x, y)` points: least squares, refitted
/// [`LOWER_HALF_PASSES`] times to the half of the points furthest below the previous fit.
fn lower_line(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let fit = |subset: &[(f64, f64)]| -> Option<(f64, f64)> {
        let n = subset.len() as f64;
        let (mx, my) = subset
            .iter()
            .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
        let (sxx, sxy) = subset.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
            (a + (x - mx) * (x - mx), b + (x - mx) * (y - my))
        });
        (sxx > 0.0).then(|| {
            let slope = sxy / sxx;
            (my - slope * mx, slope)
        })
    };
    let mut line = fit(points)?;
    for _ in 0..LOWER_HALF_PASSES {
        let (a, b) = line;
        let mut subset = points.to_vec();
        subset.sort_by(|p, q| (p.1 - a - b * p.0).total_cmp(&(q.1 - a - b * q.0)));
        subset.truncate(points.len().div_ceil(2));
        line = fit(&subset).unwrap_or(line);
    }
    Some(line)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lower_line_ignores_lifted_feet() {
        // A floor rising 2 cm/m, with every third point lifted 5 cm (a heel off the ground).
        let points: Vec<(f64, f64)> = (0..300)
            .map(|i| {
                let x = -2.0 + i as f64 / 75.0;
                let lift = if i % 3 == 0 { 0.05 } else { 0.0 };
                (x, 0.01 + 0.02 * x + lift)
            })
            .collect();
        let (a, b) = lower_line(&points).unwrap();
        assert!((b - 0.02).abs() < 1e-9, "{b}");
        assert!((a - 0.01).abs() < 1e-9, "{a}");
        assert_eq!(lower_line(&[(1.0, 0.0), (1.0, 1.0)]), None);
    }

    #[test]
    fn the_main_direction_follows_the_walk() {
        let points: Vec<Vector2<f64>> = (0..50)
            .map(|i| Vector2::new(0.3 * i as f64, 0.1 * i as f64 + (i % 2) as f64 * 0.01))
            .collect();
        let centre = points.iter().sum::<Vector2<f64>>() / points.len() as f64;
        let d = main_direction(&points, &centre);
        assert!((d.y / d.x - 1.0 / 3.0).abs() < 0.01);
    }

    #[test]
    fn levelling_puts_the_floor_at_the_pivot_height() {
        let tilt = FloorTilt {
            pivot: Vector3::new(1.0, 0.02, -1.0),
            direction: Vector2::new(0.6, 0.8),
            rise: 0.03,
        };
        let mut floor: Vec<Vector3<f64>> = [-2.0, 0.0, 1.5]
            .iter()
            .map(|s| Vector3::new(1.0 + 0.6 * s, 0.02 + 0.03 * s, -1.0 + 0.8 * s))
            .collect();
        tilt.level_positions(&mut floor);
        for p in &floor {
            assert!((p.y - 0.02).abs() < 1e-12, "{p}");
        }
        let mut untouched = floor.clone();
        FloorTilt::LEVEL.level_positions(&mut untouched);
        assert_eq!(untouched, floor);
    }
}
