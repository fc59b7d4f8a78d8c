//! Biometric evaluation: identification and verification rates, intervals, tests, reports.

mod identification;
mod rates;
mod verification;

pub use identification::{
    ClosedSet, Confusion, OpenSet, OpenSetPoint, ProbeScores, closed_set, confusion, open_set_point,
};
pub use rates::{McNemar, Proportion};
pub use verification::{OperatingPoint, Verification, operating_point};
