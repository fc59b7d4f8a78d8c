//! Reading ASF, AMC and BVH files from disk, plain or gzip-compressed.

use super::amc::parse_amc;
use super::asf::parse_asf;
use super::bvh::{BvhCapture, parse_bvh};
use super::error::ParseError;
use super::gzip::maybe_decompress;
use super::motion::Motion;
use super::options::ReadOptions;
use super::skeleton::Skeleton;
use super::sniff::{WalkFormat, format_from_name, looks_like_bvh};
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

/// A file that could not be opened, or whose content is invalid.
#[derive(Debug, thiserror::Error)]
pub enum MocapError {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The content is invalid; the error names the file and line.
    #[error(transparent)]
    Parse(#[from] ParseError),
    /// An AMC walk was given without the ASF skeleton it needs.
    #[error("{path}: an AMC walk needs its ASF skeleton (a BVH walk carries its own)")]
    NeedsSkeleton { path: PathBuf },
}

fn open(path: &Path) -> Result<Box<dyn std::io::BufRead>, MocapError> {
    let io = |source| MocapError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = File::open(path).map_err(io)?;
    maybe_decompress(BufReader::with_capacity(256 * 1024, file)).map_err(io)
}

fn file_name(path: &Path) -> String {
    path.display().to_string()
}

/// Reads an ASF skeleton file (gzip or plain).
pub fn read_asf_file(path: &Path, options: &ReadOptions) -> Result<Skeleton, MocapError> {
    parse_asf(open(path)?, options).map_err(|e| MocapError::Parse(e.in_source(file_name(path))))
}

/// Reads an AMC motion file (gzip or plain) against its skeleton.
pub fn read_amc_file(
    path: &Path,
    skeleton: &Skeleton,
    options: &ReadOptions,
) -> Result<Motion, MocapError> {
    parse_amc(open(path)?, skeleton, options)
        .map_err(|e| MocapError::Parse(e.in_source(file_name(path))))
}

/// Reads a BVH file (gzip or plain) as its rig and motion.
pub fn read_bvh_file(path: &Path, options: &ReadOptions) -> Result<BvhCapture, MocapError> {
    parse_bvh(open(path)?, options)
        .map(|bvh| bvh.to_capture())
        .map_err(|e| MocapError::Parse(e.in_source(file_name(path))))
}

/// Reads a walk (gzip or plain) as its skeleton and motion: BVH with the rig it carries, AMC
/// against `skeleton`, and which of the two it was. The format is the one the file name states,
/// else sniffed from the content.
pub fn read_walk_file(
    path: &Path,
    skeleton: Option<&Skeleton>,
    options: &ReadOptions,
) -> Result<(Skeleton, Motion, WalkFormat), MocapError> {
    let format = match format_from_name(&path.to_string_lossy()) {
        Some(format) => format,
        None => {
            let mut reader = open(path)?;
            let head = reader.fill_buf().map_err(|source| MocapError::Io {
                path: path.to_path_buf(),
                source,
            })?;
            if looks_like_bvh(head) {
                WalkFormat::Bvh
            } else {
                WalkFormat::Amc
            }
        }
    };
    match (format, skeleton) {
        (WalkFormat::Bvh, _) => {
            let capture = read_bvh_file(path, options)?;
            Ok((capture.skeleton, capture.motion, format))
        }
        (WalkFormat::Amc, Some(skeleton)) => {
            let motion = read_amc_file(path, skeleton, options)?;
            Ok((skeleton.clone(), motion, format))
        }
        (WalkFormat::Amc, None) => Err(MocapError::NeedsSkeleton {
            path: path.to_path_buf(),
        }),
    }
}
