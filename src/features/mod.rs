//! Motion to feature matrices: channel layouts, angle unwrapping, normalisation.

mod error;
mod extract;
mod layout;
mod normalise;

pub use error::FeatureError;
pub use extract::{extract_features, unwrap_degrees};
pub use layout::{Channel, FeatureLayout};
pub use normalise::{Normalisation, Scaling};
