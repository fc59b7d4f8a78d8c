//! `gaitkeeper convert`: an AMC or BVH motion to BVH, joint-position JSON/NDJSON, or AMC.

use super::input::ReadArgs;
use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use gaitkeeper::mocap::bvh::write_bvh;
use gaitkeeper::mocap::{Motion, PositionsFormat, Skeleton, write_amc, write_positions};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Output formats of `convert` and `generate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OutputFormat {
    /// Acclaim AMC (pairs with the subject's ASF).
    Amc,
    /// Biovision BVH in metres, Y-up.
    Bvh,
    /// Joint positions as one JSON document (metres, Y-up).
    Json,
    /// Joint positions as NDJSON: a header line, then one line per frame.
    Ndjson,
}

/// Arguments of `convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// The subject's ASF skeleton (plain or gzip), for an AMC motion.
    #[arg(long)]
    asf: Option<PathBuf>,
    /// The motion: AMC, or BVH with its own skeleton (plain or gzip).
    motion: PathBuf,
    /// Output format.
    #[arg(long, value_enum)]
    to: OutputFormat,
    /// Output file (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    read: ReadArgs,
}

/// Runs `convert`.
pub fn run(args: &ConvertArgs) -> Result<()> {
    let asf = args.read.maybe_skeleton(args.asf.as_deref())?;
    let (skeleton, motion, _) = args.read.walk(&args.motion, asf.as_ref())?;
    with_output(args.out.as_deref(), |out| {
        write_motion(&skeleton, &motion, args.to, out)
    })
}

/// Writes `motion` in `format`.
pub fn write_motion(
    skeleton: &Skeleton,
    motion: &Motion,
    format: OutputFormat,
    out: &mut dyn Write,
) -> Result<()> {
    match format {
        OutputFormat::Amc => {
            write_amc(motion, out)?;
        }
        OutputFormat::Bvh => {
            write_bvh(skeleton, motion, out)?;
        }
        OutputFormat::Json => {
            write_positions(skeleton, motion, PositionsFormat::Json, out)?;
        }
        OutputFormat::Ndjson => {
            write_positions(skeleton, motion, PositionsFormat::Ndjson, out)?;
        }
    }
    Ok(())
}

/// Runs `write` on a buffered file at `path`, or on standard output.
pub fn with_output(
    path: Option<&Path>,
    write: impl FnOnce(&mut dyn Write) -> Result<()>,
) -> Result<()> {
    match path {
        Some(path) => {
            let file =
                File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
            let mut out = BufWriter::new(file);
            write(&mut out)?;
            out.flush()
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        None => {
            let stdout = std::io::stdout();
            let mut out = BufWriter::new(stdout.lock());
            write(&mut out)?;
            out.flush()?;
        }
    }
    Ok(())
}
