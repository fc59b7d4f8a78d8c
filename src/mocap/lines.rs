//! A bounded line reader: numbered lines without CR, with limits on line length and total size.

use super::error::{ParseError, ParseErrorKind};
use super::options::ReadOptions;
use std::io::{BufRead, Read};

/// Bookkeeping bytes charged per kept comment line against [`ReadOptions::max_comment_bytes`],
/// so that many empty comment lines cannot use unbounded memory either.
pub(crate) const COMMENT_LINE_OVERHEAD: usize = std::mem::size_of::<String>();

/// Reads lines from a [`BufRead`] into one reused buffer, never holding more than one line.
pub(crate) struct LineReader<R> {
    reader: R,
    buffer: Vec<u8>,
    line_number: usize,
    bytes_read: u64,
    max_line_bytes: usize,
    max_input_bytes: u64,
    max_comment_bytes: usize,
}

impl<R: BufRead> LineReader<R> {
    pub(crate) fn new(reader: R, options: &ReadOptions) -> Self {
        LineReader {
            reader,
            buffer: Vec::with_capacity(256),
            line_number: 0,
            bytes_read: 0,
            max_line_bytes: options.max_line_bytes,
            max_input_bytes: options.max_input_bytes,
            max_comment_bytes: options.max_comment_bytes,
        }
    }

    /// The number of the line last returned (1-based).
    pub(crate) fn line_number(&self) -> usize {
        self.line_number
    }

    /// [`ReadOptions::max_comment_bytes`] of the options this reader was made with.
    pub(crate) fn max_comment_bytes(&self) -> usize {
        self.max_comment_bytes
    }

    /// The next line as bytes without its `\n` or `\r\n`, or `None` at the end of input.
    pub(crate) fn next_line(&mut self) -> Result<Option<(usize, &[u8])>, ParseError> {
        self.buffer.clear();
        let limit = self.max_line_bytes as u64 + 2;
        let read = (&mut self.reader)
            .take(limit)
            .read_until(b'\n', &mut self.buffer)
            .map_err(|error| {
                ParseError::at_line(self.line_number + 1, ParseErrorKind::Io(error.to_string()))
            })?;
        if read == 0 {
            return Ok(None);
        }
        self.line_number += 1;
        self.bytes_read += read as u64;
        if self.bytes_read > self.max_input_bytes {
            return Err(ParseError::at_line(
                self.line_number,
                ParseErrorKind::InputTooLarge {
                    limit: self.max_input_bytes,
                },
            ));
        }
        let mut line: &[u8] = &self.buffer;
        if let Some(rest) = line.strip_suffix(b"\n") {
            line = rest;
        }
        if let Some(rest) = line.strip_suffix(b"\r") {
            line = rest;
        }
        if line.len() > self.max_line_bytes {
            return Err(ParseError::at_line(
                self.line_number,
                ParseErrorKind::LineTooLong {
                    limit: self.max_line_bytes,
                },
            ));
        }
        Ok(Some((self.line_number, line)))
    }

    /// The next line as text, with its number.
    pub(crate) fn next_text_line(&mut self) -> Result<Option<(usize, &str)>, ParseError> {
        match self.next_line()? {
            None => Ok(None),
            Some((number, bytes)) => std::str::from_utf8(bytes)
                .map(|text| Some((number, text)))
                .map_err(|error| {
                    ParseError::at_line(number, ParseErrorKind::InvalidUtf8)
                        .with_column(error.valid_up_to() + 1)
                }),
        }
    }
}

/// Splits a line into whitespace-separated tokens with their 1-based columns.
pub(crate) fn tokens(line: &str) -> impl Iterator<Item = (usize, &str)> {
    let base = line.as_ptr() as usize;
    line.split_ascii_whitespace()
        .map(move |token| (token.as_ptr() as usize - base + 1, token))
}

/// Parses a finite number, or says what was expected.
pub(crate) fn parse_number(
    token: &str,
    what: impl FnOnce() -> String,
) -> Result<f64, ParseErrorKind> {
    match token.parse::<f64>() {
        Ok(value) if value.is_finite() => Ok(value),
        Ok(_) => Err(ParseErrorKind::NonFinite {
            what: what(),
            found: token.to_string(),
        }),
        Err(_) => Err(ParseErrorKind::ExpectedNumber {
            what: what(),
            found: truncate_for_message(token),
        }),
    }
}

/// Shortens a token for an error message so a huge garbage token does not make a huge error.
pub(crate) fn truncate_for_message(token: &str) -> String {
    const MAX_CHARS: usize = 40;
    if token.chars().count() <= MAX_CHARS {
        token.to_string()
    } else {
        let head: String = token.chars().take(MAX_CHARS).collect();
        format!("{head}…")
    }
}
