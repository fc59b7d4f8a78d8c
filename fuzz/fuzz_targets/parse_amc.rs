//! Fuzzes the AMC reader against the real subject 07 skeleton, strict and lenient: no panics,
//! errors inside the input, and every accepted motion written and read back bit-identical.
#![no_main]

use gaitkeeper::mocap::{ReadOptions, Skeleton, parse_amc, parse_asf_str, write_amc};
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

const ASF: &str = include_str!("../../data/cmu/subjects/07/07.asf");

fn skeleton() -> &'static Skeleton {
    static SKELETON: OnceLock<Skeleton> = OnceLock::new();
    SKELETON.get_or_init(|| parse_asf_str(ASF).expect("the real 07 skeleton parses"))
}

fuzz_target!(|data: &[u8]| {
    let skeleton = skeleton();
    let lines = data.split(|&b| b == b'\n').count();
    for lenient in [false, true] {
        let options = ReadOptions::default()
            .max_line_bytes(4096)
            .max_frames(10_000)
            .drop_incomplete_last_frame(lenient);
        match parse_amc(data, skeleton, &options) {
            Ok(motion) => {
                assert!(motion.frames() >= 1);
                assert!(motion.values().iter().all(|v| v.is_finite()));
                assert!(lenient || motion.warnings.is_empty());
                let text = write_amc(&motion, Vec::new()).expect("writing to memory");
                let again = parse_amc(text.as_slice(), skeleton, &ReadOptions::default())
                    .expect("written motion reads back");
                assert_eq!(again.first_frame, motion.first_frame);
                assert_eq!(again.frames(), motion.frames());
                assert_eq!(again.layout, motion.layout);
                assert_eq!(again.comments, motion.comments);
                assert!(
                    again
                        .values()
                        .iter()
                        .zip(motion.values())
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                );
            }
            Err(error) => {
                assert!(error.line <= lines, "{error:?}");
                let _ = error.to_string();
            }
        }
    }
});
