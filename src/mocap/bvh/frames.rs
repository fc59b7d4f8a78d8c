//! The frames of a BVH file: one line each, exactly one number per channel.

use super::hierarchy::BvhJoint;
use crate::mocap::error::{ParseError, ParseErrorKind};
use crate::mocap::lines::{ByteTokens, LineReader, parse_number_bytes, truncate_for_message};
use crate::mocap::motion::ReadWarning;
use crate::mocap::options::ReadOptions;
use std::io::BufRead;

/// The frames read: values, count, the line of the first, and warnings.
pub(super) struct FrameValues {
    pub(super) values: Vec<f64>,
    pub(super) frames: usize,
    pub(super) first_line: usize,
    pub(super) warnings: Vec<ReadWarning>,
}

/// Reads the frame lines after `Frame Time:`; `announced` is the `Frames:` count (already bounded).
///
/// Returns the values, the number of frames read and warnings (a dropped short last frame in
/// lenient mode).
pub(super) fn read_frames<R: BufRead>(
    lines: &mut LineReader<R>,
    joints: &[BvhJoint],
    announced: usize,
    options: &ReadOptions,
) -> Result<FrameValues, ParseError> {
    let channels: Vec<(usize, usize)> = joints
        .iter()
        .enumerate()
        .flat_map(|(j, joint)| (0..joint.channels.len()).map(move |k| (j, k)))
        .collect();
    let width = channels.len();
    let describe = |index: usize| {
        let (j, k) = channels[index];
        format!("`{}` {}", joints[j].name, joints[j].channels[k].as_str())
    };
    // Grows with the lines actually read; the announced count only caps the first reservation.
    let mut values: Vec<f64> = Vec::with_capacity(announced.saturating_mul(width).min(1 << 20));
    let mut frames = 0;
    let mut short_line: Option<ParseError> = None;
    let mut warnings = Vec::new();
    let mut first_line = 0;
    while let Some(line) = lines.next_line()? {
        let (number, bytes) = (line.number, line.bytes);
        if !line.ascii
            && let Err(error) = std::str::from_utf8(bytes)
        {
            return Err(ParseError::at_line(number, ParseErrorKind::InvalidUtf8)
                .with_column(error.valid_up_to() + 1));
        }
        let mut tokens = ByteTokens::new(bytes).peekable();
        let Some(&(first_at, first)) = tokens.peek() else {
            continue;
        };
        if let Some(error) = short_line.take() {
            return Err(error);
        }
        if first_line == 0 {
            first_line = number;
        }
        if frames == announced {
            return Err(ParseError::at_line(
                number,
                ParseErrorKind::Unexpected {
                    expected: format!("the end of input after the {announced} announced frames"),
                    found: truncate_for_message(crate::mocap::lines::as_text(first)),
                },
            )
            .with_column(first_at + 1));
        }
        let start = values.len();
        let mut found = 0;
        let mut failure = None;
        for (offset, token) in tokens {
            if found == width {
                let extra = found + ByteTokens::new(&bytes[offset..]).count();
                failure = Some(
                    ParseError::at_line(number, frame_width(width, extra)).with_column(offset + 1),
                );
                break;
            }
            match parse_number_bytes(token, || describe(found)) {
                Ok(value) => values.push(value),
                Err(kind) => {
                    failure = Some(ParseError::at_line(number, kind).with_column(offset + 1));
                    break;
                }
            }
            found += 1;
        }
        if failure.is_none() && found < width {
            failure = Some(
                ParseError::at_line(number, frame_width(width, found))
                    .with_column(bytes.trim_ascii_end().len() + 1),
            );
        }
        match failure {
            None => frames += 1,
            Some(error) => {
                let truncated = match &error.kind {
                    ParseErrorKind::WrongCount {
                        expected, found, ..
                    } => found < expected,
                    ParseErrorKind::ExpectedNumber { .. } => true,
                    _ => false,
                };
                if !(options.drop_incomplete_last_frame && truncated && frames > 0) {
                    return Err(error);
                }
                values.truncate(start);
                short_line = Some(error);
            }
        }
    }
    if let Some(error) = short_line {
        warnings.push(ReadWarning {
            line: error.line,
            message: format!(
                "dropped incomplete last frame {}: {}",
                frames + 1,
                error.kind
            ),
        });
    }
    if frames < announced {
        let kind = ParseErrorKind::WrongCount {
            what: "frames (the `Frames:` header)".into(),
            expected: announced,
            found: frames,
        };
        if !(options.drop_incomplete_last_frame && frames > 0) {
            return Err(ParseError::at_line(lines.line_number(), kind));
        }
        warnings.push(ReadWarning {
            line: lines.line_number(),
            message: format!("the input stops early: {kind}"),
        });
    }
    Ok(FrameValues {
        values,
        frames,
        first_line,
        warnings,
    })
}

fn frame_width(expected: usize, found: usize) -> ParseErrorKind {
    ParseErrorKind::WrongCount {
        what: "a frame".into(),
        expected,
        found,
    }
}
