//! The words of a BVH header, with their line and column, pulled from a bounded line reader.

use crate::mocap::error::{ParseError, ParseErrorKind};
use crate::mocap::lines::{LineReader, parse_number, tokens, truncate_for_message};
use std::io::BufRead;

/// One whitespace-separated word of the header.
pub(super) struct Word {
    /// 1-based line.
    pub(super) line: usize,
    /// 1-based column of its first byte.
    pub(super) column: usize,
    /// The word.
    pub(super) text: String,
}

impl Word {
    /// An error at this word.
    pub(super) fn error(&self, kind: ParseErrorKind) -> ParseError {
        ParseError::at_line(self.line, kind).with_column(self.column)
    }

    /// An `Unexpected` error at this word.
    pub(super) fn unexpected(&self, expected: impl Into<String>) -> ParseError {
        self.error(ParseErrorKind::Unexpected {
            expected: expected.into(),
            found: truncate_for_message(&self.text),
        })
    }

    /// Whether the word is `keyword`, ignoring ASCII case.
    pub(super) fn is(&self, keyword: &str) -> bool {
        self.text.eq_ignore_ascii_case(keyword)
    }
}

/// Words of the header, read line by line so that only one line is held at a time.
pub(super) struct Words<R> {
    pub(super) lines: LineReader<R>,
    pending: std::collections::VecDeque<Word>,
}

impl<R: BufRead> Words<R> {
    pub(super) fn new(lines: LineReader<R>) -> Self {
        Words {
            lines,
            pending: std::collections::VecDeque::new(),
        }
    }

    /// The next word, or `None` at the end of input.
    pub(super) fn next(&mut self) -> Result<Option<Word>, ParseError> {
        while self.pending.is_empty() {
            let Some((line, text)) = self.lines.next_text_line()? else {
                return Ok(None);
            };
            self.pending.extend(tokens(text).map(|(column, word)| Word {
                line,
                column,
                text: word.to_string(),
            }));
        }
        Ok(self.pending.pop_front())
    }

    /// Whether words remain on the line last read.
    pub(super) fn rest_of_line(&mut self) -> Option<Word> {
        self.pending.pop_front()
    }

    /// The next word; the end of input is an error that says what was `expected`.
    pub(super) fn take(&mut self, expected: &str) -> Result<Word, ParseError> {
        match self.next()? {
            Some(word) => Ok(word),
            None => Err(ParseError::at_line(
                self.lines.line_number(),
                ParseErrorKind::Unexpected {
                    expected: expected.to_string(),
                    found: "the end of input".into(),
                },
            )),
        }
    }

    /// The next word, which must be `keyword` (ASCII case ignored).
    pub(super) fn expect(&mut self, keyword: &str) -> Result<Word, ParseError> {
        let word = self.take(&format!("`{keyword}`"))?;
        if word.is(keyword) {
            Ok(word)
        } else {
            Err(word.unexpected(format!("`{keyword}`")))
        }
    }

    /// The next word as a finite number.
    pub(super) fn number(&mut self, what: &str) -> Result<f64, ParseError> {
        let word = self.take(what)?;
        parse_number(&word.text, || what.to_string()).map_err(|kind| word.error(kind))
    }

    /// The next word as a whole number no larger than `max`.
    pub(super) fn count(&mut self, what: &str, max: usize) -> Result<(Word, usize), ParseError> {
        let word = self.take(what)?;
        match word.text.parse::<usize>() {
            Ok(value) if value <= max => Ok((word, value)),
            _ => Err(word.unexpected(format!("{what} (a whole number up to {max})"))),
        }
    }
}
