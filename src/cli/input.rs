//! Shared input arguments: a skeleton and motions, read with the same limits and leniency.

use anyhow::Result;
use clap::Args;
use gaitkeeper::mocap::{Motion, ReadOptions, Skeleton, read_amc_file, read_asf_file};
use std::path::Path;

/// Options for reading Acclaim files.
#[derive(Debug, Args)]
pub struct ReadArgs {
    /// Drop a last frame that stops in the middle (with a warning) instead of failing.
    #[arg(long)]
    pub lenient: bool,
    /// Frame rate of the capture in Hz (AMC files do not store it).
    #[arg(long, default_value_t = gaitkeeper::mocap::CMU_FRAME_RATE_HZ)]
    pub frame_rate_hz: f64,
}

impl ReadArgs {
    fn options(&self) -> ReadOptions {
        ReadOptions::default().drop_incomplete_last_frame(self.lenient)
    }

    /// Reads the skeleton.
    pub fn skeleton(&self, path: &Path) -> Result<Skeleton> {
        Ok(read_asf_file(path, &self.options())?)
    }

    /// Reads one motion against `skeleton`.
    pub fn motion(&self, path: &Path, skeleton: &Skeleton) -> Result<Motion> {
        anyhow::ensure!(
            self.frame_rate_hz > 0.0 && self.frame_rate_hz.is_finite(),
            "--frame-rate-hz must be a positive number"
        );
        let mut motion = read_amc_file(path, skeleton, &self.options())?;
        motion.frame_rate_hz = self.frame_rate_hz;
        Ok(motion)
    }
}
