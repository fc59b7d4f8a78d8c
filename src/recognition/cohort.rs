//! The impostor cohort shipped with the project: windows of walks of the CMU people in `data/cmu`,
//! as raw joint angles, against which every model's scores are normalised (Z-norm statistics at
//! training, the universal background model's training set).
//!
//! Stored in `data/cohort/cohort.bin.gz` (built by `cargo run --example build_cohort`): one JSON
//! header line (layout, per-channel offsets, the walks' people, names and frame counts), then the
//! angles as little-endian `i16` hundredths of a degree around the channel's offset, frame-major.

use crate::features::FeatureLayout;
use flate2::read::GzDecoder;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::io::Read;
use std::sync::OnceLock;

/// Frames per cohort window (2.5 s at 120 Hz, about two gait cycles).
pub const COHORT_WINDOW_FRAMES: usize = 300;

/// Windows kept per person.
pub const COHORT_WINDOWS_PER_PERSON: usize = 4;

/// Most walks a cohort file may hold.
const MAX_WALKS: usize = 4096;

/// Most bytes a cohort file may expand to.
const MAX_BYTES: usize = 256 << 20;

/// Quantisation step of the stored angles (degrees).
const STEP_DEG: f64 = 0.01;

/// One impostor window: whose walk, which capture, and its raw joint angles.
#[derive(Debug, Clone, PartialEq)]
pub struct CohortWalk {
    /// The person (CMU subject number).
    pub person: String,
    /// The capture and window, e.g. `09_12#2`.
    pub name: String,
    /// Raw joint angles (rows = frames, columns = the cohort's layout).
    pub raw: DMatrix<f64>,
}

impl CohortWalk {
    /// The capture the window was cut from (`09_12` for `09_12#2`).
    pub fn capture(&self) -> &str {
        self.name.split('#').next().unwrap_or(&self.name)
    }
}

/// Walks of many people in one layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Cohort {
    /// Channels of every walk.
    pub layout: FeatureLayout,
    /// The windows.
    pub walks: Vec<CohortWalk>,
}

#[derive(Serialize, Deserialize)]
struct Header {
    layout: FeatureLayout,
    offsets_deg: Vec<f64>,
    walks: Vec<HeaderWalk>,
}

#[derive(Serialize, Deserialize)]
struct HeaderWalk {
    person: String,
    name: String,
    frames: usize,
}

/// Why bytes are not a cohort.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cohort file is invalid: {0}")]
pub struct CohortError(String);

impl Cohort {
    /// The cohort shipped with the project (compiled into the binary).
    pub fn shipped() -> &'static Cohort {
        static SHIPPED: OnceLock<Cohort> = OnceLock::new();
        SHIPPED.get_or_init(|| {
            Cohort::from_gzip(include_bytes!("../../data/cohort/cohort.bin.gz")).unwrap_or(Cohort {
                layout: FeatureLayout::columns(0),
                walks: Vec::new(),
            })
        })
    }

    /// Cuts each person's walks into windows of [`COHORT_WINDOW_FRAMES`] (a shorter walk is one
    /// window) and keeps `COHORT_WINDOWS_PER_PERSON` (4) per person, taken round-robin over the
    /// person's captures so every capture contributes. `walks`: person, capture name, raw angles.
    pub fn from_walks(layout: FeatureLayout, walks: &[(String, String, DMatrix<f64>)]) -> Cohort {
        let mut people: Vec<&str> = walks.iter().map(|(p, _, _)| p.as_str()).collect();
        people.sort_unstable();
        people.dedup();
        let mut out = Vec::new();
        for person in people {
            let windows: Vec<Vec<CohortWalk>> = walks
                .iter()
                .filter(|(p, _, _)| p == person)
                .map(|(_, name, raw)| {
                    let count = (raw.nrows() / COHORT_WINDOW_FRAMES).max(1);
                    (0..count)
                        .map(|i| {
                            let start = i * COHORT_WINDOW_FRAMES;
                            let len = COHORT_WINDOW_FRAMES.min(raw.nrows() - start);
                            CohortWalk {
                                person: person.to_string(),
                                name: format!("{name}#{i}"),
                                raw: raw.rows(start, len).into_owned(),
                            }
                        })
                        .collect()
                })
                .collect();
            let mut kept = 0;
            for round in 0.. {
                let before = kept;
                for capture in &windows {
                    if kept < COHORT_WINDOWS_PER_PERSON
                        && let Some(window) = capture.get(round)
                    {
                        out.push(window.clone());
                        kept += 1;
                    }
                }
                if kept == before || kept == COHORT_WINDOWS_PER_PERSON {
                    break;
                }
            }
        }
        Cohort { layout, walks: out }
    }

    /// The cohort without the given people (leave-person-out evaluation).
    pub fn without(&self, people: &[&str]) -> Cohort {
        Cohort {
            layout: self.layout.clone(),
            walks: self
                .walks
                .iter()
                .filter(|w| !people.contains(&w.person.as_str()))
                .cloned()
                .collect(),
        }
    }

    /// The people in the cohort, sorted.
    pub fn people(&self) -> Vec<String> {
        let mut people: Vec<String> = self.walks.iter().map(|w| w.person.clone()).collect();
        people.sort();
        people.dedup();
        people
    }

    /// Every walk's raw angles in `layout` (columns picked by channel), or `None` when the cohort
    /// lacks one of its channels.
    pub fn features_in(&self, layout: &FeatureLayout) -> Option<Vec<DMatrix<f64>>> {
        if *layout == self.layout {
            return Some(self.walks.iter().map(|w| w.raw.clone()).collect());
        }
        let columns: Vec<usize> = layout
            .channels
            .iter()
            .map(|c| self.layout.channels.iter().position(|own| own == c))
            .collect::<Option<_>>()?;
        Some(
            self.walks
                .iter()
                .map(|w| {
                    DMatrix::from_fn(w.raw.nrows(), columns.len(), |t, d| w.raw[(t, columns[d])])
                })
                .collect(),
        )
    }

    /// The storable form (gzip-compressed).
    pub fn to_gzip(&self) -> Vec<u8> {
        let dims = self.layout.len();
        let offsets_deg: Vec<f64> = (0..dims)
            .map(|d| {
                let (lo, hi) = self
                    .walks
                    .iter()
                    .flat_map(|w| w.raw.column(d).iter().copied().collect::<Vec<_>>())
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        (lo.min(v), hi.max(v))
                    });
                if lo.is_finite() {
                    (0.5 * (lo + hi)).round()
                } else {
                    0.0
                }
            })
            .collect();
        let header = Header {
            layout: self.layout.clone(),
            offsets_deg: offsets_deg.clone(),
            walks: self
                .walks
                .iter()
                .map(|w| HeaderWalk {
                    person: w.person.clone(),
                    name: w.name.clone(),
                    frames: w.raw.nrows(),
                })
                .collect(),
        };
        let mut bytes = serde_json::to_vec(&header).unwrap_or_default();
        bytes.push(b'\n');
        for walk in &self.walks {
            for t in 0..walk.raw.nrows() {
                for (d, offset) in offsets_deg.iter().enumerate() {
                    let q = ((walk.raw[(t, d)] - offset) / STEP_DEG)
                        .round()
                        .clamp(f64::from(i16::MIN), f64::from(i16::MAX))
                        as i16;
                    bytes.extend_from_slice(&q.to_le_bytes());
                }
            }
        }
        let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        std::io::Write::write_all(&mut encoder, &bytes).ok();
        encoder.finish().unwrap_or_default()
    }

    /// Reads [`Cohort::to_gzip`] output, bounded in size and checked for consistency.
    pub fn from_gzip(gzip: &[u8]) -> Result<Cohort, CohortError> {
        let fail = |why: String| CohortError(why);
        let mut bytes = Vec::new();
        GzDecoder::new(gzip)
            .take(MAX_BYTES as u64 + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| fail(format!("gzip: {e}")))?;
        if bytes.len() > MAX_BYTES {
            return Err(fail("larger than 256 MiB".into()));
        }
        let split = bytes
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| fail("no header line".into()))?;
        let header: Header =
            serde_json::from_slice(&bytes[..split]).map_err(|e| fail(format!("header: {e}")))?;
        let dims = header.layout.len();
        if header.offsets_deg.len() != dims
            || header.walks.len() > MAX_WALKS
            || header.offsets_deg.iter().any(|v| !v.is_finite())
        {
            return Err(fail("header counts out of range".into()));
        }
        let body = &bytes[split + 1..];
        let mut at = 0usize;
        let mut walks = Vec::with_capacity(header.walks.len());
        for walk in header.walks {
            let values = walk
                .frames
                .checked_mul(dims)
                .filter(|&n| walk.frames > 0 && n <= body.len() / 2)
                .ok_or_else(|| fail(format!("{}: frame count out of range", walk.name)))?;
            let chunk = body
                .get(at..at + 2 * values)
                .ok_or_else(|| fail(format!("{}: truncated", walk.name)))?;
            at += 2 * values;
            let raw = DMatrix::from_fn(walk.frames, dims, |t, d| {
                let i = 2 * (t * dims + d);
                header.offsets_deg[d]
                    + STEP_DEG * f64::from(i16::from_le_bytes([chunk[i], chunk[i + 1]]))
            });
            walks.push(CohortWalk {
                person: walk.person,
                name: walk.name,
                raw,
            });
        }
        if at != body.len() {
            return Err(fail("trailing bytes".into()));
        }
        Ok(Cohort {
            layout: header.layout,
            walks,
        })
    }
}
