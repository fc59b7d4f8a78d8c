//! A bounded line reader: numbered lines without CR, with limits on line length and total size.

use super::error::{ParseError, ParseErrorKind};
use super::options::ReadOptions;
use std::io::{BufRead, Read};

/// Bookkeeping bytes charged per kept comment line against [`ReadOptions::max_comment_bytes`],
/// so that many empty comment lines cannot use unbounded memory either.
pub(crate) const COMMENT_LINE_OVERHEAD: usize = std::mem::size_of::<String>();

/// One line of input, without its line end.
pub(crate) struct Line<'a> {
    /// 1-based line number.
    pub(crate) number: usize,
    /// The bytes of the line.
    pub(crate) bytes: &'a [u8],
    /// Whether every byte is ASCII (and so the line is UTF-8 text).
    pub(crate) ascii: bool,
}

/// Reads lines from a [`BufRead`] into one reused buffer, never holding more than one line.
pub(crate) struct LineReader<R> {
    reader: R,
    buffer: Vec<u8>,
    line_number: usize,
    bytes_read: u64,
    max_line_bytes: usize,
    max_input_bytes: u64,
    max_comment_bytes: usize,
    /// Bytes of the line last returned that are still in the reader's buffer.
    consumed_on_next: usize,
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
            consumed_on_next: 0,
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
    ///
    /// A line that lies whole in the reader's buffer is returned from there without copying;
    /// only a line that straddles two fills is gathered in the line buffer.
    pub(crate) fn next_line(&mut self) -> Result<Option<Line<'_>>, ParseError> {
        if self.consumed_on_next > 0 {
            self.reader.consume(self.consumed_on_next);
            self.consumed_on_next = 0;
        }
        let io_error = |line: usize| {
            move |error: std::io::Error| {
                ParseError::at_line(line + 1, ParseErrorKind::Io(error.to_string()))
            }
        };
        // Up to the longest allowed line plus its `\r\n`: one more byte is already too long.
        let limit = self.max_line_bytes.saturating_add(2);
        let (available, newline) = {
            let buffered = self.reader.fill_buf().map_err(io_error(self.line_number))?;
            let window = &buffered[..buffered.len().min(limit)];
            (buffered.len(), scan_line(window))
        };
        if available == 0 {
            return Ok(None);
        }
        let (newline, mut ascii) = newline;
        let read = match newline {
            Some(end) => {
                self.consumed_on_next = end + 1;
                end + 1
            }
            None => {
                self.buffer.clear();
                let read = (&mut self.reader)
                    .take(limit as u64)
                    .read_until(b'\n', &mut self.buffer)
                    .map_err(io_error(self.line_number))?;
                ascii = self.buffer.is_ascii();
                read
            }
        };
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
        let mut line: &[u8] = if newline.is_some() {
            // The same bytes `fill_buf` just returned: it does not read while data is buffered.
            let buffered = self
                .reader
                .fill_buf()
                .map_err(io_error(self.line_number - 1))?;
            &buffered[..read]
        } else {
            &self.buffer
        };
        if let Some(rest) = line.strip_suffix(b"\n") {
            line = rest;
        }
        if let Some(rest) = line.strip_suffix(b"\r") {
            line = rest;
        }
        // A byte-order mark (as some Windows tools write) is not part of the first line.
        if self.line_number == 1
            && let Some(rest) = line.strip_prefix(b"\xEF\xBB\xBF")
        {
            line = rest;
            ascii = rest.is_ascii();
        }
        if line.len() > self.max_line_bytes {
            return Err(ParseError::at_line(
                self.line_number,
                ParseErrorKind::LineTooLong {
                    limit: self.max_line_bytes,
                },
            ));
        }
        Ok(Some(Line {
            number: self.line_number,
            bytes: line,
            ascii,
        }))
    }

    /// The next line as text, with its number.
    pub(crate) fn next_text_line(&mut self) -> Result<Option<(usize, &str)>, ParseError> {
        match self.next_line()? {
            None => Ok(None),
            Some(Line { number, bytes, .. }) => std::str::from_utf8(bytes)
                .map(|text| Some((number, text)))
                .map_err(|error| {
                    ParseError::at_line(number, ParseErrorKind::InvalidUtf8)
                        .with_column(error.valid_up_to() + 1)
                }),
        }
    }
}

/// The index of the first `\n` in `bytes`, and whether every byte before it is ASCII.
///
/// Scans eight bytes at a time: a byte equal to `\n` becomes zero after the XOR, and the classic
/// zero-byte test flags it; the lowest flag is exact, which is the one used.
fn scan_line(bytes: &[u8]) -> (Option<usize>, bool) {
    const ONES: u64 = 0x0101_0101_0101_0101;
    const HIGH_BITS: u64 = 0x8080_8080_8080_8080;
    const NEWLINES: u64 = ONES * b'\n' as u64;
    let (words, tail) = bytes.as_chunks::<8>();
    let mut seen = 0u64;
    for (index, word) in words.iter().enumerate() {
        let word = u64::from_le_bytes(*word);
        let x = word ^ NEWLINES;
        let flags = x.wrapping_sub(ONES) & !x & HIGH_BITS;
        if flags != 0 {
            let within = (flags.trailing_zeros() / 8) as usize;
            let before = u64::MAX.checked_shr(64 - 8 * within as u32).unwrap_or(0);
            seen |= word & before;
            return (Some(index * 8 + within), seen & HIGH_BITS == 0);
        }
        seen |= word;
    }
    let offset = words.len() * 8;
    for (index, &byte) in tail.iter().enumerate() {
        if byte == b'\n' {
            return (Some(offset + index), seen & HIGH_BITS == 0);
        }
        seen |= u64::from(byte);
    }
    (None, seen & HIGH_BITS == 0)
}

/// Whitespace-separated tokens of a line of bytes, with their 0-based start offsets.
pub(crate) struct ByteTokens<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> ByteTokens<'a> {
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        ByteTokens { bytes, at: 0 }
    }
}

impl<'a> Iterator for ByteTokens<'a> {
    type Item = (usize, &'a [u8]);

    fn next(&mut self) -> Option<Self::Item> {
        let bytes = self.bytes;
        while self.at < bytes.len() && bytes[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        if self.at == bytes.len() {
            return None;
        }
        let start = self.at;
        while self.at < bytes.len() && !bytes[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        Some((start, &bytes[start..self.at]))
    }
}

/// Bytes already known to be UTF-8 (a checked line, or a piece of it cut at ASCII bytes) as text.
pub(crate) fn as_text(bytes: &[u8]) -> &str {
    std::str::from_utf8(bytes).unwrap_or_default()
}

/// Splits a line into whitespace-separated tokens with their 1-based columns.
pub(crate) fn tokens(line: &str) -> impl Iterator<Item = (usize, &str)> {
    let base = line.as_ptr() as usize;
    line.split_ascii_whitespace()
        .map(move |token| (token.as_ptr() as usize - base + 1, token))
}

/// Parses a finite number, or says what was expected. The result is the correctly rounded value
/// of the decimal text, exactly as `str::parse::<f64>` gives it.
pub(crate) fn parse_number(
    token: &str,
    what: impl FnOnce() -> String,
) -> Result<f64, ParseErrorKind> {
    if let Some(value) = parse_decimal_fast(token.as_bytes()) {
        return Ok(value);
    }
    match token.parse::<f64>() {
        Ok(value) if value.is_finite() => Ok(value),
        Ok(_) => Err(ParseErrorKind::NonFinite {
            what: what(),
            found: truncate_for_message(token),
        }),
        Err(_) => Err(ParseErrorKind::ExpectedNumber {
            what: what(),
            found: truncate_for_message(token),
        }),
    }
}

/// [`parse_number`] for a token of a checked line, given as bytes.
pub(crate) fn parse_number_bytes(
    token: &[u8],
    what: impl FnOnce() -> String,
) -> Result<f64, ParseErrorKind> {
    match parse_decimal_fast(token) {
        Some(value) => Ok(value),
        None => parse_number(as_text(token), what),
    }
}

/// Exact powers of ten: every `10^k` for `k <= 22` is a double without rounding.
const POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parses plain decimals such as `-24.5842` or `1.15894e-014` on Clinger's fast path: when the
/// digits form an integer `m <= 2^53` and the scale is `10^k` with `|k| <= 22`, both are exact
/// doubles and one multiplication or division rounds correctly, so the result equals
/// `str::parse`. Returns `None` for anything else (more digits, big exponents, `inf`, junk),
/// which the caller hands to `str::parse`.
pub(crate) fn parse_decimal_fast(bytes: &[u8]) -> Option<f64> {
    let mut at = 0;
    let negative = match bytes.first()? {
        b'-' => {
            at = 1;
            true
        }
        b'+' => {
            at = 1;
            false
        }
        _ => false,
    };
    let mut mantissa: u64 = 0;
    let integer_start = at;
    while let Some(digit) = bytes
        .get(at)
        .and_then(|b| b.checked_sub(b'0'))
        .filter(|d| *d < 10)
    {
        mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(digit));
        at += 1;
    }
    let mut digits = at - integer_start;
    let mut fraction_digits = 0;
    if bytes.get(at) == Some(&b'.') {
        at += 1;
        let fraction_start = at;
        while let Some(digit) = bytes
            .get(at)
            .and_then(|b| b.checked_sub(b'0'))
            .filter(|d| *d < 10)
        {
            mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(digit));
            at += 1;
        }
        fraction_digits = at - fraction_start;
        digits += fraction_digits;
    }
    // 19 digits always fit in a u64; more may have wrapped.
    if digits == 0 || digits > 19 {
        return None;
    }
    let mut exponent: i32 = 0;
    if matches!(bytes.get(at), Some(b'e' | b'E')) {
        at += 1;
        let exponent_negative = match bytes.get(at) {
            Some(b'-') => {
                at += 1;
                true
            }
            Some(b'+') => {
                at += 1;
                false
            }
            _ => false,
        };
        let exponent_start = at;
        while at - exponent_start < 4
            && let Some(digit) = bytes
                .get(at)
                .and_then(|b| b.checked_sub(b'0'))
                .filter(|d| *d < 10)
        {
            exponent = exponent * 10 + i32::from(digit);
            at += 1;
        }
        if at == exponent_start {
            return None;
        }
        if exponent_negative {
            exponent = -exponent;
        }
    }
    if at != bytes.len() {
        return None;
    }
    let magnitude = if mantissa == 0 {
        0.0
    } else {
        if mantissa > 1 << 53 {
            return None;
        }
        let scale = exponent - fraction_digits as i32;
        let power = *POWERS_OF_TEN.get(scale.unsigned_abs() as usize)?;
        if scale >= 0 {
            mantissa as f64 * power
        } else {
            mantissa as f64 / power
        }
    };
    Some(if negative { -magnitude } else { magnitude })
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

#[cfg(test)]
mod tests {
    use super::{ByteTokens, parse_decimal_fast, scan_line};
    use proptest::prelude::*;

    /// The fast path either declines or agrees with `str::parse` to the bit.
    fn agrees(text: &str) -> Result<(), TestCaseError> {
        if let Some(fast) = parse_decimal_fast(text.as_bytes()) {
            let slow: f64 = text
                .parse()
                .map_err(|_| TestCaseError::fail(format!("fast path accepted `{text}`")))?;
            prop_assert_eq!(fast.to_bits(), slow.to_bits(), "`{}`", text);
        }
        Ok(())
    }

    #[test]
    fn typical_tokens_take_the_fast_path_and_agree() {
        for text in [
            "0",
            "-0",
            "+0",
            "-0.0",
            "24.5842",
            "-2.43511e-015",
            "1.15894E+014",
            "7.12502",
            "9007199254740992",
            "0.1",
            "1.",
            ".5",
            "-.5",
            "123456789012345e-22",
            "1e22",
            "0e-999",
        ] {
            assert!(parse_decimal_fast(text.as_bytes()).is_some(), "{text}");
            agrees(text).unwrap();
        }
        for text in [
            "",
            "-",
            "+",
            ".",
            "e5",
            "1e",
            "1e+",
            "1ee5",
            "1.2.3",
            "inf",
            "NaN",
            "--1",
            "1 ",
            "9007199254740993",
            "1e23",
            "1e-23",
            "12345678901234567890",
            "1e00001",
            "0x10",
            "1_0",
        ] {
            agrees(text).unwrap();
        }
        assert!(parse_decimal_fast(b"-0").unwrap().is_sign_negative());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn scan_line_finds_the_first_newline_and_ascii(
            bytes in prop::collection::vec(prop_oneof![Just(b'\n'), Just(0x80u8), Just(0xffu8), 0u8..0x80], 0..40)
        ) {
            let end = bytes.iter().position(|&b| b == b'\n');
            let ascii = bytes[..end.unwrap_or(bytes.len())].is_ascii();
            prop_assert_eq!(scan_line(&bytes), (end, ascii));
        }

        #[test]
        fn byte_tokens_match_split_ascii_whitespace(text in "[ \t\x0ca-z\r]{0,30}") {
            let ours: Vec<&[u8]> = ByteTokens::new(text.as_bytes()).map(|(_, t)| t).collect();
            let std: Vec<&[u8]> = text.split_ascii_whitespace().map(str::as_bytes).collect();
            prop_assert_eq!(ours, std);
        }

        #[test]
        fn decimal_strings_agree_with_std(text in "[+-]?[0-9]{0,21}(\\.[0-9]{0,21})?([eE][+-]?[0-9]{1,5})?") {
            agrees(&text)?;
        }

        #[test]
        fn formatted_doubles_agree_with_std(bits in any::<u64>(), precision in 0usize..20) {
            let value = f64::from_bits(bits);
            for text in [
                format!("{value}"),
                format!("{value:e}"),
                format!("{value:.precision$}"),
                format!("{value:.precision$e}"),
            ] {
                agrees(&text)?;
            }
        }

        #[test]
        fn any_short_text_agrees_with_std(text in "[-+0-9.eE]{0,12}") {
            agrees(&text)?;
        }
    }
}
