//! `gaitkeeper generate` from the command line: a trained model gives a BVH that parses back.

mod common;

use gaitkeeper::mocap::bvh::parse_bvh_str;
use std::process::Command;

#[test]
fn generate_writes_a_bvh_walk() {
    let dir = std::env::temp_dir().join(format!("gaitkeeper-gen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("07.json");
    let walks = [common::amc_path("07", "01"), common::amc_path("07", "02")];
    let train = Command::new(env!("CARGO_BIN_EXE_gaitkeeper"))
        .args(["train", "--restarts", "1", "--max-iter", "20", "--asf"])
        .arg(common::asf_path("07"))
        .args(&walks)
        .arg("--out")
        .arg(&model)
        .output()
        .unwrap();
    assert!(
        train.status.success(),
        "{}",
        String::from_utf8_lossy(&train.stderr)
    );
    let output = Command::new(env!("CARGO_BIN_EXE_gaitkeeper"))
        .arg("generate")
        .arg(&model)
        .arg("--asf")
        .arg(common::asf_path("07"))
        .args(["--cycles", "2", "--seed", "3", "--format", "bvh"])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let bvh = parse_bvh_str(&String::from_utf8(output.stdout).unwrap()).unwrap();
    assert!(bvh.frames > 150, "{} frames", bvh.frames);
    let _ = std::fs::remove_dir_all(&dir);
}
