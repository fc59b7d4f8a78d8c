//! A motion (AMC): frames of channel values laid out by segment and dof.

use super::skeleton::{AngleUnit, Dof, Segment, Skeleton};
use serde::{Deserialize, Serialize};

/// Frame rate of CMU captures; AMC files do not store one.
pub const CMU_FRAME_RATE_HZ: f64 = 120.0;

/// The channels of one segment inside a frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentChannels {
    /// Which skeleton node the values drive.
    pub segment: Segment,
    /// Its name as written on AMC lines.
    pub name: String,
    /// Its dofs, in value order.
    pub dofs: Vec<Dof>,
    /// Index of its first value in a frame.
    pub offset: usize,
}

/// Where each value of a frame belongs: the root, then every bone with dofs, in skeleton order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionLayout {
    /// Segments in storage order.
    pub segments: Vec<SegmentChannels>,
    /// Order in which segments are written on AMC lines (indices into `segments`).
    pub line_order: Vec<usize>,
    width: usize,
}

impl MotionLayout {
    /// The layout of a skeleton's motions: root first, then bones with dofs in file order.
    pub fn for_skeleton(skeleton: &Skeleton) -> MotionLayout {
        let mut offset = 0;
        let segments: Vec<SegmentChannels> = skeleton
            .animated_segments()
            .into_iter()
            .map(|segment| {
                let dofs = skeleton.segment_dofs(segment).to_vec();
                let channels = SegmentChannels {
                    segment,
                    name: skeleton.segment_name(segment).to_string(),
                    dofs,
                    offset,
                };
                offset += channels.dofs.len();
                channels
            })
            .collect();
        let line_order = (0..segments.len()).collect();
        MotionLayout {
            segments,
            line_order,
            width: offset,
        }
    }

    /// Values per frame.
    pub fn width(&self) -> usize {
        self.width
    }

    /// The storage index of the segment called `name`.
    pub fn segment_index(&self, name: &str) -> Option<usize> {
        self.segments.iter().position(|s| s.name == name)
    }

    /// The value index of `dof` of `segment`, when that channel exists.
    pub fn channel(&self, segment: Segment, dof: Dof) -> Option<usize> {
        let channels = self.segments.iter().find(|s| s.segment == segment)?;
        let position = channels.dofs.iter().position(|&d| d == dof)?;
        Some(channels.offset + position)
    }
}

/// Something the reader accepted but the caller should know about.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReadWarning {
    /// 1-based line the warning concerns.
    pub line: usize,
    /// What happened.
    pub message: String,
}

/// A motion: `frames x layout.width()` values in the file's angle unit and length units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Motion {
    /// Header comment lines (without the leading `#`).
    pub comments: Vec<String>,
    /// Whether the header said `:FULLY-SPECIFIED`.
    pub fully_specified: bool,
    /// Unit of the rotation values.
    pub angle_unit: AngleUnit,
    /// Number of the first frame (cropped trials start above 1).
    pub first_frame: u64,
    /// Frames per second (not stored in AMC; CMU is 120 Hz).
    pub frame_rate_hz: f64,
    /// Channel layout.
    pub layout: MotionLayout,
    /// Warnings raised while reading.
    pub warnings: Vec<ReadWarning>,
    values: Vec<f64>,
}

impl Motion {
    /// A motion from frame-major values; `values.len()` must be a multiple of the layout width.
    pub fn from_values(
        layout: MotionLayout,
        angle_unit: AngleUnit,
        first_frame: u64,
        values: Vec<f64>,
    ) -> Option<Motion> {
        let width = layout.width();
        (width > 0 && values.len().is_multiple_of(width)).then(|| Motion {
            comments: Vec::new(),
            fully_specified: true,
            angle_unit,
            first_frame,
            frame_rate_hz: CMU_FRAME_RATE_HZ,
            layout,
            warnings: Vec::new(),
            values,
        })
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.values.len() / self.layout.width().max(1)
    }

    /// Number of the last frame.
    pub fn last_frame(&self) -> u64 {
        self.first_frame + (self.frames() as u64).saturating_sub(1)
    }

    /// Duration in seconds, counting each frame as one sample period.
    pub fn duration_s(&self) -> f64 {
        self.frames() as f64 / self.frame_rate_hz
    }

    /// The values of frame `index` (0-based).
    pub fn frame(&self, index: usize) -> &[f64] {
        let width = self.layout.width();
        &self.values[index * width..(index + 1) * width]
    }

    /// All values, frame-major.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Iterates over frames.
    pub fn iter_frames(&self) -> impl ExactSizeIterator<Item = &[f64]> {
        self.values.chunks_exact(self.layout.width().max(1))
    }
}
