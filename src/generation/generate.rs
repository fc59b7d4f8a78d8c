//! The generation entry point: options, inputs, and the generated walk as an iterator of frames.

use super::error::GenerationError;
use super::style::GaitStyle;
use super::{paper, semi_markov};
use crate::features::{FeatureLayout, Normalisation};
use crate::hmm::GaussianHmm;
use crate::mocap::{AngleUnit, Motion, MotionLayout, Skeleton};
use serde::{Deserialize, Serialize};

/// Which generator to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper's: linear interpolation between state means, root from a real walk.
    Paper,
    /// Ours: semi-Markov durations, a smooth phase-aligned cycle, root motion integrated in the
    /// heading frame, seeded variety, footskate cleanup; loops without a seam.
    #[default]
    Default,
}

impl std::str::FromStr for Method {
    type Err = GenerationError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "paper" => Ok(Method::Paper),
            "default" => Ok(Method::Default),
            _ => Err(GenerationError::InvalidOption(format!(
                "method `{text}` (expected paper or default)"
            ))),
        }
    }
}

/// How much to generate and how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerateOptions {
    /// Gait cycles. Default 4.
    pub cycles: usize,
    /// Seed of every random step. Default 0.
    pub seed: u64,
    /// Generator. Default [`Method::Default`].
    pub method: Method,
    /// Scale of the per-cycle variety (0 = the mean cycle every time). Default 1.
    pub variety: f64,
    /// Run the footskate cleanup (default generator only). Default true.
    pub footskate_cleanup: bool,
    /// Leave out the capture's frame-to-frame jitter of the arms (default
    /// generator only): smooth curves for animation rather than walks that look captured.
    /// Default false.
    #[serde(default)]
    pub smooth: bool,
    /// Most frames the walk may have; generation refuses a longer one before allocating it.
    /// Default [`DEFAULT_MAX_FRAMES`].
    #[serde(default = "default_max_frames")]
    pub max_frames: usize,
}

/// Default of [`GenerateOptions::max_frames`]: over an hour at 120 Hz.
pub const DEFAULT_MAX_FRAMES: usize = 500_000;

fn default_max_frames() -> usize {
    DEFAULT_MAX_FRAMES
}

impl Default for GenerateOptions {
    fn default() -> Self {
        GenerateOptions {
            cycles: 4,
            seed: 0,
            method: Method::Default,
            variety: 1.0,
            footskate_cleanup: true,
            smooth: false,
            max_frames: DEFAULT_MAX_FRAMES,
        }
    }
}

impl GenerateOptions {
    /// Options with `cycles` cycles, seed and method; the rest default.
    pub fn new(cycles: usize, seed: u64, method: Method) -> Self {
        GenerateOptions {
            cycles,
            seed,
            method,
            ..GenerateOptions::default()
        }
    }

    fn validate(&self) -> Result<(), GenerationError> {
        if self.cycles == 0 || self.cycles > 10_000 {
            return Err(GenerationError::InvalidOption(format!(
                "cycles must be 1 to 10000, got {}",
                self.cycles
            )));
        }
        if !(self.variety >= 0.0 && self.variety <= 3.0) {
            return Err(GenerationError::InvalidOption(format!(
                "variety must be 0 to 3, got {}",
                self.variety
            )));
        }
        if self.max_frames == 0 {
            return Err(GenerationError::InvalidOption(
                "max_frames must be at least 1".into(),
            ));
        }
        Ok(())
    }

    /// Fails unless a walk of `frames` frames fits [`GenerateOptions::max_frames`].
    pub(crate) fn check_length(&self, frames: usize) -> Result<(), GenerationError> {
        if frames > self.max_frames {
            return Err(GenerationError::TooLong {
                frames,
                max_frames: self.max_frames,
            });
        }
        Ok(())
    }
}

/// A trained model and the skeleton to generate for.
#[derive(Debug, Clone, Copy)]
pub struct GenerationInput<'a> {
    /// The subject's HMM.
    pub hmm: &'a GaussianHmm,
    /// Its feature normalisation.
    pub normalisation: &'a Normalisation,
    /// Its feature layout.
    pub layout: &'a FeatureLayout,
    /// Its style.
    pub style: &'a GaitStyle,
    /// The subject's skeleton.
    pub skeleton: &'a Skeleton,
}

/// A generated walk: frames in `layout` (root included), angles in degrees, at `frame_rate_hz`.
///
/// It is an iterator so callers can stream it; the frames are computed up front (the footskate
/// cleanup looks ahead), which takes milliseconds per cycle.
#[derive(Debug, Clone)]
pub struct GeneratedWalk {
    /// Channel layout of every frame ([`MotionLayout::for_skeleton`]).
    pub layout: MotionLayout,
    /// Frames per second.
    pub frame_rate_hz: f64,
    /// First frame of each cycle.
    pub cycle_starts: Vec<usize>,
    frames: std::vec::IntoIter<Vec<f64>>,
}

impl GeneratedWalk {
    pub(crate) fn new(
        layout: MotionLayout,
        frame_rate_hz: f64,
        cycle_starts: Vec<usize>,
        frames: Vec<Vec<f64>>,
    ) -> Self {
        GeneratedWalk {
            layout,
            frame_rate_hz,
            cycle_starts,
            frames: frames.into_iter(),
        }
    }

    /// The remaining frames as a [`Motion`] (degrees, first frame numbered 1).
    pub fn into_motion(self) -> Result<Motion, GenerationError> {
        let layout = self.layout.clone();
        let rate = self.frame_rate_hz;
        let values: Vec<f64> = self.flatten().collect();
        let mut motion = Motion::from_values(layout, AngleUnit::Degrees, 1, values)
            .ok_or_else(|| GenerationError::Inconsistent("frames do not fit the layout".into()))?;
        motion.frame_rate_hz = rate;
        motion.comments = vec!["generated by gaitkeeper".into()];
        Ok(motion)
    }
}

impl Iterator for GeneratedWalk {
    type Item = Vec<f64>;

    fn next(&mut self) -> Option<Vec<f64>> {
        self.frames.next()
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.frames.size_hint()
    }
}

impl ExactSizeIterator for GeneratedWalk {}

/// Generates a walk. Fails with [`GenerationError::NonFinite`] rather than return a non-finite
/// value.
pub fn generate(
    input: GenerationInput<'_>,
    options: &GenerateOptions,
) -> Result<GeneratedWalk, GenerationError> {
    options.validate()?;
    input
        .style
        .validate(input.hmm.n_states(), input.layout.len())?;
    let d = input.layout.len();
    if input.hmm.n_features() != d
        || input.normalisation.dims() != d
        || input.style.angle_range.len() != d
        || input.style.cycle.channels() != d + super::style::ROOT_CHANNELS.len()
    {
        return Err(GenerationError::Inconsistent(
            "the HMM, normalisation, layout and style have different widths".into(),
        ));
    }
    let walk = match options.method {
        Method::Paper => paper::generate(input, options)?,
        Method::Default => semi_markov::generate(input, options)?,
    };
    // Never hand out a non-finite value: a broken model or skeleton is an error, not a NaN clip.
    if let Some(frame) = walk
        .frames
        .as_slice()
        .iter()
        .position(|f| f.iter().any(|v| !v.is_finite()))
    {
        return Err(GenerationError::NonFinite(format!(
            "frame {frame} of the generated walk"
        )));
    }
    Ok(walk)
}
