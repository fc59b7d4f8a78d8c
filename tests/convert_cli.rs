//! `gaitkeeper convert` from the command line: every format parses back.

mod common;

use gaitkeeper::mocap::bvh::parse_bvh_str;
use gaitkeeper::mocap::{Kinematics, PositionsDocument, parse_amc_str};
use std::process::Command;

fn convert(to: &str) -> Vec<u8> {
    let output = Command::new(env!("CARGO_BIN_EXE_gaitkeeper"))
        .args(["convert", "--to", to, "--asf"])
        .arg(common::asf_path("07"))
        .arg(common::amc_path("07", "01"))
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    output.stdout
}

#[test]
fn convert_writes_every_format() {
    let (skeleton, motion) = common::motion("07", "01");
    let amc = String::from_utf8(convert("amc")).unwrap();
    let back = parse_amc_str(&amc, &skeleton).unwrap();
    assert_eq!(back.values(), motion.values());

    let bvh = parse_bvh_str(&String::from_utf8(convert("bvh")).unwrap()).unwrap();
    assert_eq!(bvh.frames, motion.frames());

    let json: PositionsDocument = serde_json::from_slice(&convert("json")).unwrap();
    let kinematics = Kinematics::new(&skeleton, &motion.layout);
    assert_eq!(json.fps, 120.0);
    assert_eq!((json.units.as_str(), json.up.as_str()), ("m", "y"));
    assert_eq!(json.joints, kinematics.joint_names());
    assert_eq!(json.parents[0], -1);
    assert_eq!(json.frames.len(), motion.frames());
    let fk = kinematics
        .pose(motion.frame(100), motion.angle_unit)
        .positions;
    for (joint, p) in json.frames[100].iter().enumerate() {
        assert!((fk[joint] - nalgebra::Vector3::from(*p)).norm() < 1e-6);
    }

    let ndjson = String::from_utf8(convert("ndjson")).unwrap();
    let lines: Vec<&str> = ndjson.lines().collect();
    assert_eq!(lines.len(), motion.frames() + 1);
    let header: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(header["frame_count"], motion.frames());
    let frame: Vec<[f64; 3]> = serde_json::from_str(lines[101]).unwrap();
    assert_eq!(frame, json.frames[100]);
}

#[test]
fn a_closed_pipe_ends_convert_quietly() {
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_gaitkeeper"))
        .args(["convert", "--to", "ndjson", "--asf"])
        .arg(common::asf_path("07"))
        .arg(common::amc_path("07", "01"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The reader goes away before reading anything, as `| head -0` would.
    drop(child.stdout.take());
    let output = child.wait_with_output().unwrap();
    assert!(
        output.status.success(),
        "status {:?}: {}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        output.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}
