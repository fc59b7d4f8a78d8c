//! Identification: scoring walks against enrolled models, deciding match or unknown, baselines.

mod dtw;

pub use dtw::dtw_distance;
