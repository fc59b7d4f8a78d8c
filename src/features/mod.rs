//! Motion to feature matrices: channel layouts, angle unwrapping, normalisation.

mod error;
mod extract;
mod layout;
mod normalise;
mod projection;

pub use error::FeatureError;
pub use extract::{extract_features, recentre_degrees, unwrap_degrees};
pub use layout::{Channel, FeatureLayout};
pub use normalise::{Normalisation, Scaling};
pub use projection::Projection;
