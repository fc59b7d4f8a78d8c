//! Walk generation in a person's style, and the metrics that judge generated walks.
//!
//! [`GaitStyle::learn`] extracts what generation needs beyond the HMM from the training walks;
//! [`generate`] turns a model, its style and the subject's skeleton into a [`GeneratedWalk`] with
//! the paper's method ([`Method::Paper`]) or ours ([`Method::Default`]).

mod body;
mod durations;
mod encode;
mod error;
mod floor;
mod footskate;
mod generate;
mod glitches;
mod jitter;
mod joint_range;
mod leg_ik;
pub mod metrics;
mod paper;
mod phase;
mod picture;
mod plants;
mod root;
mod semi_markov;
mod smoothing;
mod style;
mod style_bounds;
mod style_precision;

pub use body::{Leg, Legs};
pub use durations::DurationModel;
pub use encode::{WalkEncoding, write_walk};
pub use error::GenerationError;
pub use floor::{FloorTilt, MAX_RISE, MIN_TRAVEL_M};
pub use footskate::{Footing, clean_footskate};
pub use generate::{
    DEFAULT_MAX_FRAMES, GenerateOptions, GeneratedWalk, GenerationInput, Method, generate,
};
pub use jitter::Jitter;
pub use joint_range::{JointRanges, soft_clamp};
pub use paper::feature_indices;
pub use phase::{FourierSeries, monotone_phase};
pub use picture::{FigureRow, stick_figures_svg};
pub use plants::{stance_drift, stance_phases};
pub use root::heading;
pub use style::{GaitStyle, PaperRoot, ROOT_CHANNELS, StyleWalk, paper_state_frames, state_order};
pub use style_bounds::{MAX_STATE_FRAMES, MAX_STATE_SECONDS};
pub use style_precision::round_style_numbers;
