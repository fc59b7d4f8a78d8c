//! Motion to feature matrices: channel layouts (joint angles, rig-independent segment
//! directions), angle unwrapping, normalisation.

mod error;
mod extract;
mod layout;
mod normalise;
mod projection;
mod segments;
mod walk;

pub use error::FeatureError;
pub use extract::{extract_features, recentre_degrees, unwrap_degrees};
pub use layout::{Channel, FeatureKind, FeatureLayout};
pub use normalise::{Normalisation, Scaling};
pub use projection::Projection;
pub use segments::{SegmentRig, segment_features, segment_layout};
pub use walk::walk_features;
