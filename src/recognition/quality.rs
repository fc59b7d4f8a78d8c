//! The input-quality gate, kept apart from the match threshold: too short, or not walking.

use crate::mocap::{Dof, Motion, Segment, Skeleton};
use serde::{Deserialize, Serialize};

/// Limits of the quality gate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QualityOptions {
    /// Fewest frames a probe may have. Default 60 (half a second at 120 Hz).
    pub min_frames: usize,
    /// Slowest mean horizontal root speed that still counts as walking, in m/s. Default 0.1;
    /// set 0 for treadmill captures.
    pub min_speed_m_s: f64,
}

impl Default for QualityOptions {
    fn default() -> Self {
        QualityOptions {
            min_frames: 60,
            min_speed_m_s: 0.1,
        }
    }
}

/// What the gate measured and found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quality {
    /// Frames in the probe.
    pub frames: usize,
    /// Its duration.
    pub duration_s: f64,
    /// Mean horizontal root speed.
    pub speed_m_s: f64,
    /// Whether every check passed.
    pub passed: bool,
    /// One sentence per failed check.
    pub issues: Vec<String>,
}

/// Checks a probe walk.
pub fn assess_quality(skeleton: &Skeleton, motion: &Motion, options: &QualityOptions) -> Quality {
    let frames = motion.frames();
    let duration_s = motion.duration_s();
    let metres = skeleton.units.metres_per_unit();
    let channel = |dof| motion.layout.channel(Segment::Root, dof);
    let speed_m_s = match (channel(Dof::Tx), channel(Dof::Tz)) {
        (Some(x), Some(z)) if frames > 1 => {
            let path: f64 = motion
                .iter_frames()
                .zip(motion.iter_frames().skip(1))
                .map(|(a, b)| (b[x] - a[x]).hypot(b[z] - a[z]) * metres)
                .sum();
            path / ((frames - 1) as f64 / motion.frame_rate_hz)
        }
        _ => 0.0,
    };
    let mut issues = Vec::new();
    if frames < options.min_frames {
        issues.push(format!(
            "the walk has {frames} frames; at least {} are needed",
            options.min_frames
        ));
    }
    if speed_m_s < options.min_speed_m_s {
        issues.push(format!(
            "the root moves at {speed_m_s:.2} m/s; a walk needs at least {:.2} m/s",
            options.min_speed_m_s
        ));
    }
    Quality {
        frames,
        duration_s,
        speed_m_s,
        passed: issues.is_empty(),
        issues,
    }
}
