//! Properties of the mocap readers: any valid motion the writer emits reads back bit-identical
//! (whatever the values, first frame or bone order per frame), and no mutation of the real ASF and
//! AMC files, nor any byte soup, makes a reader panic or name a line outside its input.

mod common;

use gaitkeeper::mocap::{
    AngleUnit, Motion, MotionLayout, ParseError, ReadOptions, Skeleton, parse_amc, parse_asf,
    parse_asf_str, write_amc,
};
use proptest::prelude::*;
use std::sync::OnceLock;

fn skeleton() -> &'static Skeleton {
    static SKELETON: OnceLock<Skeleton> = OnceLock::new();
    SKELETON.get_or_init(|| common::skeleton("07"))
}

fn real_asf() -> &'static [u8] {
    static ASF: OnceLock<Vec<u8>> = OnceLock::new();
    ASF.get_or_init(|| std::fs::read(common::asf_path("07")).expect("07.asf"))
}

/// The first 20 frames of 07_01 as AMC text (small, so that many mutations run quickly).
fn real_amc_head() -> &'static [u8] {
    static AMC: OnceLock<Vec<u8>> = OnceLock::new();
    AMC.get_or_init(|| {
        let (_, motion) = common::motion("07", "01");
        let text = write_amc(&motion, Vec::new()).expect("write");
        let keep = 3 + 20 * 30;
        let text = String::from_utf8(text).expect("utf8");
        text.lines()
            .take(keep)
            .flat_map(|line| [line, "\n"])
            .collect::<String>()
            .into_bytes()
    })
}

// ---------------------------------------------------------------------------------------------
// (1) Writer then reader is the identity, bit for bit.

/// Finite values of every kind: tiny (subnormal), huge, negative zero, and ordinary angles.
fn value() -> impl Strategy<Value = f64> {
    use proptest::num::f64 as float;
    prop_oneof![
        4 => -360.0..360.0f64,
        2 => float::POSITIVE | float::NEGATIVE | float::NORMAL | float::SUBNORMAL | float::ZERO,
        1 => prop::sample::select(vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            1e-5,
            9.999_999_999_999_999e-6,
            1e16,
            9_999_999_999_999_998.0,
            -1.908_33e-14,
        ]),
    ]
}

/// A comment that survives the reader's trimming of trailing spaces.
fn comment() -> impl Strategy<Value = String> {
    prop_oneof![Just(String::new()), "[!-~][ -~]{0,30}[!-~]"]
}

#[derive(Debug, Clone)]
struct MotionCase {
    first_frame: u64,
    angle_unit: AngleUnit,
    line_order: Vec<usize>,
    values: Vec<f64>,
    comments: Vec<String>,
    shuffle_seed: u64,
    crlf: bool,
}

fn motion_case() -> impl Strategy<Value = MotionCase> {
    let layout = MotionLayout::for_skeleton(skeleton());
    let width = layout.width();
    let segments: Vec<usize> = (0..layout.segments.len()).collect();
    (
        prop_oneof![1u64..200, 0u64..=u64::MAX - 16],
        prop::bool::ANY,
        Just(segments).prop_shuffle(),
        (1usize..6).prop_flat_map(move |frames| prop::collection::vec(value(), frames * width)),
        prop::collection::vec(comment(), 0..3),
        any::<u64>(),
        prop::bool::ANY,
    )
        .prop_map(
            |(first_frame, radians, line_order, values, comments, shuffle_seed, crlf)| MotionCase {
                first_frame,
                angle_unit: if radians {
                    AngleUnit::Radians
                } else {
                    AngleUnit::Degrees
                },
                line_order,
                values,
                comments,
                shuffle_seed,
                crlf,
            },
        )
}

/// Shuffles the bone lines inside every frame after the first, with a small seeded generator.
fn shuffle_bone_lines(text: &str, seed: u64, bones_per_frame: usize) -> String {
    let mut state = seed | 1;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let lines: Vec<&str> = text.lines().collect();
    let first_frame_line = lines
        .iter()
        .position(|line| line.as_bytes()[0].is_ascii_digit())
        .expect("a frame");
    let mut out: Vec<&str> = lines[..first_frame_line + 1 + bones_per_frame].to_vec();
    for frame in lines[first_frame_line + 1 + bones_per_frame..].chunks(1 + bones_per_frame) {
        out.push(frame[0]);
        let mut bones = frame[1..].to_vec();
        for i in (1..bones.len()).rev() {
            bones.swap(i, (next() % (i as u64 + 1)) as usize);
        }
        out.extend(bones);
    }
    out.iter().flat_map(|line| [*line, "\n"]).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn written_motions_read_back_bit_identical(case in motion_case()) {
        let skeleton = skeleton();
        let mut layout = MotionLayout::for_skeleton(skeleton);
        layout.line_order = case.line_order.clone();
        let bones = layout.segments.len();
        let mut motion = Motion::from_values(layout, case.angle_unit, case.first_frame, case.values.clone())
            .expect("a whole number of frames");
        motion.comments = case.comments.clone();
        let text = String::from_utf8(write_amc(&motion, Vec::new()).unwrap()).unwrap();
        let mut text = shuffle_bone_lines(&text, case.shuffle_seed, bones);
        if case.crlf {
            text = text.replace('\n', "\r\n");
        }
        let again = parse_amc(text.as_bytes(), skeleton, &ReadOptions::default())
            .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(again.first_frame, case.first_frame);
        prop_assert_eq!(again.frames(), motion.frames());
        prop_assert_eq!(again.angle_unit, case.angle_unit);
        prop_assert_eq!(&again.comments, &case.comments);
        prop_assert_eq!(&again.layout, &motion.layout);
        prop_assert!(again.fully_specified);
        prop_assert!(again.warnings.is_empty());
        for (index, (a, b)) in again.values().iter().zip(&case.values).enumerate() {
            prop_assert_eq!(a.to_bits(), b.to_bits(), "value {}: {} vs {}", index, a, b);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// (2) Hostile input never panics and errors stay inside the input.

#[derive(Debug, Clone)]
enum Mutation {
    FlipBit { at: usize, bit: u8 },
    SetByte { at: usize, byte: u8 },
    InsertBytes { at: usize, bytes: Vec<u8> },
    DeleteLine { line: usize },
    DuplicateLine { line: usize },
    SwapLines { a: usize, b: usize },
    Truncate { at: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Mutation::FlipBit { at, bit }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Mutation::SetByte { at, byte }),
        (
            any::<usize>(),
            prop_oneof![
                prop::collection::vec(any::<u8>(), 1..8),
                prop::sample::select(vec![
                    b" 1e999".to_vec(),
                    b" nan".to_vec(),
                    b"\n".to_vec(),
                    b"\r".to_vec(),
                    b"(".to_vec(),
                    b")".to_vec(),
                    b"\n:DEGREES\n".to_vec(),
                    b"\n18446744073709551615\n".to_vec(),
                    b"\nend\n".to_vec(),
                    b"\nbegin\n".to_vec(),
                    b" root".to_vec(),
                    "\u{2003}é".as_bytes().to_vec(),
                ]),
            ]
        )
            .prop_map(|(at, bytes)| Mutation::InsertBytes { at, bytes }),
        any::<usize>().prop_map(|line| Mutation::DeleteLine { line }),
        any::<usize>().prop_map(|line| Mutation::DuplicateLine { line }),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines { a, b }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
    ]
}

fn split_lines(bytes: &[u8]) -> Vec<Vec<u8>> {
    bytes.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect()
}

fn join_lines(lines: &[Vec<u8>]) -> Vec<u8> {
    lines.join(&b'\n')
}

fn apply(base: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut bytes = base.to_vec();
    for mutation in mutations {
        let len = bytes.len().max(1);
        match mutation {
            Mutation::FlipBit { at, bit } => {
                if let Some(byte) = bytes.get_mut(at % len) {
                    *byte ^= 1 << bit;
                }
            }
            Mutation::SetByte { at, byte } => {
                if let Some(slot) = bytes.get_mut(at % len) {
                    *slot = *byte;
                }
            }
            Mutation::InsertBytes { at, bytes: new } => {
                let at = at % (bytes.len() + 1);
                bytes.splice(at..at, new.iter().copied());
            }
            Mutation::DeleteLine { line } => {
                let mut lines = split_lines(&bytes);
                let n = lines.len();
                lines.remove(line % n);
                bytes = join_lines(&lines);
            }
            Mutation::DuplicateLine { line } => {
                let mut lines = split_lines(&bytes);
                let index = line % lines.len();
                let copy = lines[index].clone();
                lines.insert(index, copy);
                bytes = join_lines(&lines);
            }
            Mutation::SwapLines { a, b } => {
                let mut lines = split_lines(&bytes);
                let n = lines.len();
                lines.swap(a % n, b % n);
                bytes = join_lines(&lines);
            }
            Mutation::Truncate { at } => bytes.truncate(at % (bytes.len() + 1)),
        }
    }
    bytes
}

/// Number of lines a reader can see in `bytes` (a last line without `\n` counts).
fn line_count(bytes: &[u8]) -> usize {
    let newlines = bytes.iter().filter(|&&b| b == b'\n').count();
    newlines + usize::from(!bytes.is_empty() && !bytes.ends_with(b"\n"))
}

/// An error must name a line of the input; line 0 only for an error about the whole input.
fn check_error(error: &ParseError, input: &[u8]) -> Result<(), TestCaseError> {
    let lines = line_count(input);
    if error.line == 0 {
        prop_assert!(
            matches!(error.kind.code(), "no-frames" | "missing-section"),
            "line 0 for a local error: {error}"
        );
    }
    prop_assert!(
        error.line <= lines,
        "line {} of {lines}: {error}",
        error.line
    );
    if let Some(column) = error.column {
        prop_assert!(column >= 1, "column 0: {error}");
    }
    let _ = error.to_string();
    Ok(())
}

fn check_amc(input: &[u8]) -> Result<(), TestCaseError> {
    for lenient in [false, true] {
        let options = ReadOptions::default().drop_incomplete_last_frame(lenient);
        match parse_amc(input, skeleton(), &options) {
            Ok(motion) => {
                prop_assert!(motion.frames() >= 1);
                prop_assert!(motion.values().iter().all(|v| v.is_finite()));
                prop_assert!(motion.warnings.len() <= usize::from(lenient));
            }
            Err(error) => check_error(&error, input)?,
        }
    }
    Ok(())
}

fn check_asf(input: &[u8]) -> Result<(), TestCaseError> {
    match parse_asf(input, &ReadOptions::default()) {
        Ok(skeleton) => {
            prop_assert_eq!(skeleton.topological_order.len(), skeleton.bones.len());
            for bone in &skeleton.bones {
                prop_assert_eq!(bone.limits.len(), bone.dofs.len());
            }
        }
        Err(error) => check_error(&error, input)?,
    }
    Ok(())
}

/// Lines made of the formats' own words, so that the parsers get past their first checks.
fn token_soup(words: Vec<&'static str>) -> impl Strategy<Value = Vec<u8>> {
    let line = prop::collection::vec(prop::sample::select(words), 0..6).prop_map(|t| t.join(" "));
    prop::collection::vec(line, 0..80).prop_map(|lines| lines.join("\n").into_bytes())
}

fn amc_words() -> Vec<&'static str> {
    let mut words = vec![
        ":FULLY-SPECIFIED",
        ":DEGREES",
        ":RADIANS",
        "#",
        "1",
        "2",
        "3",
        "0",
        "-0",
        "1e999",
        "nan",
        "12.5",
        "root",
        "lfemur",
        "ltibia",
        "lhipjoint",
    ];
    words.extend(["lfoot", "ltoes", "rfemur", "-", "1e", ""]);
    words
}

fn asf_words() -> Vec<&'static str> {
    vec![
        ":root",
        ":bonedata",
        ":hierarchy",
        ":units",
        ":documentation",
        "begin",
        "end",
        "name",
        "a",
        "b",
        "root",
        "direction",
        "length",
        "1",
        "0",
        "axis",
        "XYZ",
        "dof",
        "rx",
        "ry",
        "limits",
        "(-1",
        "1)",
        "(",
        ")",
        "order",
        "TX",
        "TY",
        "TZ",
        "RX",
        "RY",
        "RZ",
        "angle",
        "rad",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn mutated_real_amc_never_panics(mutations in prop::collection::vec(mutation(), 1..6)) {
        check_amc(&apply(real_amc_head(), &mutations))?;
    }

    #[test]
    fn mutated_real_asf_never_panics(mutations in prop::collection::vec(mutation(), 1..6)) {
        check_asf(&apply(real_asf(), &mutations))?;
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        check_amc(&bytes)?;
        check_asf(&bytes)?;
    }

    #[test]
    fn amc_token_soup_never_panics(text in token_soup(amc_words())) {
        check_amc(&text)?;
    }

    #[test]
    fn asf_token_soup_never_panics(text in token_soup(asf_words())) {
        check_asf(&text)?;
    }
}

#[test]
fn the_real_bases_parse() {
    assert!(parse_asf_str(std::str::from_utf8(real_asf()).unwrap()).is_ok());
    let motion = parse_amc(real_amc_head(), skeleton(), &ReadOptions::default()).unwrap();
    assert_eq!(motion.frames(), 20);
}
