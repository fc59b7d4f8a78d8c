//! Malformed BVH made by mutating a real CMU conversion (07_01): each fails with the right error
//! kind at the right line and column, names its file when read from disk, and never panics.

mod common;

use gaitkeeper::mocap::bvh::parse_bvh;
use gaitkeeper::mocap::{MocapError, ParseError, ReadOptions, maybe_decompress, read_bvh_file};
use std::io::Read;

fn real_text() -> String {
    let file = std::fs::File::open(common::bvh_path("07", "01")).unwrap();
    let mut text = String::new();
    maybe_decompress(std::io::BufReader::new(file))
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    text
}

/// The file as lines of bytes, to edit.
struct Doc {
    lines: Vec<Vec<u8>>,
}

impl Doc {
    fn new() -> Doc {
        Doc {
            lines: real_text().lines().map(|l| l.as_bytes().to_vec()).collect(),
        }
    }

    /// The 1-based number of the first line containing `needle`.
    fn line_of(&self, needle: &str) -> usize {
        1 + self
            .lines
            .iter()
            .position(|l| String::from_utf8_lossy(l).contains(needle))
            .unwrap_or_else(|| panic!("no line with {needle}"))
    }

    fn text(&self, number: usize) -> String {
        String::from_utf8_lossy(&self.lines[number - 1]).into_owned()
    }

    fn set(mut self, number: usize, text: &str) -> Doc {
        self.lines[number - 1] = text.as_bytes().to_vec();
        self
    }

    fn replace(self, number: usize, from: &str, to: &str) -> Doc {
        let line = self.text(number);
        assert!(line.contains(from), "line {number} has no {from}");
        let text = line.replacen(from, to, 1);
        self.set(number, &text)
    }

    fn remove(mut self, number: usize) -> Doc {
        self.lines.remove(number - 1);
        self
    }

    fn insert(mut self, number: usize, text: &str) -> Doc {
        self.lines.insert(number - 1, text.as_bytes().to_vec());
        self
    }

    fn truncate(mut self, lines: usize) -> Doc {
        self.lines.truncate(lines);
        self
    }

    fn bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for line in &self.lines {
            out.extend_from_slice(line);
            out.push(b'\n');
        }
        out
    }
}

/// The column (1-based) of the `n`-th (0-based) whitespace-separated token of `line`.
fn token_column(line: &str, n: usize) -> usize {
    let base = line.as_ptr() as usize;
    line.split_ascii_whitespace()
        .nth(n)
        .map(|t| t.as_ptr() as usize - base + 1)
        .unwrap()
}

fn fail(doc: &Doc, options: &ReadOptions) -> ParseError {
    match parse_bvh(doc.bytes().as_slice(), options) {
        Ok(_) => panic!("accepted a malformed file"),
        Err(error) => error,
    }
}

#[track_caller]
fn check(doc: Doc, options: ReadOptions, code: &str, line: usize, column: Option<usize>) {
    let error = fail(&doc, &options);
    assert_eq!(error.kind.code(), code, "{error}");
    assert_eq!((error.line, error.column), (line, column), "{error}");
}

fn strict() -> ReadOptions {
    ReadOptions::default()
}

#[test]
fn the_real_file_parses() {
    let bvh = parse_bvh(Doc::new().bytes().as_slice(), &strict()).unwrap();
    assert_eq!(bvh.frames, 317);
    assert_eq!(bvh.joints.len(), 31);
}

#[test]
fn header_errors() {
    check(
        Doc::new().set(1, "HIERARCH"),
        strict(),
        "unexpected",
        1,
        Some(1),
    );
    check(
        Doc::new().set(2, "JOINT Hips"),
        strict(),
        "unexpected",
        2,
        Some(1),
    );
    check(
        Doc::new().set(2, "ROOT {"),
        strict(),
        "unexpected",
        2,
        Some(6),
    );
    check(Doc::new().set(3, "\t("), strict(), "unexpected", 3, Some(2));
    check(Doc::new().remove(4), strict(), "unexpected", 4, Some(2));
    check(
        Doc::new().set(4, "\tOFFSET 0.00000 abc 0.00000"),
        strict(),
        "expected-number",
        4,
        Some(17),
    );
    check(
        Doc::new().set(4, "\tOFFSET nan 0 0"),
        strict(),
        "non-finite",
        4,
        Some(9),
    );
    check(Doc::new().truncate(20), strict(), "unexpected", 20, None);
}

#[test]
fn channel_errors() {
    let wrong = |from: &str, to: &str| Doc::new().replace(5, from, to);
    check(
        wrong("Yposition", "Wposition"),
        strict(),
        "unknown-channel",
        5,
        Some(23),
    );
    check(
        wrong("CHANNELS 6", "CHANNELS 7"),
        strict(),
        "unexpected",
        5,
        Some(11),
    );
    check(
        wrong("CHANNELS 6", "CHANNELS six"),
        strict(),
        "unexpected",
        5,
        Some(11),
    );
    check(
        Doc::new().set(5, "\tCHANNELS 3 Zrotation Yrotation Xrotation"),
        strict(),
        "bad-channels",
        5,
        Some(2),
    );
    check(
        wrong("Yposition", "Xposition"),
        strict(),
        "bad-channels",
        5,
        Some(2),
    );
    check(
        Doc::new().replace(9, "Zrotation", "Xposition"),
        strict(),
        "bad-channels",
        9,
        Some(3),
    );
    // The CHANNELS line of the joint past the limit: 6 + 3 * 14 = 48 fit in 50, the 16th joint does not.
    let doc = Doc::new();
    let line = 1 + doc
        .lines
        .iter()
        .enumerate()
        .filter(|(_, l)| String::from_utf8_lossy(l).contains("CHANNELS"))
        .nth(15)
        .unwrap()
        .0;
    let column = token_column(&doc.text(line), 0);
    check(
        doc,
        strict().max_channels(50),
        "too-many-channels",
        line,
        Some(column),
    );
}

#[test]
fn hierarchy_errors() {
    let doc = Doc::new();
    let right_hip = doc.line_of("JOINT RHipJoint");
    check(
        doc.replace(right_hip, "RHipJoint", "LHipJoint"),
        strict(),
        "duplicate-bone",
        right_hip,
        Some(8),
    );
    // A joint may not take the name of the root segment the rig gets (found by the fuzzer).
    let doc = Doc::new();
    let toe = doc.line_of("JOINT LeftToeBase");
    let column = 1 + doc.text(toe).find("LeftToeBase").expect("joint name");
    check(
        doc.replace(toe, "LeftToeBase", "Root"),
        strict(),
        "duplicate-bone",
        toe,
        Some(column),
    );
    let doc = Doc::new();
    let end_site = doc.line_of("End Site");
    check(
        doc.replace(end_site, "End Site", "Ending Site"),
        strict(),
        "unexpected",
        end_site,
        Some(7),
    );
    // A second End Site for the same joint, after the first one's closing brace.
    let doc = Doc::new();
    let end_site = doc.line_of("End Site");
    let doc = doc
        .insert(end_site + 4, "\t\t\t\t\t\t}")
        .insert(end_site + 4, "\t\t\t\t\t\t\tOFFSET 0 0 1")
        .insert(end_site + 4, "\t\t\t\t\t\t{")
        .insert(end_site + 4, "\t\t\t\t\t\tEnd Site");
    check(doc, strict(), "duplicate-keyword", end_site + 4, Some(7));
    // A brace short: MOTION arrives where a joint's body goes on.
    let doc = Doc::new();
    let motion = doc.line_of("MOTION");
    check(
        doc.remove(motion - 1),
        strict(),
        "unexpected",
        motion - 1,
        Some(1),
    );
    // The eleventh joint when ten are allowed.
    let doc = Doc::new();
    let line = 1 + doc
        .lines
        .iter()
        .enumerate()
        .filter(|(_, l)| String::from_utf8_lossy(l).contains("JOINT"))
        .nth(9)
        .unwrap()
        .0;
    let column = token_column(&doc.text(line), 0);
    check(
        doc,
        strict().max_joints(10),
        "too-many-joints",
        line,
        Some(column),
    );
    // Not UTF-8 in a joint name.
    let mut doc = Doc::new();
    doc.lines[5][7] = 0xFF;
    check(doc, strict(), "invalid-utf8", 6, Some(8));
}

#[test]
fn motion_header_errors() {
    let doc = Doc::new();
    let motion = doc.line_of("MOTION");
    let (frames, time) = (motion + 1, motion + 2);
    check(
        Doc::new().set(motion, "MOTIONS"),
        strict(),
        "unexpected",
        motion,
        Some(1),
    );
    check(
        Doc::new().set(frames, "Frames: 3.5"),
        strict(),
        "unexpected",
        frames,
        Some(9),
    );
    check(
        Doc::new().set(frames, "Frames: 0"),
        strict(),
        "no-frames",
        frames,
        Some(9),
    );
    check(
        Doc::new(),
        strict().max_frames(100),
        "too-many-frames",
        frames,
        Some(9),
    );
    check(
        Doc::new().set(time, "Frame Time: 0"),
        strict(),
        "unexpected",
        time,
        Some(13),
    );
    check(
        Doc::new().set(time, "Frame Time: .0083333 x"),
        strict(),
        "unexpected",
        time,
        Some(22),
    );
    check(
        Doc::new().set(time, "Frame Rate: 120"),
        strict(),
        "unexpected",
        time,
        Some(7),
    );
}

#[test]
fn frame_errors() {
    let doc = Doc::new();
    let first = doc.line_of("MOTION") + 3;
    let last = doc.lines.len();
    let frames = first - 2;

    let line = doc.text(first + 2);
    let bad: Vec<&str> = line.split_ascii_whitespace().collect();
    let mutated = line.replacen(bad[2], "1.2.3", 1);
    check(
        Doc::new().set(first + 2, &mutated),
        strict(),
        "expected-number",
        first + 2,
        Some(token_column(&line, 2)),
    );
    let short = line.trim_end().rsplit_once(' ').unwrap().0.to_string();
    check(
        Doc::new().set(first + 2, &short),
        strict(),
        "wrong-count",
        first + 2,
        Some(short.len() + 1),
    );
    let long = format!("{} 0", line.trim_end());
    check(
        Doc::new().set(first + 2, &long),
        strict(),
        "wrong-count",
        first + 2,
        Some(line.trim_end().len() + 2),
    );
    check(
        Doc::new().set(frames, "Frames: 318"),
        strict(),
        "wrong-count",
        last,
        None,
    );
    check(
        Doc::new().set(frames, "Frames: 316"),
        strict(),
        "unexpected",
        last,
        Some(1),
    );
    let mut doc = Doc::new();
    doc.lines[first + 1][4] = 0xFF;
    check(doc, strict(), "invalid-utf8", first + 2, Some(5));
    check(
        Doc::new().set(first + 3, &line.replacen(bad[0], "inf", 1)),
        strict(),
        "non-finite",
        first + 3,
        Some(1),
    );
}

#[test]
fn limit_errors() {
    let doc = Doc::new();
    let first = doc.line_of("MOTION") + 3;
    // The T-pose line is short; the first captured frame is the first line over 500 bytes.
    assert!(doc.text(first).len() < 500 && doc.text(first + 1).len() > 500);
    check(
        Doc::new(),
        strict().max_line_bytes(500),
        "line-too-long",
        first + 1,
        None,
    );
    // The line on which the input passes 1000 bytes.
    let mut total = 0;
    let crossing = 1 + doc
        .lines
        .iter()
        .position(|l| {
            total += l.len() + 1;
            total > 1000
        })
        .unwrap();
    check(
        doc,
        strict().max_input_bytes(1000),
        "input-too-large",
        crossing,
        None,
    );
}

#[test]
fn errors_from_disk_name_the_file() {
    let dir = std::env::temp_dir().join(format!("gaitkeeper-bvh-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.bvh");
    std::fs::write(&path, Doc::new().set(1, "HIERARCH").bytes()).unwrap();
    match read_bvh_file(&path, &strict()) {
        Err(MocapError::Parse(error)) => {
            let text = error.to_string();
            assert!(
                text.starts_with(&format!("{}: line 1, column 1:", path.display())),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_truncated_last_frame_is_dropped_only_when_lenient() {
    let doc = Doc::new();
    let last = doc.lines.len();
    let line = doc.text(last);
    let cut = &line[..line.len() / 2];
    let doc = doc.set(last, cut.trim_end());
    let error = fail(&doc, &strict());
    assert_eq!((error.kind.code(), error.line), ("wrong-count", last));
    let bvh = parse_bvh(
        doc.bytes().as_slice(),
        &strict().drop_incomplete_last_frame(true),
    )
    .unwrap();
    assert_eq!(bvh.frames, 316);
    assert_eq!(bvh.warnings.len(), 2, "{:?}", bvh.warnings);
    assert_eq!(bvh.warnings[0].line, last);
}

#[test]
fn odd_but_valid_layouts_parse() {
    // Braces on the name's line, CRLF line ends, blank lines and lower-case keywords.
    let text = String::from_utf8(Doc::new().bytes()).unwrap();
    let odd = text
        .replace("ROOT Hips\n{", "root Hips {")
        .replace('\n', "\r\n")
        .replace("MOTION", "\r\nmotion\r\n");
    let bvh = parse_bvh(odd.as_bytes(), &strict()).unwrap();
    assert_eq!(bvh.frames, 317);
}
