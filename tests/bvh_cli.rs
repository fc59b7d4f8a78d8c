//! BVH walks on the command line: enrol from BVH without `--asf`, identify BVH walks, and generate
//! on the enrolled person's own rig.

mod common;

use common::gaitkeeper;
use gaitkeeper::mocap::bvh::parse_bvh_str;
use std::path::Path;
use std::process::Command;

fn identify(models: &Path, walk: &Path) -> serde_json::Value {
    let output = gaitkeeper(&[
        "identify".as_ref(),
        "--models".as_ref(),
        models.as_os_str(),
        walk.as_os_str(),
        "--json".as_ref(),
    ]);
    serde_json::from_slice(&output.stdout).unwrap()
}

#[test]
fn enrolled_from_bvh_identifies_bvh_walks_and_generates_on_its_own_rig() {
    let dir = std::env::temp_dir().join(format!("gaitkeeper-bvh-cli-{}", std::process::id()));
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    let model = models.join("07.json");
    let mut args: Vec<std::ffi::OsString> = vec!["train".into()];
    for trial in ["01", "02", "03"] {
        args.push(common::bvh_path("07", trial).into());
    }
    args.extend([
        "--subject".into(),
        "07".into(),
        "--out".into(),
        model.clone().into(),
    ]);
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    gaitkeeper(&refs);

    for trial in ["04", "05", "06", "07"] {
        let result = identify(&models, &common::bvh_path("07", trial));
        assert_eq!(result["decision"], "match", "07_{trial}: {result}");
        assert_eq!(result["subject"], "07", "07_{trial}: {result}");
    }
    for (subject, trial) in [("02", "01"), ("02", "02"), ("05", "01"), ("06", "01")] {
        let result = identify(&models, &common::bvh_path(subject, trial));
        assert_eq!(result["decision"], "unknown", "{subject}_{trial}: {result}");
    }

    let output = gaitkeeper(&[
        "generate".as_ref(),
        model.as_os_str(),
        "--cycles".as_ref(),
        "2".as_ref(),
        "--format".as_ref(),
        "bvh".as_ref(),
    ]);
    let generated = parse_bvh_str(&String::from_utf8(output.stdout).unwrap()).unwrap();
    let captured = common::bvh_capture("07", "01");
    let names: Vec<&str> = generated.joints[1..]
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    let rig: Vec<&str> = captured
        .skeleton
        .bones
        .iter()
        .map(|b| b.name.as_str())
        .collect();
    assert_eq!(names, rig, "the generated walk is on the enrolled rig");
    let left_leg = generated.joint_index("LeftLeg").unwrap();
    let expected = captured.skeleton.bones[captured.skeleton.bone_index("LeftUpLeg").unwrap()]
        .length
        * captured.skeleton.units.metres_per_unit();
    assert!((generated.joints[left_leg].offset.norm() - expected).abs() < 1e-9);
    assert!(generated.frames > 150, "{} frames", generated.frames);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_amc_walk_without_asf_is_refused_clearly() {
    let output = Command::new(env!("CARGO_BIN_EXE_gaitkeeper"))
        .arg("inspect")
        .arg(common::amc_path("07", "01"))
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("needs --asf"), "{stderr}");
}

#[test]
fn a_bvh_walk_is_sniffed_without_its_extension() {
    let dir = std::env::temp_dir().join(format!("gaitkeeper-bvh-sniff-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let walk = dir.join("walk.gz");
    std::fs::copy(common::bvh_path("07", "01"), &walk).unwrap();
    let output = gaitkeeper(&["inspect".as_ref(), walk.as_os_str(), "--json".as_ref()]);
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(summary["frames"], 316);
    assert_eq!(summary["dofs"], 90);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Three walks, as (subject, trial).
type Walks = [(&'static str, &'static str); 3];

#[test]
fn another_persons_bvh_walk_among_a_subjects_walks_is_reported() {
    let dir = std::env::temp_dir().join(format!("gaitkeeper-bvh-mismatch-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("m.json");
    // The walk-mismatch check of a segment model runs on the joint-angle model of the same walks.
    let sets: [(Walks, Option<&str>); 5] = [
        ([("07", "01"), ("07", "02"), ("02", "01")], Some("02_01")),
        ([("07", "03"), ("07", "04"), ("05", "01")], Some("05_01")),
        ([("07", "05"), ("07", "06"), ("06", "01")], Some("06_01")),
        ([("07", "01"), ("07", "02"), ("07", "03")], None),
        ([("07", "04"), ("07", "05"), ("07", "07")], None),
    ];
    for (walks, odd) in sets {
        let mut args: Vec<std::ffi::OsString> = vec!["train".into()];
        args.extend(
            walks
                .iter()
                .map(|(s, t)| common::bvh_path(s, t).into_os_string()),
        );
        args.extend(["--out".into(), out.clone().into_os_string()]);
        let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
        let stderr = String::from_utf8(gaitkeeper(&refs).stderr).unwrap();
        let warned: Vec<&str> = stderr
            .lines()
            .filter(|l| l.contains("does not fit this subject's other walks"))
            .collect();
        match odd {
            Some(walk) => {
                assert_eq!(warned.len(), 1, "{walks:?}: {stderr}");
                assert!(warned[0].contains(walk), "{walks:?}: {stderr}");
            }
            None => assert!(warned.is_empty(), "{walks:?}: {stderr}"),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
