//! Fuzzes the ASF reader: no input may panic, and a skeleton it accepts must be a consistent tree.
#![no_main]

use gaitkeeper::mocap::{ReadOptions, parse_asf};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let options = ReadOptions::default().max_line_bytes(4096);
    let lines = data.split(|&b| b == b'\n').count();
    match parse_asf(data, &options) {
        Ok(skeleton) => {
            let mut seen = vec![false; skeleton.bones.len()];
            for &bone in &skeleton.topological_order {
                assert!(!std::mem::replace(&mut seen[bone], true), "bone placed twice");
                if let Some(parent) = skeleton.bones[bone].parent {
                    assert!(seen[parent], "child placed before its parent");
                }
            }
            assert!(seen.iter().all(|&s| s), "bone missing from the order");
            for bone in &skeleton.bones {
                assert_eq!(bone.dofs.len(), bone.limits.len());
            }
            assert_eq!(skeleton.root.order.len(), 6);
        }
        Err(error) => {
            assert!(error.line <= lines, "{error:?}");
            let _ = error.to_string();
        }
    }
});
