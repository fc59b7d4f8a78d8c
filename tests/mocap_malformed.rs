//! Malformed ASF and AMC inputs made by mutating the real CMU files: each one fails with the right
//! error kind at the right line and column, names its file when read from disk, and never panics;
//! plus the lenient reading of a truncated last frame and odd-but-valid inputs that must parse.

mod common;

use flate2::Compression;
use flate2::write::GzEncoder;
use gaitkeeper::mocap::{
    AngleUnit, MocapError, ParseError, ReadOptions, Skeleton, maybe_decompress, parse_amc,
    parse_asf, parse_asf_str, read_amc_file, read_asf_file,
};
use std::io::{Read, Write};
use std::path::PathBuf;

// ---------------------------------------------------------------------------------------------
// The real files, as editable lines.

fn real_asf_text() -> String {
    std::fs::read_to_string(common::asf_path("07")).expect("07.asf")
}

fn real_amc_text(subject: &str, trial: &str) -> String {
    let file = std::fs::File::open(common::amc_path(subject, trial)).expect("amc.gz");
    let mut text = String::new();
    maybe_decompress(std::io::BufReader::new(file))
        .expect("gzip")
        .read_to_string(&mut text)
        .expect("amc text");
    text
}

fn skeleton_07() -> Skeleton {
    parse_asf_str(&real_asf_text()).expect("07.asf parses")
}

/// A text file as lines (without their line ends), to mutate and turn back into bytes.
#[derive(Clone)]
struct Doc {
    lines: Vec<Vec<u8>>,
    eol: &'static str,
}

impl Doc {
    fn new(text: &str) -> Doc {
        let text = text.strip_suffix('\n').unwrap_or(text);
        let lines = text
            .split('\n')
            .map(|line| line.strip_suffix('\r').unwrap_or(line).as_bytes().to_vec())
            .collect();
        Doc { lines, eol: "\n" }
    }

    fn asf() -> Doc {
        Doc::new(&real_asf_text())
    }

    fn amc() -> Doc {
        Doc::new(&real_amc_text("07", "01"))
    }

    fn crlf(mut self) -> Doc {
        self.eol = "\r\n";
        self
    }

    fn len(&self) -> usize {
        self.lines.len()
    }

    /// The text of line `number` (1-based).
    fn text(&self, number: usize) -> String {
        String::from_utf8_lossy(&self.lines[number - 1]).into_owned()
    }

    /// The first line at or after `from` whose trimmed text satisfies `wanted`.
    fn find_from(&self, from: usize, wanted: impl Fn(&str) -> bool) -> usize {
        (from..=self.len())
            .find(|&number| wanted(self.text(number).trim()))
            .unwrap_or_else(|| panic!("no such line after {from}"))
    }

    /// The first line whose trimmed text is exactly `trimmed`.
    fn find(&self, trimmed: &str) -> usize {
        self.find_from(1, |text| text == trimmed)
    }

    /// The line of AMC frame `frame` (its number alone on the line).
    fn frame(&self, frame: u64) -> usize {
        self.find(&frame.to_string())
    }

    /// The line of `bone` inside AMC frame `frame`.
    fn bone(&self, frame: u64, bone: &str) -> usize {
        let prefix = format!("{bone} ");
        self.find_from(self.frame(frame) + 1, |text| text.starts_with(&prefix))
    }

    /// The line of ASF field `field` (e.g. `name lfemur`, `limits`) after line `from`.
    fn field_after(&self, from: usize, field: &str) -> usize {
        self.find_from(from, |text| text.starts_with(field))
    }

    fn set(&mut self, number: usize, line: impl Into<Vec<u8>>) -> &mut Doc {
        self.lines[number - 1] = line.into();
        self
    }

    /// Inserts `line` so that it becomes line `number`.
    fn insert(&mut self, number: usize, line: impl Into<Vec<u8>>) -> &mut Doc {
        self.lines.insert(number - 1, line.into());
        self
    }

    fn remove(&mut self, number: usize) -> &mut Doc {
        self.lines.remove(number - 1);
        self
    }

    /// Keeps lines `1..=number`.
    fn keep_through(&mut self, number: usize) -> &mut Doc {
        self.lines.truncate(number);
        self
    }

    fn bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for line in &self.lines {
            out.extend_from_slice(line);
            out.extend_from_slice(self.eol.as_bytes());
        }
        out
    }

    /// The bytes without the final line end.
    fn bytes_unterminated(&self) -> Vec<u8> {
        let mut out = self.bytes();
        out.truncate(out.len() - self.eol.len());
        out
    }
}

/// The 1-based column of the `index`-th (0-based) whitespace-separated token of `line`.
fn column_of_token(line: &str, index: usize) -> usize {
    let base = line.as_ptr() as usize;
    let token = line.split_ascii_whitespace().nth(index).expect("token");
    token.as_ptr() as usize - base + 1
}

/// Replaces the `index`-th token of `line` by `replacement`, keeping the spacing.
fn replace_token(line: &str, index: usize, replacement: &str) -> String {
    let start = column_of_token(line, index) - 1;
    let token = line.split_ascii_whitespace().nth(index).expect("token");
    format!(
        "{}{replacement}{}",
        &line[..start],
        &line[start + token.len()..]
    )
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut encoder = GzEncoder::new(Vec::new(), Compression::default());
    encoder.write_all(bytes).expect("gzip in memory");
    encoder.finish().expect("gzip in memory")
}

// ---------------------------------------------------------------------------------------------
// Running a case: in memory, then from a temporary file whose name the error must carry.

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Asf,
    Amc,
}

struct Case {
    name: &'static str,
    format: Format,
    input: Vec<u8>,
    options: ReadOptions,
    code: &'static str,
    line: usize,
    column: Option<usize>,
}

fn asf_case(name: &'static str, input: Vec<u8>, code: &'static str, line: usize) -> Case {
    Case {
        name,
        format: Format::Asf,
        input,
        options: ReadOptions::default(),
        code,
        line,
        column: None,
    }
}

fn amc_case(name: &'static str, input: Vec<u8>, code: &'static str, line: usize) -> Case {
    Case {
        format: Format::Amc,
        ..asf_case(name, input, code, line)
    }
}

impl Case {
    fn column(mut self, column: usize) -> Case {
        self.column = Some(column);
        self
    }

    fn options(mut self, options: ReadOptions) -> Case {
        self.options = options;
        self
    }

    fn parse_in_memory(&self, skeleton: &Skeleton) -> Result<(), ParseError> {
        let reader = maybe_decompress(self.input.as_slice()).expect("sniffing a slice");
        match self.format {
            Format::Asf => parse_asf(reader, &self.options).map(drop),
            Format::Amc => parse_amc(reader, skeleton, &self.options).map(drop),
        }
    }

    fn parse_file(&self, skeleton: &Skeleton) -> Result<(PathBuf, MocapError), String> {
        let extension = match self.format {
            Format::Asf => "asf",
            Format::Amc => "amc",
        };
        let path = std::env::temp_dir().join(format!(
            "gaitkeeper-malformed-{}-{}.{extension}",
            std::process::id(),
            self.name
        ));
        std::fs::write(&path, &self.input).map_err(|e| e.to_string())?;
        let result = match self.format {
            Format::Asf => read_asf_file(&path, &self.options).map(drop),
            Format::Amc => read_amc_file(&path, skeleton, &self.options).map(drop),
        };
        let _ = std::fs::remove_file(&path);
        match result {
            Ok(()) => Err("the file was accepted".into()),
            Err(error) => Ok((path, error)),
        }
    }

    /// Checks the case; `Err` says what differed.
    fn check(&self, skeleton: &Skeleton) -> Result<(), String> {
        let error = match self.parse_in_memory(skeleton) {
            Ok(()) => return Err("accepted".into()),
            Err(error) => error,
        };
        let got = (error.kind.code(), error.line, error.column);
        let want = (self.code, self.line, self.column);
        if got != want {
            return Err(format!("got {got:?}, want {want:?}: {error}"));
        }
        if error.line > 0 && !error.to_string().contains(&format!("line {}", self.line)) {
            return Err(format!("message does not name the line: {error}"));
        }
        if error.to_string().len() > 300 {
            return Err(format!("message is not short: {error}"));
        }
        let (path, file_error) = self.parse_file(skeleton)?;
        let MocapError::Parse(parse_error) = &file_error else {
            return Err(format!("not a parse error: {file_error}"));
        };
        let shown = file_error.to_string();
        let path_text = path.display().to_string();
        if parse_error.source_name.as_deref() != Some(path_text.as_str())
            || !shown.starts_with(&path_text)
            || parse_error.kind != error.kind
            || parse_error.line != error.line
            || parse_error.column != error.column
        {
            return Err(format!(
                "from a file: {shown} (in memory: {error}), file {path_text}"
            ));
        }
        Ok(())
    }
}

fn run_cases(cases: &[Case], skeleton: &Skeleton) {
    let mut failures = Vec::new();
    for case in cases {
        if let Err(why) = case.check(skeleton) {
            failures.push(format!("{}: {why}", case.name));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// The AMC corpus: mutations of 07_01 against the real 07 skeleton.

fn amc_cases() -> Vec<Case> {
    let base = Doc::amc();
    let mut cases = Vec::new();
    let last = 316;

    // The input stops in the middle of the last frame's `lfoot` line (two values, one left).
    let mut doc = base.clone();
    let line = doc.bone(last, "lfoot");
    doc.set(line, "lfoot -14.61").keep_through(line);
    cases.push(
        amc_case(
            "truncated-mid-line",
            doc.bytes_unterminated(),
            "wrong-count",
            line,
        )
        .column(1),
    );

    // The input stops after a whole line of the last frame: the frame lacks bones.
    let mut doc = base.clone();
    doc.keep_through(doc.bone(last, "lfemur"));
    cases.push(amc_case(
        "truncated-after-line",
        doc.bytes(),
        "incomplete-frame",
        base.frame(last),
    ));

    // One bone line deleted in the middle: the frame is incomplete when the next one begins.
    let mut doc = base.clone();
    doc.remove(doc.bone(13, "ltoes"));
    cases.push(amc_case(
        "missing-bone-mid-file",
        doc.bytes(),
        "incomplete-frame",
        base.frame(13),
    ));

    let mut doc = base.clone();
    let line = doc.bone(2, "lhumerus");
    let text = doc.text(line).replacen("lhumerus", "lhumers", 1);
    doc.set(line, text);
    cases.push(amc_case("unknown-bone", doc.bytes(), "unknown-bone", line).column(1));

    let mut doc = base.clone().crlf();
    let line = doc.bone(100, "rfoot");
    let text = format!("  {}", doc.text(line).replacen("rfoot", "rfoot_", 1));
    doc.set(line, text);
    cases.push(
        amc_case(
            "unknown-bone-crlf-indented",
            doc.bytes(),
            "unknown-bone",
            line,
        )
        .column(3),
    );

    let mut doc = base.clone();
    let line = doc.bone(3, "lfemur");
    let text = replace_token(&doc.text(line), 2, "abc");
    let column = column_of_token(&text, 2);
    doc.set(line, text);
    cases.push(amc_case("text-for-number", doc.bytes(), "expected-number", line).column(column));

    // Frame 2 copied after itself: the copy's number repeats.
    let mut doc = base.clone();
    let (start, end) = (doc.frame(2), doc.frame(3));
    let copy: Vec<Vec<u8>> = doc.lines[start - 1..end - 1].to_vec();
    for (offset, line) in copy.into_iter().enumerate() {
        doc.insert(end + offset, line);
    }
    cases.push(amc_case("duplicate-frame", doc.bytes(), "frame-not-contiguous", end).column(1));

    let mut doc = base.clone();
    let line = doc.frame(5);
    doc.set(line, "6");
    cases.push(amc_case("frame-gap", doc.bytes(), "frame-not-contiguous", line).column(1));

    // A frame number spelt as a word: the complete frame before it makes a bone name unlikely.
    let mut doc = base.clone();
    let line = doc.frame(7);
    doc.set(line, "seven");
    cases.push(amc_case("frame-number-as-word", doc.bytes(), "unexpected", line).column(1));

    let mut doc = base.clone();
    let line = doc.frame(1);
    doc.set(line, "18446744073709551615");
    cases.push(
        amc_case(
            "frame-number-overflow",
            doc.bytes(),
            "unexpected",
            doc.frame(2),
        )
        .column(1),
    );

    let mut doc = base.clone();
    let line = doc.frame(20);
    doc.set(line, "20a");
    cases.push(amc_case("frame-number-with-letters", doc.bytes(), "unexpected", line).column(1));

    // `rtibia` replaced by a second `rfemur` line.
    let mut doc = base.clone();
    let line = doc.bone(4, "rtibia");
    let text = doc.text(doc.bone(4, "rfemur"));
    doc.set(line, text);
    cases.push(amc_case("bone-twice-in-frame", doc.bytes(), "bone-repeated", line).column(1));

    let mut doc = base.clone();
    let line = doc.bone(6, "rradius");
    let text = format!("{} 0.5", doc.text(line));
    let column = column_of_token(&text, 2);
    doc.set(line, text);
    cases.push(amc_case("too-many-values", doc.bytes(), "wrong-count", line).column(column));

    let mut doc = base.clone();
    let line = doc.bone(7, "rhumerus");
    let text = doc.text(line);
    let short = &text[..column_of_token(&text, 3) - 2];
    doc.set(line, short);
    cases.push(amc_case("too-few-values", doc.bytes(), "wrong-count", line).column(1));

    for (name, token) in [
        ("nan-value", "NaN"),
        ("inf-value", "-inf"),
        ("overflowing-value", "1e999"),
    ] {
        let mut doc = base.clone();
        let line = doc.bone(8, "root");
        let text = replace_token(&doc.text(line), 4, token);
        let column = column_of_token(&text, 4);
        doc.set(line, text);
        cases.push(amc_case(name, doc.bytes(), "non-finite", line).column(column));
    }

    // Control characters are valid UTF-8 but no bone name.
    let mut doc = base.clone();
    let line = doc.bone(9, "head");
    doc.set(line, b"\x00\x01\x7fgarbage\x02 1 2 3".to_vec());
    cases.push(amc_case("binary-garbage-line", doc.bytes(), "unknown-bone", line).column(1));

    let mut doc = base.clone();
    let line = doc.bone(10, "lradius");
    doc.set(line, b"lradius 4.2\xff\xfe".to_vec());
    cases.push(amc_case("invalid-utf8", doc.bytes(), "invalid-utf8", line).column(12));

    // Random bytes replacing a block of 200 lines in the middle of the file.
    let mut doc = base.clone();
    let line = doc.frame(50);
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let garbage: Vec<u8> = (0..4000)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 24) as u8 | 0x80
        })
        .collect();
    let mut garbage = garbage;
    garbage[0] = 0xff;
    doc.lines.splice(line - 1..line + 199, [garbage]);
    cases.push(amc_case("random-binary-block", doc.bytes(), "invalid-utf8", line).column(1));

    let mut doc = base.clone();
    let line = doc.bone(11, "lwrist");
    let mut long = b"lwrist ".to_vec();
    long.resize(10 * 1024 * 1024, b'7');
    doc.set(line, long);
    cases.push(amc_case(
        "ten-megabyte-line",
        doc.bytes(),
        "line-too-long",
        line,
    ));

    let mut doc = base.clone();
    doc.insert(4, ":FRAMERATE 120");
    cases.push(amc_case("unknown-keyword", doc.bytes(), "unknown-keyword", 4).column(1));

    let mut doc = base.clone();
    doc.insert(4, ":degrees");
    cases.push(amc_case("duplicate-keyword", doc.bytes(), "duplicate-keyword", 4).column(1));

    let mut doc = base.clone();
    let line = doc.frame(2);
    doc.insert(line, ":RADIANS");
    cases.push(amc_case("keyword-after-frames", doc.bytes(), "unexpected", line).column(1));

    // The first frame number deleted: the root line has no frame.
    let mut doc = base.clone();
    doc.remove(doc.frame(1));
    cases.push(amc_case("bone-before-first-frame", doc.bytes(), "unexpected", 4).column(1));

    let mut doc = base.clone();
    let line = doc.bone(12, "lfemur");
    doc.insert(line, "lhipjoint 0 0");
    cases.push(amc_case("bone-without-dofs", doc.bytes(), "bone-without-dofs", line).column(1));

    cases.push(amc_case("empty-file", Vec::new(), "no-frames", 0));

    let mut doc = base.clone();
    doc.keep_through(3);
    cases.push(amc_case("header-only", doc.bytes(), "no-frames", 3));

    let mut doc = base.clone();
    doc.lines = vec![b"# only".to_vec(), Vec::new(), b"   ".to_vec()];
    cases.push(amc_case(
        "comments-and-blanks-only",
        doc.bytes(),
        "no-frames",
        3,
    ));

    let options = ReadOptions::default().max_frames(10);
    cases.push(
        amc_case(
            "too-many-frames",
            base.bytes(),
            "too-many-frames",
            base.frame(11),
        )
        .column(1)
        .options(options),
    );

    // A header of 2000 comment lines against a 4 KiB comment limit.
    let mut doc = base.clone();
    for _ in 0..2000 {
        doc.insert(1, "# padding");
    }
    let per_line = " padding".len() + std::mem::size_of::<String>();
    let line = 4096 / per_line + 1;
    cases.push(
        amc_case("too-many-comments", doc.bytes(), "comments-too-large", line)
            .options(ReadOptions::default().max_comment_bytes(4096)),
    );

    // Gzip in its many broken forms.
    let mut junk = vec![0x1f, 0x8b];
    junk.extend(b"this is not deflate data at all, just text after the magic bytes");
    cases.push(amc_case("gzip-garbage", junk, "io", 1));

    // The gzip trailer (CRC and size) cut off: all text decodes, then the stream ends early.
    let mut cut = gzip(&base.bytes());
    cut.truncate(cut.len() - 8);
    cases.push(amc_case(
        "gzip-truncated-trailer",
        cut,
        "io",
        base.len() + 1,
    ));

    // A gzip bomb: 16 MiB of blank lines in about 16 KiB, against a 1 MiB input limit.
    let mut bomb_text = b":FULLY-SPECIFIED\n:DEGREES\n".to_vec();
    let header = bomb_text.len();
    let blank = [&[b' '; 1000][..], b"\n"].concat();
    while bomb_text.len() < 16 * 1024 * 1024 {
        bomb_text.extend_from_slice(&blank);
    }
    let limit = 1024 * 1024;
    let line = 2 + (limit - header) / blank.len() + 1;
    cases.push(
        amc_case("gzip-bomb", gzip(&bomb_text), "input-too-large", line)
            .options(ReadOptions::default().max_input_bytes(limit as u64)),
    );

    // A bomb of empty comment lines under the default limits: refused after 1 MiB of comments,
    // counting 24 bytes of bookkeeping per line, long before the 256 MiB input limit.
    let comment_bomb = b"#\n".repeat(4 * 1024 * 1024);
    let per_line = std::mem::size_of::<String>();
    cases.push(amc_case(
        "gzip-comment-bomb",
        gzip(&comment_bomb),
        "comments-too-large",
        1024 * 1024 / per_line + 1,
    ));

    // A huge number that overflows to infinity is reported with a short excerpt.
    let mut doc = base.clone();
    let line = doc.bone(14, "lradius");
    let huge = format!("lradius 1{}", "0".repeat(5000));
    doc.set(line, huge);
    cases.push(amc_case("huge-number", doc.bytes(), "non-finite", line).column(9));

    cases
}

#[test]
fn malformed_amc_inputs_fail_at_the_right_line() {
    run_cases(&amc_cases(), &skeleton_07());
}

#[test]
fn truncated_gzip_mid_stream_is_an_io_error_inside_the_file() {
    let base = Doc::amc();
    let compressed = gzip(&base.bytes());
    let skeleton = skeleton_07();
    for keep in [
        10,
        compressed.len() / 3,
        compressed.len() / 2,
        compressed.len() - 20,
    ] {
        let reader = maybe_decompress(&compressed[..keep]).unwrap();
        let error = parse_amc(reader, &skeleton, &ReadOptions::default()).unwrap_err();
        assert_eq!(error.kind.code(), "io", "{error}");
        assert!(error.line >= 1 && error.line <= base.len(), "{error}");
    }
}

// ---------------------------------------------------------------------------------------------
// The ASF corpus: mutations of 07.asf.

fn asf_cases() -> Vec<Case> {
    let base = Doc::asf();
    let mut cases = Vec::new();
    let lfemur = base.find("name lfemur");
    let hierarchy = base.find(":hierarchy");

    // `:root` and its four lines removed.
    let mut doc = base.clone();
    let root = doc.find(":root");
    doc.lines.drain(root - 1..doc.find(":bonedata") - 1);
    cases.push(asf_case(
        "missing-root",
        doc.bytes(),
        "missing-section",
        doc.len(),
    ));

    // Only the `:root` line removed: its lines now belong to `:documentation`.
    let mut doc = base.clone();
    doc.remove(doc.find(":root"));
    cases.push(asf_case(
        "missing-root-keyword",
        doc.bytes(),
        "missing-section",
        doc.len(),
    ));

    let mut doc = base.clone();
    doc.keep_through(hierarchy - 1);
    cases.push(asf_case(
        "missing-hierarchy",
        doc.bytes(),
        "missing-section",
        doc.len(),
    ));

    let mut doc = base.clone();
    let line = doc.find("lfemur ltibia");
    let text = doc.text(line).replacen("ltibia", "ltibya", 1);
    let column = column_of_token(&text, 1);
    doc.set(line, text);
    cases.push(
        asf_case(
            "unknown-bone-in-hierarchy",
            doc.bytes(),
            "unknown-bone",
            line,
        )
        .column(column),
    );

    let mut doc = base.clone();
    let line = doc.find("name rfemur");
    let text = doc.text(line).replacen("rfemur", "lfemur", 1);
    let column = column_of_token(&text, 1);
    doc.set(line, text);
    cases.push(asf_case("duplicate-bone", doc.bytes(), "duplicate-bone", line).column(column));

    let mut doc = base.clone();
    let line = doc.find("name upperback");
    let text = doc.text(line).replacen("upperback", "root", 1);
    let column = column_of_token(&text, 1);
    doc.set(line, text);
    cases.push(asf_case("bone-named-root", doc.bytes(), "duplicate-bone", line).column(column));

    // lfemur keeps three dofs but loses its second limit line.
    let mut doc = base.clone();
    let limits = doc.field_after(lfemur, "limits");
    doc.remove(limits + 1);
    cases.push(asf_case(
        "dof-limit-mismatch",
        doc.bytes(),
        "limits-mismatch",
        limits,
    ));

    let mut doc = base.clone();
    let line = doc.field_after(lfemur, "dof");
    let text = replace_token(&doc.text(line), 2, "rw");
    let column = column_of_token(&text, 2);
    doc.set(line, text);
    cases.push(asf_case("unknown-dof", doc.bytes(), "unknown-dof", line).column(column));

    let mut doc = base.clone();
    let line = doc.field_after(lfemur, "dof");
    let text = format!("{} rx", doc.text(line));
    let column = column_of_token(&text, 4);
    doc.set(line, text);
    cases.push(asf_case("dof-twice", doc.bytes(), "unexpected", line).column(column));

    let mut doc = base.clone();
    let line = doc.field_after(lfemur, "axis");
    let text = replace_token(&doc.text(line), 4, "XYW");
    let column = column_of_token(&text, 4);
    doc.set(line, text);
    cases.push(
        asf_case(
            "unknown-axis-order",
            doc.bytes(),
            "unknown-axis-order",
            line,
        )
        .column(column),
    );

    let mut doc = base.clone();
    let line = doc.field_after(1, "axis XYZ");
    doc.set(line, "   axis XXZ");
    cases.push(
        asf_case(
            "repeated-root-axis",
            doc.bytes(),
            "unknown-axis-order",
            line,
        )
        .column(9),
    );

    let mut doc = base.clone();
    let line = doc.field_after(1, "order");
    let text = doc.text(line).replacen("RZ", "RY", 1);
    let column = column_of_token(&text, 0);
    doc.set(line, text);
    cases.push(asf_case("bad-root-order", doc.bytes(), "bad-root-order", line).column(column));

    let mut doc = base.clone();
    let line = doc.field_after(1, "order");
    let text = doc.text(line).replacen("RZ", "QZ", 1);
    let column = column_of_token(&text, 6);
    doc.set(line, text);
    cases.push(
        asf_case("root-order-unknown-token", doc.bytes(), "unknown-dof", line).column(column),
    );

    // lhipjoint -> lfemur becomes ltoes -> lfemur: lfemur, ltibia, lfoot, ltoes form a cycle.
    let mut doc = base.clone();
    let line = doc.find("lhipjoint lfemur");
    doc.set(line, "    ltoes lfemur");
    cases.push(asf_case("hierarchy-cycle", doc.bytes(), "not-a-tree", line));

    let mut doc = base.clone();
    let line = doc.find("rfemur rtibia");
    let text = format!("{} ltibia", doc.text(line));
    let column = column_of_token(&text, 2);
    doc.set(line, text);
    cases.push(asf_case("bone-with-two-parents", doc.bytes(), "not-a-tree", line).column(column));

    let mut doc = base.clone();
    doc.remove(doc.find("lfoot ltoes"));
    cases.push(asf_case(
        "bone-not-in-hierarchy",
        doc.bytes(),
        "not-a-tree",
        hierarchy,
    ));

    let mut doc = base.clone();
    let line = doc.find("lowerback upperback");
    let text = format!("{} root", doc.text(line));
    let column = column_of_token(&text, 2);
    doc.set(line, text);
    cases.push(asf_case("root-as-child", doc.bytes(), "not-a-tree", line).column(column));

    // lfemur's `end` removed: the next `begin` comes inside its block.
    let mut doc = base.clone();
    let end = doc.find_from(lfemur, |text| text == "end");
    doc.remove(end);
    cases.push(asf_case("unclosed-begin", doc.bytes(), "unexpected", end).column(3));

    // The last bone's `end` removed: `:hierarchy` comes inside its block.
    let mut doc = base.clone();
    doc.remove(hierarchy - 1);
    cases.push(
        asf_case(
            "unclosed-last-begin",
            doc.bytes(),
            "unexpected",
            hierarchy - 1,
        )
        .column(1),
    );

    let mut doc = base.clone();
    doc.remove(doc.len());
    cases.push(asf_case(
        "unclosed-hierarchy",
        doc.bytes(),
        "unexpected",
        doc.len(),
    ));

    let mut doc = base.clone();
    let line = doc.field_after(lfemur, "length");
    let text = replace_token(&doc.text(line), 1, "six");
    let column = column_of_token(&text, 1);
    doc.set(line, text);
    cases.push(asf_case("text-for-number", doc.bytes(), "expected-number", line).column(column));

    let mut doc = base.clone();
    let line = doc.field_after(lfemur, "direction");
    let text = replace_token(&doc.text(line), 1, "nan");
    let column = column_of_token(&text, 1);
    doc.set(line, text);
    cases.push(asf_case("nan-direction", doc.bytes(), "non-finite", line).column(column));

    let mut doc = base.clone();
    let line = doc.field_after(lfemur, "direction");
    doc.set(line, "     direction 0.34202 -0.939693");
    cases.push(asf_case("direction-two-values", doc.bytes(), "wrong-count", line).column(6));

    let mut doc = base.clone();
    doc.insert(hierarchy, ":framerate 120");
    cases.push(
        asf_case(
            "unknown-section-keyword",
            doc.bytes(),
            "unknown-keyword",
            hierarchy,
        )
        .column(1),
    );

    let mut doc = base.clone();
    doc.insert(lfemur + 1, "     colour red");
    cases.push(
        asf_case(
            "unknown-bone-keyword",
            doc.bytes(),
            "unknown-keyword",
            lfemur + 1,
        )
        .column(6),
    );

    let mut doc = base.clone();
    let bonedata = doc.find(":bonedata");
    doc.insert(bonedata, ":root");
    cases.push(
        asf_case(
            "duplicate-root-section",
            doc.bytes(),
            "duplicate-keyword",
            bonedata,
        )
        .column(1),
    );

    // The last limit pair of lfemur loses its `)`; the block's `end` finds it open.
    let mut doc = base.clone();
    let limits = doc.field_after(lfemur, "limits");
    let text = doc.text(limits + 2).replacen(')', "", 1);
    doc.set(limits + 2, text);
    cases.push(asf_case(
        "unclosed-limit-pair",
        doc.bytes(),
        "bad-limits",
        limits + 3,
    ));

    let mut doc = base.clone();
    let limits = doc.field_after(lfemur, "limits");
    let text = doc
        .text(limits)
        .replacen("(-160.0 20.0)", "(20.0 -160.0)", 1);
    let column = text.find(')').unwrap() + 1;
    doc.set(limits, text);
    cases.push(asf_case("limit-min-above-max", doc.bytes(), "bad-limits", limits).column(column));

    let mut doc = base.clone();
    let name = doc.find("name ltibia");
    let end = doc.find_from(name, |text| text == "end");
    doc.remove(name);
    cases.push(asf_case("bone-without-name", doc.bytes(), "missing-field", end - 1).column(3));

    let mut doc = base.clone();
    doc.remove(doc.field_after(1, "axis XYZ"));
    cases.push(asf_case(
        "root-without-axis",
        doc.bytes(),
        "missing-field",
        doc.len(),
    ));

    cases.push(asf_case("empty-file", Vec::new(), "missing-section", 0));

    let mut doc = base.clone();
    doc.keep_through(doc.find(":documentation") - 1);
    cases.push(asf_case(
        "header-only",
        doc.bytes(),
        "missing-section",
        doc.len(),
    ));

    let mut doc = base.clone();
    let line = doc.field_after(lfemur, "length");
    doc.set(line, b"\x00\x9f\x92\x96 binary".to_vec());
    cases.push(asf_case("invalid-utf8", doc.bytes(), "invalid-utf8", line).column(2));

    let mut doc = base.clone();
    let line = doc.field_after(lfemur, "length");
    doc.set(line, vec![b'#'; 10 * 1024 * 1024]);
    cases.push(asf_case(
        "ten-megabyte-line",
        doc.bytes(),
        "line-too-long",
        line,
    ));

    cases
}

#[test]
fn malformed_asf_inputs_fail_at_the_right_line() {
    run_cases(&asf_cases(), &skeleton_07());
}

#[test]
fn the_corpus_has_at_least_25_cases_of_each_format() {
    let (amc, asf) = (amc_cases(), asf_cases());
    assert!(
        amc.len() >= 25 && asf.len() >= 25,
        "{} {}",
        amc.len(),
        asf.len()
    );
    let mut names: Vec<String> = amc
        .iter()
        .map(|c| format!("amc {}", c.name))
        .chain(asf.iter().map(|c| format!("asf {}", c.name)))
        .collect();
    let total = names.len();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), total, "case names must be unique");
}

// ---------------------------------------------------------------------------------------------
// Lenient reading of a truncated last frame.

fn lenient() -> ReadOptions {
    ReadOptions::default().drop_incomplete_last_frame(true)
}

#[test]
fn lenient_read_drops_a_last_frame_cut_mid_line_with_one_warning() {
    let skeleton = skeleton_07();
    let base = Doc::amc();
    let strict = parse_amc(base.bytes().as_slice(), &skeleton, &lenient()).unwrap();
    assert_eq!(strict.frames(), 316);
    assert!(strict.warnings.is_empty());

    for cut in ["lfoot -14.61", "lfoot -", "lfoot -14.6195 1e", "lfo"] {
        let mut doc = base.clone();
        let line = doc.bone(316, "lfoot");
        doc.set(line, cut).keep_through(line);
        let motion = parse_amc(doc.bytes_unterminated().as_slice(), &skeleton, &lenient())
            .unwrap_or_else(|e| panic!("{cut}: {e}"));
        assert_eq!(motion.frames(), 315, "{cut}");
        assert_eq!(motion.last_frame(), 315);
        assert_eq!(motion.values(), &strict.values()[..315 * 62]);
        assert_eq!(motion.warnings.len(), 1, "{cut}");
        assert_eq!(motion.warnings[0].line, line, "{cut}");
        assert!(motion.warnings[0].message.contains("316"), "{cut}");
    }
}

#[test]
fn lenient_read_drops_a_last_frame_missing_bones() {
    let skeleton = skeleton_07();
    let mut doc = Doc::amc().crlf();
    let frame_line = doc.frame(316);
    doc.keep_through(doc.bone(316, "lfemur"));
    let motion = parse_amc(doc.bytes().as_slice(), &skeleton, &lenient()).unwrap();
    assert_eq!(motion.frames(), 315);
    assert_eq!(motion.warnings.len(), 1);
    assert_eq!(motion.warnings[0].line, frame_line);
    assert!(motion.warnings[0].message.contains("`ltoes`"));
    // A frame number with nothing after it is an incomplete frame too; the message stays short.
    let mut doc = Doc::amc();
    doc.keep_through(doc.frame(316));
    let motion = parse_amc(doc.bytes().as_slice(), &skeleton, &lenient()).unwrap();
    assert_eq!((motion.frames(), motion.warnings.len()), (315, 1));
    assert!(
        motion.warnings[0].message.ends_with("and 24 more"),
        "{}",
        motion.warnings[0].message
    );
}

#[test]
fn lenient_read_still_rejects_broken_lines_before_the_end() {
    let skeleton = skeleton_07();
    let mut doc = Doc::amc();
    let line = doc.bone(200, "lfoot");
    doc.set(line, "lfoot -14.61");
    let error = parse_amc(doc.bytes().as_slice(), &skeleton, &lenient()).unwrap_err();
    assert_eq!((error.kind.code(), error.line), ("wrong-count", line));
    // Cut in the last frame but followed by more text: not a truncation.
    let mut doc = Doc::amc();
    let line = doc.bone(316, "lfoot");
    doc.set(line, "lfoot -14.61");
    let error = parse_amc(doc.bytes().as_slice(), &skeleton, &lenient()).unwrap_err();
    assert_eq!((error.kind.code(), error.line), ("wrong-count", line));
    // Only one frame, cut: nothing is left to return.
    let mut doc = Doc::amc();
    let line = doc.bone(1, "lfoot");
    doc.set(line, "lfoot -14.61").keep_through(line);
    let error = parse_amc(doc.bytes().as_slice(), &skeleton, &lenient()).unwrap_err();
    assert_eq!((error.kind.code(), error.line), ("wrong-count", line));
}

// ---------------------------------------------------------------------------------------------
// Odd inputs that are valid and must parse.

#[test]
fn amc_header_variants_are_accepted() {
    let skeleton = skeleton_07();
    let base = Doc::amc();
    let reference = parse_amc(base.bytes().as_slice(), &skeleton, &ReadOptions::default()).unwrap();

    let mut doc = base.clone();
    doc.set(2, ":degrees").set(3, ":Fully-Specified");
    let motion = parse_amc(doc.bytes().as_slice(), &skeleton, &ReadOptions::default()).unwrap();
    assert_eq!(motion.values(), reference.values());
    assert!(motion.fully_specified);

    let mut doc = base.clone();
    doc.set(3, ":RADIANS");
    let motion = parse_amc(doc.bytes().as_slice(), &skeleton, &ReadOptions::default()).unwrap();
    assert_eq!(motion.angle_unit, AngleUnit::Radians);

    // No header at all: the skeleton's unit applies.
    let mut doc = base.clone();
    doc.lines.drain(..3);
    let motion = parse_amc(doc.bytes().as_slice(), &skeleton, &ReadOptions::default()).unwrap();
    assert_eq!(motion.angle_unit, AngleUnit::Degrees);
    assert!(!motion.fully_specified);
    assert_eq!(motion.values(), reference.values());

    // Comments and blank lines between frames, tabs and trailing spaces on bone lines.
    let mut doc = base.clone();
    let line = doc.frame(40);
    doc.insert(line, "# a comment between frames")
        .insert(line, "");
    let line = doc.bone(41, "lfemur");
    let text = format!("{}  \t", doc.text(line).replace(' ', "\t"));
    doc.set(line, text);
    let motion = parse_amc(doc.bytes().as_slice(), &skeleton, &ReadOptions::default()).unwrap();
    assert_eq!(motion.values(), reference.values());
}

#[test]
fn a_byte_order_mark_at_the_start_is_ignored() {
    let skeleton = skeleton_07();
    let bom = |text: &[u8]| [&b"\xEF\xBB\xBF"[..], text].concat();
    let asf = parse_asf(
        bom(Doc::asf().bytes().as_slice()).as_slice(),
        &ReadOptions::default(),
    );
    assert_eq!(asf.unwrap(), skeleton);
    let mut doc = Doc::amc();
    doc.lines.drain(..1);
    let motion = parse_amc(
        bom(&doc.bytes()).as_slice(),
        &skeleton,
        &ReadOptions::default(),
    );
    assert_eq!(motion.unwrap().frames(), 316);
    // Only at the very start: elsewhere it is an unknown bone.
    let line = doc.bone(2, "head");
    let text = format!("\u{feff}{}", doc.text(line));
    doc.set(line, text);
    let error = parse_amc(doc.bytes().as_slice(), &skeleton, &ReadOptions::default()).unwrap_err();
    assert_eq!((error.kind.code(), error.line), ("unknown-bone", line));
}

#[test]
fn amc_frames_may_start_late_and_list_bones_in_any_order() {
    let skeleton = skeleton_07();
    let base = Doc::amc();
    let reference = parse_amc(base.bytes().as_slice(), &skeleton, &ReadOptions::default()).unwrap();
    let mut doc = base.clone();
    // Renumber from 80 and reverse the bone lines of every other frame.
    for frame in 1..=316u64 {
        let line = base.frame(frame);
        let bones = line..line + 29;
        if frame % 2 == 0 {
            doc.lines[bones].reverse();
        }
        doc.set(line, (frame + 79).to_string());
    }
    let motion = parse_amc(doc.bytes().as_slice(), &skeleton, &ReadOptions::default()).unwrap();
    assert_eq!(motion.first_frame, 80);
    assert_eq!(motion.last_frame(), 395);
    assert_eq!(motion.values(), reference.values());
}

#[test]
fn asf_limits_may_span_lines_and_optional_keys_are_kept() {
    let base = Doc::asf();
    let reference = parse_asf_str(&real_asf_text()).unwrap();
    let lfemur = base.find("name lfemur");
    let limits = base.field_after(lfemur, "limits");
    let mut doc = base.clone();
    // All three pairs on one line, then a pair split across two lines.
    doc.set(limits, "    limits (-160.0 20.0) (-70.0 70.0) (-60.0");
    doc.set(limits + 1, "            70.0)");
    doc.remove(limits + 2);
    doc.insert(lfemur + 1, "     bodymass 12.5");
    doc.insert(lfemur + 1, "     COFMASS 0.4");
    let skeleton = parse_asf(doc.bytes().as_slice(), &ReadOptions::default()).unwrap();
    let index = skeleton.bone_index("lfemur").unwrap();
    let bone = &skeleton.bones[index];
    assert_eq!(bone.limits, reference.bones[index].limits);
    assert_eq!(bone.limits[2], (-60.0, 70.0));
    assert_eq!((bone.bodymass, bone.cofmass), (Some(12.5), Some(0.4)));
    assert_eq!(skeleton.topological_order, reference.topological_order);
}

#[test]
fn asf_sections_in_another_order_and_crlf_are_accepted() {
    let base = Doc::asf();
    let reference = parse_asf_str(&real_asf_text()).unwrap();
    // Move `:units` (and its three lines) to the very end.
    let mut doc = base.clone().crlf();
    let units = doc.find(":units");
    let block: Vec<Vec<u8>> = doc.lines.drain(units - 1..units + 3).collect();
    doc.lines.extend(block);
    let skeleton = parse_asf(doc.bytes().as_slice(), &ReadOptions::default()).unwrap();
    assert_eq!(skeleton, reference);
}

#[test]
fn an_asf_with_many_bones_parses_in_linear_time() {
    // 50,000 bones in one chain: quadratic name lookups would make this take many seconds.
    let mut text = String::from(":root\n order TX TY TZ RX RY RZ\n axis XYZ\n:bonedata\n");
    let bones = 50_000;
    for index in 0..bones {
        text.push_str(&format!(
            "begin\nname b{index}\ndirection 0 1 0\nlength 1\ndof rx\nend\n"
        ));
    }
    text.push_str(":hierarchy\nbegin\nroot b0\n");
    for index in 1..bones {
        text.push_str(&format!("b{} b{index}\n", index - 1));
    }
    text.push_str("end\n");
    let started = std::time::Instant::now();
    let skeleton = parse_asf_str(&text).unwrap();
    assert_eq!(skeleton.bones.len(), bones);
    assert_eq!(skeleton.topological_order[bones - 1], bones - 1);
    assert!(started.elapsed().as_secs() < 5, "{:?}", started.elapsed());
}

#[test]
fn a_word_where_a_frame_number_belongs_says_what_was_expected() {
    let skeleton = skeleton_07();
    let mut doc = Doc::amc();
    let line = doc.frame(4);
    doc.set(line, "hundred");
    let error = parse_amc(doc.bytes().as_slice(), &skeleton, &ReadOptions::default()).unwrap_err();
    let text = error.to_string();
    assert_eq!(error.line, line);
    assert!(
        text.contains("expected a frame number or a bone line") && text.contains("`hundred`"),
        "{text}"
    );
    // The position is printed once.
    assert_eq!(text.matches("line ").count(), 1, "{text}");
}
