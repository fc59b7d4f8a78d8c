//! AMC reader: text to a [`Motion`] checked against its [`Skeleton`].

use super::error::{ParseError, ParseErrorKind};
use super::lines::{
    ByteTokens, COMMENT_LINE_OVERHEAD, Line, LineReader, as_text, parse_number_bytes,
    truncate_for_message,
};
use super::motion::{Motion, MotionLayout, ReadWarning};
use super::options::ReadOptions;
use super::skeleton::{AngleUnit, Skeleton};
use std::collections::HashMap;
use std::io::BufRead;

/// Parses an AMC motion for `skeleton` from any buffered reader.
pub fn parse_amc<R: BufRead>(
    reader: R,
    skeleton: &Skeleton,
    options: &ReadOptions,
) -> Result<Motion, ParseError> {
    AmcParser::new(skeleton, options).run(LineReader::new(reader, options))
}

/// Parses an AMC motion held in a string.
pub fn parse_amc_str(text: &str, skeleton: &Skeleton) -> Result<Motion, ParseError> {
    parse_amc(text.as_bytes(), skeleton, &ReadOptions::default())
}

/// The frame being read.
struct OpenFrame {
    number: u64,
    line: usize,
    filled: usize,
}

struct AmcParser<'a> {
    skeleton: &'a Skeleton,
    options: &'a ReadOptions,
    layout: MotionLayout,
    by_name: HashMap<&'a [u8], usize>,
    seen_in_frame: Vec<bool>,
    first_order: Vec<usize>,
    values: Vec<f64>,
    comments: Vec<String>,
    comment_bytes: usize,
    fully_specified: bool,
    angle_unit: Option<AngleUnit>,
    first_frame: Option<u64>,
    frame: Option<OpenFrame>,
    frames_done: usize,
    /// A short bone line seen in lenient mode: fatal unless the input ends right after it.
    short_line: Option<ParseError>,
    warnings: Vec<ReadWarning>,
}

impl<'a> AmcParser<'a> {
    fn new(skeleton: &'a Skeleton, options: &'a ReadOptions) -> Self {
        let layout = MotionLayout::for_skeleton(skeleton);
        let by_name = layout
            .segments
            .iter()
            .enumerate()
            .map(|(index, segment)| (skeleton.segment_name(segment.segment).as_bytes(), index))
            .collect();
        let segments = layout.segments.len();
        AmcParser {
            skeleton,
            options,
            layout,
            by_name,
            seen_in_frame: vec![false; segments],
            first_order: Vec::with_capacity(segments),
            values: Vec::new(),
            comments: Vec::new(),
            comment_bytes: 0,
            fully_specified: false,
            angle_unit: None,
            first_frame: None,
            frame: None,
            frames_done: 0,
            short_line: None,
            warnings: Vec::new(),
        }
    }

    fn run<R: BufRead>(mut self, mut lines: LineReader<R>) -> Result<Motion, ParseError> {
        while let Some(Line {
            number,
            bytes: line,
            ascii,
        }) = lines.next_line()?
        {
            // Bone lines are read as bytes; a line with non-ASCII bytes must still be UTF-8.
            if !ascii && let Err(error) = std::str::from_utf8(line) {
                return Err(ParseError::at_line(number, ParseErrorKind::InvalidUtf8)
                    .with_column(error.valid_up_to() + 1));
            }
            let trimmed = line.trim_ascii_start();
            if trimmed.is_empty() {
                continue;
            }
            // A broken bone line is forgiven only when it is the last line of the input.
            if let Some(error) = self.short_line.take() {
                return Err(error);
            }
            if let Some(comment) = trimmed.strip_prefix(b"#") {
                if self.first_frame.is_none() {
                    let comment = as_text(comment).trim_end();
                    self.comment_bytes += comment.len() + COMMENT_LINE_OVERHEAD;
                    if self.comment_bytes > self.options.max_comment_bytes {
                        return Err(ParseError::at_line(
                            number,
                            ParseErrorKind::CommentsTooLarge {
                                limit: self.options.max_comment_bytes,
                            },
                        ));
                    }
                    self.comments.push(comment.to_string());
                }
                continue;
            }
            let column = line.len() - trimmed.len() + 1;
            if trimmed.starts_with(b":") {
                self.header(as_text(trimmed.trim_ascii_end()), number, column)?;
                continue;
            }
            if trimmed[0].is_ascii_digit() && !self.starts_with_bone_name(trimmed) {
                self.frame_line(as_text(trimmed.trim_ascii_end()), number, column)?;
                continue;
            }
            if let Err(error) = self.bone_line(line, number) {
                if !(self.options.drop_incomplete_last_frame
                    && self.frames_done > 0
                    && may_be_truncation(&error.kind))
                {
                    return Err(error);
                }
                self.short_line = Some(error);
            }
        }
        self.finish(lines.line_number())
    }

    fn header(&mut self, keyword: &str, line: usize, column: usize) -> Result<(), ParseError> {
        let error = |kind| ParseError::at_line(line, kind).with_column(column);
        if self.first_frame.is_some() {
            return Err(error(ParseErrorKind::Unexpected {
                expected: "a frame number or a bone line".into(),
                found: truncate_for_message(keyword),
            }));
        }
        let upper = keyword.to_ascii_uppercase();
        match upper.as_str() {
            ":FULLY-SPECIFIED" => {
                if self.fully_specified {
                    return Err(error(ParseErrorKind::DuplicateKeyword { keyword: upper }));
                }
                self.fully_specified = true;
            }
            ":DEGREES" | ":RADIANS" => {
                if self.angle_unit.is_some() {
                    return Err(error(ParseErrorKind::DuplicateKeyword { keyword: upper }));
                }
                self.angle_unit = Some(if upper == ":DEGREES" {
                    AngleUnit::Degrees
                } else {
                    AngleUnit::Radians
                });
            }
            _ => {
                return Err(error(ParseErrorKind::UnknownKeyword {
                    keyword: truncate_for_message(keyword),
                }));
            }
        }
        Ok(())
    }

    fn frame_line(&mut self, text: &str, line: usize, column: usize) -> Result<(), ParseError> {
        let error = |kind| ParseError::at_line(line, kind).with_column(column);
        let number: u64 = text.parse().map_err(|_| {
            error(ParseErrorKind::Unexpected {
                expected: "a frame number alone on its line".into(),
                found: truncate_for_message(text),
            })
        })?;
        if let Some(open) = self.frame.take() {
            self.close_frame(&open)?;
            let Some(expected) = open.number.checked_add(1) else {
                return Err(error(ParseErrorKind::Unexpected {
                    expected: "the end of input after the largest frame number".into(),
                    found: truncate_for_message(text),
                }));
            };
            if number != expected {
                return Err(error(ParseErrorKind::FrameNotContiguous {
                    previous: open.number,
                    expected,
                    found: number,
                }));
            }
        } else if self.first_frame.is_none() {
            self.first_frame = Some(number);
        }
        if self.frames_done >= self.options.max_frames {
            return Err(error(ParseErrorKind::TooManyFrames {
                limit: self.options.max_frames,
            }));
        }
        let width = self.layout.width();
        self.values.resize(self.values.len() + width, f64::NAN);
        self.seen_in_frame.fill(false);
        self.frame = Some(OpenFrame {
            number,
            line,
            filled: 0,
        });
        Ok(())
    }

    /// Reads `name value...` into the open frame; `line` is checked UTF-8 with a token.
    fn bone_line(&mut self, line: &[u8], number: usize) -> Result<(), ParseError> {
        let mut tokens = ByteTokens::new(line);
        let (name_at, name_bytes) = tokens.next().unwrap_or((0, b""));
        let at = |kind, offset: usize| ParseError::at_line(number, kind).with_column(offset + 1);
        let Some(open) = self.frame.as_ref() else {
            return Err(at(
                ParseErrorKind::Unexpected {
                    expected: "a frame number before the first bone line".into(),
                    found: truncate_for_message(as_text(name_bytes)),
                },
                name_at,
            ));
        };
        let frame_number = open.number;
        let position = open.filled;
        let segment = self.find_segment(name_bytes, position).ok_or_else(|| {
            let name = as_text(name_bytes);
            let kind = match self.skeleton.bone_index(name) {
                Some(_) => ParseErrorKind::BoneWithoutDofs {
                    bone: name.to_string(),
                    frame: frame_number,
                },
                // A complete frame ends where the next frame number belongs: a word there is
                // most likely that number, mistyped.
                None if position == self.layout.segments.len() => ParseErrorKind::Unexpected {
                    expected: "a frame number or a bone line".into(),
                    found: truncate_for_message(name),
                },
                None => ParseErrorKind::UnknownBone {
                    name: truncate_for_message(name),
                },
            };
            at(kind, name_at)
        })?;
        let channels = &self.layout.segments[segment];
        let name = channels.name.as_str();
        if std::mem::replace(&mut self.seen_in_frame[segment], true) {
            return Err(at(
                ParseErrorKind::BoneRepeated {
                    bone: name.to_string(),
                    frame: frame_number,
                },
                name_at,
            ));
        }
        let expected = channels.dofs.len();
        let row_start = self.values.len() - self.layout.width() + channels.offset;
        let mut found = 0;
        let row = &mut self.values[row_start..row_start + expected];
        while let Some((offset, token)) = tokens.next() {
            let Some(slot) = row.get_mut(found) else {
                let found = found + 1 + tokens.count();
                return Err(at(wrong_count(name, expected, found), offset));
            };
            *slot = parse_number_bytes(token, || {
                format!("`{}` {}", name, channels.dofs[found].as_str())
            })
            .map_err(|kind| at(kind, offset))?;
            found += 1;
        }
        if found != expected {
            return Err(at(wrong_count(name, expected, found), name_at));
        }
        if self.frames_done == 0 {
            self.first_order.push(segment);
        }
        if let Some(open) = self.frame.as_mut() {
            open.filled += 1;
        }
        Ok(())
    }

    /// Whether a line that starts with a digit is a bone line (a bone may be called `1st`).
    fn starts_with_bone_name(&self, trimmed: &[u8]) -> bool {
        let name = ByteTokens::new(trimmed).next().map_or(&b""[..], |(_, t)| t);
        self.by_name.contains_key(name)
    }

    /// Looks the bone up, trying first the one that stood at this place in the first frame.
    fn find_segment(&self, name: &[u8], position: usize) -> Option<usize> {
        if let Some(&guess) = self.first_order.get(position)
            && self.layout.segments[guess].name.as_bytes() == name
        {
            return Some(guess);
        }
        self.by_name.get(name).copied()
    }

    fn close_frame(&mut self, open: &OpenFrame) -> Result<(), ParseError> {
        if open.filled == self.layout.segments.len() {
            self.frames_done += 1;
            return Ok(());
        }
        Err(ParseError::at_line(
            open.line,
            ParseErrorKind::IncompleteFrame {
                frame: open.number,
                missing: self.missing_bones(),
            },
        ))
    }

    /// The bones the open frame lacks, at most five by name so that the message stays short.
    fn missing_bones(&self) -> String {
        const SHOWN: usize = 5;
        let mut missing = self
            .layout
            .segments
            .iter()
            .zip(&self.seen_in_frame)
            .filter(|(_, seen)| !**seen)
            .map(|(segment, _)| truncate_for_message(&segment.name));
        let names: Vec<String> = missing
            .by_ref()
            .take(SHOWN)
            .map(|n| format!("`{n}`"))
            .collect();
        let more = missing.count();
        let mut text = names.join(", ");
        if more > 0 {
            text.push_str(&format!(" and {more} more"));
        }
        text
    }

    fn finish(mut self, last_line: usize) -> Result<Motion, ParseError> {
        let short_line = self.short_line.take();
        if let Some(open) = self.frame.take() {
            let complete = short_line.is_none() && open.filled == self.layout.segments.len();
            if complete {
                self.frames_done += 1;
            } else if self.options.drop_incomplete_last_frame {
                let width = self.layout.width();
                self.values.truncate(self.values.len() - width);
                // The warning names the line a strict read would have failed on.
                let (line, what) = match short_line {
                    Some(error) => (error.line, error.kind.to_string()),
                    None => (open.line, format!("missing {}", self.missing_bones())),
                };
                self.warnings.push(ReadWarning {
                    line,
                    message: format!(
                        "dropped incomplete last frame {} begun on line {}: {what}",
                        open.number, open.line
                    ),
                });
            } else {
                self.close_frame(&open)?;
            }
        }
        if self.frames_done == 0 {
            return Err(ParseError::at_line(last_line, ParseErrorKind::NoFrames));
        }
        let angle_unit = self.angle_unit.unwrap_or(self.skeleton.units.angle);
        let mut layout = self.layout;
        if self.first_order.len() == layout.segments.len() {
            layout.line_order = self.first_order;
        }
        let mut motion = Motion::from_values(
            layout,
            angle_unit,
            self.first_frame.unwrap_or(1),
            self.values,
        )
        .ok_or_else(|| ParseError::at_line(last_line, ParseErrorKind::NoFrames))?;
        motion.comments = self.comments;
        motion.fully_specified = self.fully_specified;
        motion.warnings = self.warnings;
        Ok(motion)
    }
}

/// Whether a bone-line error could come from the input stopping in the middle of that line:
/// too few values, a number cut short (`-`, `1e`) or a bone name cut short.
fn may_be_truncation(kind: &ParseErrorKind) -> bool {
    match kind {
        ParseErrorKind::WrongCount {
            expected, found, ..
        } => found < expected,
        ParseErrorKind::ExpectedNumber { .. } | ParseErrorKind::UnknownBone { .. } => true,
        _ => false,
    }
}

fn wrong_count(bone: &str, expected: usize, found: usize) -> ParseErrorKind {
    ParseErrorKind::WrongCount {
        what: format!("bone `{bone}`"),
        expected,
        found,
    }
}
