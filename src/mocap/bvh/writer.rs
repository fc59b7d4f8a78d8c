//! BVH writer: the hierarchy from an ASF skeleton, then frames one at a time (for streaming).

use super::error::BvhError;
use super::euler::{euler_angles, unwrap_towards};
use crate::mocap::{AngleUnit, AxisOrder, Kinematics, Motion, MotionLayout, Segment, Skeleton};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::io::Write;

/// `Rz · Ry · Rx`: the rotation about x applies first, matching `CHANNELS … Zrotation Yrotation Xrotation`.
const CHANNEL_ORDER: AxisOrder = AxisOrder::XYZ;

/// Writes a BVH header for a skeleton, then frames of Acclaim values converted to BVH channels.
///
/// BVH announces its frame count before the frames, so the count is fixed when the writer is made;
/// [`BvhWriter::finish`] fails when a different number of frames was written.
pub struct BvhWriter<W> {
    out: W,
    kinematics: Kinematics,
    layout_width: usize,
    angle_unit: AngleUnit,
    /// Joint order of the channels: `0` is the root, `1 + i` is bone `i` (depth-first).
    joints: Vec<usize>,
    parents: Vec<Option<usize>>,
    previous: Option<Vec<f64>>,
    announced: usize,
    written: usize,
    line: String,
}

impl<W: Write> BvhWriter<W> {
    /// Writes the `HIERARCHY` and the `MOTION` header for `frames` frames at `frame_rate_hz`.
    /// Frames passed to [`BvhWriter::write_frame`] follow `layout`, with angles in `angle_unit`.
    pub fn new(
        mut out: W,
        skeleton: &Skeleton,
        layout: &MotionLayout,
        angle_unit: AngleUnit,
        frame_rate_hz: f64,
        frames: usize,
    ) -> Result<Self, BvhError> {
        if !(frame_rate_hz > 0.0 && frame_rate_hz.is_finite()) {
            return Err(BvhError::FrameRate(frame_rate_hz));
        }
        let kinematics = Kinematics::new(skeleton, layout);
        let offsets = kinematics.rest_offsets_m();
        let mut text = String::from("HIERARCHY\n");
        text.push_str("ROOT root\n{\n\tOFFSET 0 0 0\n");
        text.push_str("\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n");
        let mut joints = vec![0];
        for child in skeleton.children(Segment::Root) {
            write_joint(skeleton, &offsets, child, 1, &mut text, &mut joints);
        }
        text.push_str("}\nMOTION\n");
        let _ = writeln!(text, "Frames: {frames}");
        let _ = writeln!(text, "Frame Time: {}", 1.0 / frame_rate_hz);
        out.write_all(text.as_bytes())?;
        Ok(BvhWriter {
            out,
            parents: kinematics.parents(),
            kinematics,
            layout_width: layout.width(),
            angle_unit,
            joints,
            previous: None,
            announced: frames,
            written: 0,
            line: String::with_capacity(4096),
        })
    }

    /// Converts one frame of Acclaim values (in the writer's layout) and writes its line.
    pub fn write_frame(&mut self, values: &[f64]) -> Result<(), BvhError> {
        if values.len() != self.layout_width {
            return Err(BvhError::FrameWidth {
                expected: self.layout_width,
                found: values.len(),
            });
        }
        let pose = self.kinematics.pose(values, self.angle_unit);
        let mut channels = Vec::with_capacity(3 + 3 * self.joints.len());
        channels.extend(pose.positions[0].iter().copied());
        for &joint in &self.joints {
            let local = match self.parents[joint] {
                Some(parent) => pose.rotations[parent].transpose() * pose.rotations[joint],
                None => pose.rotations[joint],
            };
            let [x, y, z] = euler_angles(CHANNEL_ORDER, &local).map(f64::to_degrees);
            channels.extend([z, y, x]);
        }
        if let Some(previous) = &self.previous {
            for (value, before) in channels.iter_mut().zip(previous).skip(3) {
                *value = unwrap_towards(*value, *before, 360.0);
            }
        }
        self.line.clear();
        for (index, value) in channels.iter().enumerate() {
            if index > 0 {
                self.line.push(' ');
            }
            let value = if value.abs() < 5e-8 { 0.0 } else { *value };
            let _ = write!(self.line, "{value:.7}");
        }
        self.line.push('\n');
        self.out.write_all(self.line.as_bytes())?;
        self.previous = Some(channels);
        self.written += 1;
        Ok(())
    }

    /// Checks the frame count, flushes and returns the inner writer.
    pub fn finish(mut self) -> Result<W, BvhError> {
        if self.written != self.announced {
            return Err(BvhError::FrameCount {
                announced: self.announced,
                written: self.written,
            });
        }
        self.out.flush()?;
        Ok(self.out)
    }
}

fn write_joint(
    skeleton: &Skeleton,
    offsets: &[Vector3<f64>],
    bone: usize,
    depth: usize,
    text: &mut String,
    joints: &mut Vec<usize>,
) {
    let indent = "\t".repeat(depth);
    let parent_offset = skeleton.bones[bone]
        .parent
        .map_or_else(Vector3::zeros, |parent| offsets[parent + 1]);
    let _ = writeln!(text, "{indent}JOINT {}", skeleton.bones[bone].name);
    let _ = writeln!(text, "{indent}{{");
    let _ = writeln!(text, "{indent}\tOFFSET {}", vector_text(&parent_offset));
    let _ = writeln!(text, "{indent}\tCHANNELS 3 Zrotation Yrotation Xrotation");
    joints.push(bone + 1);
    let children: Vec<usize> = skeleton.children(Segment::Bone(bone)).collect();
    if children.is_empty() {
        let _ = writeln!(text, "{indent}\tEnd Site");
        let _ = writeln!(text, "{indent}\t{{");
        let _ = writeln!(
            text,
            "{indent}\t\tOFFSET {}",
            vector_text(&offsets[bone + 1])
        );
        let _ = writeln!(text, "{indent}\t}}");
    }
    for child in children {
        write_joint(skeleton, offsets, child, depth + 1, text, joints);
    }
    let _ = writeln!(text, "{indent}}}");
}

fn vector_text(v: &Vector3<f64>) -> String {
    let clean = |x: f64| if x.abs() < 1e-15 { 0.0 } else { x };
    format!("{} {} {}", clean(v.x), clean(v.y), clean(v.z))
}

/// Writes a whole motion as BVH at the motion's frame rate.
pub fn write_bvh<W: Write>(skeleton: &Skeleton, motion: &Motion, out: W) -> Result<W, BvhError> {
    let mut writer = BvhWriter::new(
        out,
        skeleton,
        &motion.layout,
        motion.angle_unit,
        motion.frame_rate_hz,
        motion.frames(),
    )?;
    for frame in motion.iter_frames() {
        writer.write_frame(frame)?;
    }
    writer.finish()
}
