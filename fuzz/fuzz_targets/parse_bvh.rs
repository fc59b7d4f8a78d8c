//! Fuzzes the BVH reader, strict and lenient: no panics, errors inside the input, and every
//! accepted file becomes a rig and motion that writes as BVH and reads back with as many frames.
#![no_main]

use gaitkeeper::mocap::ReadOptions;
use gaitkeeper::mocap::bvh::{parse_bvh, write_bvh};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let lines = data.split(|&b| b == b'\n').count();
    for lenient in [false, true] {
        let options = ReadOptions::default()
            .max_line_bytes(8192)
            .max_frames(10_000)
            .max_joints(128)
            .drop_incomplete_last_frame(lenient);
        match parse_bvh(data, &options) {
            Ok(bvh) => {
                assert!(bvh.frames >= 1);
                let capture = bvh.to_capture();
                assert!(capture.motion.values().iter().all(|v| v.is_finite()));
                let text = write_bvh(&capture.skeleton, &capture.motion, Vec::new())
                    .expect("writing to memory");
                let again = parse_bvh(text.as_slice(), &ReadOptions::default())
                    .expect("written BVH reads back");
                assert_eq!(again.to_capture().motion.frames(), capture.motion.frames());
            }
            Err(error) => {
                assert!(error.line <= lines, "{error:?}");
                let _ = error.to_string();
            }
        }
    }
});
