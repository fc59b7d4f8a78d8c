//! Changing a motion's frame rate: every channel interpolated linearly in time, rotation channels
//! unwrapped first so that an angle crossing ±180° is not swept the long way round.

use super::motion::Motion;
use super::skeleton::AngleUnit;

/// Most frames a resampled motion may have.
pub const MAX_RESAMPLED_FRAMES: usize = 240_000;

/// Why a motion could not be resampled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResampleError {
    /// A frame rate that is not a positive finite number of at most 10 kHz.
    #[error("frame rate {0} Hz: a number from 1 to 10000 is needed")]
    Rate(f64),
    /// The result would be too long.
    #[error(
        "resampling {frames} frames from {from_hz} Hz to {to_hz} Hz gives more than {MAX_RESAMPLED_FRAMES} frames"
    )]
    TooLong {
        /// Frames of the motion.
        frames: usize,
        /// Its rate.
        from_hz: f64,
        /// The rate asked for.
        to_hz: f64,
    },
}

fn check_rate(rate_hz: f64) -> Result<(), ResampleError> {
    if rate_hz.is_finite() && (1.0..=10_000.0).contains(&rate_hz) {
        Ok(())
    } else {
        Err(ResampleError::Rate(rate_hz))
    }
}

/// `motion` at `rate_hz`: frame `j` is the motion at time `j / rate_hz`, up to its last frame.
pub fn resample(motion: &Motion, rate_hz: f64) -> Result<Motion, ResampleError> {
    check_rate(rate_hz)?;
    check_rate(motion.frame_rate_hz)?;
    let n = motion.frames();
    let width = motion.layout.width();
    let ratio = motion.frame_rate_hz / rate_hz;
    let span = n.saturating_sub(1) as f64 / ratio;
    if span >= MAX_RESAMPLED_FRAMES as f64 {
        return Err(ResampleError::TooLong {
            frames: n,
            from_hz: motion.frame_rate_hz,
            to_hz: rate_hz,
        });
    }
    let frames = if n == 0 { 0 } else { span.floor() as usize + 1 };
    let turn = match motion.angle_unit {
        AngleUnit::Degrees => 360.0,
        AngleUnit::Radians => std::f64::consts::TAU,
    };
    let mut rotation = vec![false; width];
    for segment in &motion.layout.segments {
        for (i, dof) in segment.dofs.iter().enumerate() {
            if let Some(slot) = rotation.get_mut(segment.offset + i) {
                *slot = dof.is_rotation();
            }
        }
    }
    // Channel-major copy with rotation channels unwrapped.
    let mut channels: Vec<Vec<f64>> = (0..width)
        .map(|c| motion.iter_frames().map(|frame| frame[c]).collect())
        .collect();
    for (values, _) in channels.iter_mut().zip(&rotation).filter(|(_, r)| **r) {
        for t in 1..values.len() {
            let step = values[t] - values[t - 1];
            values[t] -= turn * (step / turn).round();
        }
    }
    let mut values = Vec::with_capacity(frames * width);
    for j in 0..frames {
        let at = j as f64 * ratio;
        let i = (at.floor() as usize).min(n - 1);
        let w = at - i as f64;
        let next = (i + 1).min(n - 1);
        values.extend(channels.iter().map(|c| c[i] + w * (c[next] - c[i])));
    }
    let mut resampled = Motion::from_values(
        motion.layout.clone(),
        motion.angle_unit,
        motion.first_frame,
        values,
    )
    .ok_or(ResampleError::Rate(rate_hz))?;
    resampled.frame_rate_hz = rate_hz;
    resampled.comments = motion.comments.clone();
    resampled.fully_specified = motion.fully_specified;
    resampled.warnings = motion.warnings.clone();
    Ok(resampled)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mocap::{MotionLayout, parse_asf_str};

    fn skeleton() -> crate::mocap::Skeleton {
        parse_asf_str(
            ":version 1.10\n:name t\n:units\n  mass 1.0\n  length 1.0\n  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n:bonedata\n  begin\n    id 1\n    name a\n    direction 0 1 0\n    length 1\n    axis 0 0 0 XYZ\n    dof rx\n  end\n:hierarchy\n  begin\n    root a\n  end\n",
        )
        .expect("asf")
    }

    #[test]
    fn quartering_the_rate_and_back_keeps_a_smooth_signal() {
        let layout = MotionLayout::for_skeleton(&skeleton());
        let width = layout.width();
        let values: Vec<f64> = (0..121)
            .flat_map(|t| {
                let mut frame = vec![0.0; width];
                frame[0] = t as f64 * 0.01;
                frame[width - 1] = 170.0 + t as f64 * 0.5; // crosses 180 degrees
                frame
            })
            .map(|v| if v > 180.0 { v - 360.0 } else { v })
            .collect();
        let mut motion =
            Motion::from_values(layout, AngleUnit::Degrees, 1, values).expect("motion");
        motion.frame_rate_hz = 120.0;
        let slow = resample(&motion, 30.0).expect("30 Hz");
        assert_eq!(slow.frames(), 31);
        assert_eq!(slow.frame_rate_hz, 30.0);
        let back = resample(&slow, 120.0).expect("120 Hz");
        assert_eq!(back.frames(), 121);
        for t in 0..121 {
            let angle = back.frame(t)[width - 1];
            let expected = 170.0 + t as f64 * 0.5;
            let off = (angle - expected).rem_euclid(360.0);
            assert!(
                off < 1e-9 || 360.0 - off < 1e-9,
                "frame {t}: {angle} vs {expected}"
            );
            assert!((back.frame(t)[0] - t as f64 * 0.01).abs() < 1e-12);
        }
        assert!(matches!(
            resample(&motion, 0.0),
            Err(ResampleError::Rate(_))
        ));
        assert!(matches!(
            resample(&motion, 0.01),
            Err(ResampleError::Rate(_))
        ));
    }
}
