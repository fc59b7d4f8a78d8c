//! Shared input arguments: a skeleton and motions (AMC or BVH), read with the same limits and leniency.

use anyhow::Result;
use clap::Args;
use gaitkeeper::mocap::{Motion, ReadOptions, Skeleton, WalkFormat, read_asf_file, read_walk_file};
use std::path::Path;

/// Options for reading Acclaim files.
#[derive(Debug, Args)]
pub struct ReadArgs {
    /// Drop a last frame that stops in the middle (with a warning) instead of failing.
    #[arg(long)]
    pub lenient: bool,
    /// Frame rate of AMC captures in Hz (AMC files do not store it; BVH files do).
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

    /// Reads the skeleton when one is given.
    pub fn maybe_skeleton(&self, path: Option<&Path>) -> Result<Option<Skeleton>> {
        path.map(|path| self.skeleton(path)).transpose()
    }

    /// Reads one walk with its skeleton: a BVH with the rig it carries (and its own frame rate),
    /// or an AMC against `skeleton` (from `--asf`). The format is the file name's, else sniffed.
    pub fn walk(
        &self,
        path: &Path,
        skeleton: Option<&Skeleton>,
    ) -> Result<(Skeleton, Motion, WalkFormat)> {
        self.check_rate()?;
        let (skeleton, mut motion, format) = match read_walk_file(path, skeleton, &self.options()) {
            Err(gaitkeeper::mocap::MocapError::NeedsSkeleton { path }) => {
                anyhow::bail!(
                    "{}: an AMC walk needs --asf (a BVH walk carries its own skeleton)",
                    path.display()
                )
            }
            other => other?,
        };
        if format == WalkFormat::Amc {
            motion.frame_rate_hz = self.frame_rate_hz;
        }
        Ok((skeleton, motion, format))
    }

    fn check_rate(&self) -> Result<()> {
        anyhow::ensure!(
            self.frame_rate_hz > 0.0 && self.frame_rate_hz.is_finite(),
            "--frame-rate-hz must be a positive number"
        );
        Ok(())
    }
}
