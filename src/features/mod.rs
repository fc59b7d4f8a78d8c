//! Motion to feature matrices: channel layouts, angle unwrapping, normalisation.
