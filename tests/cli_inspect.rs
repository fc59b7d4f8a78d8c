//! `gaitkeeper inspect` as a script would use it: JSON on stdout, errors with lines on stderr.

mod common;

use std::process::Command;

fn gaitkeeper() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gaitkeeper"))
}

#[test]
fn inspect_json_reports_the_trial() {
    for trial in common::trials() {
        let output = gaitkeeper()
            .args(["inspect", "--json", "--asf"])
            .arg(trial.asf_path())
            .arg(trial.amc_path())
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
        assert_eq!(json["frames"], trial.frames as u64);
        assert_eq!(json["first_frame"], trial.first_frame);
        assert_eq!(json["last_frame"], trial.last_frame);
        assert_eq!(json["frame_rate_hz"], 120.0);
        assert_eq!(json["bones"], 29);
        assert_eq!(json["dofs"], 56);
        let duration = json["duration_s"].as_f64().unwrap();
        assert!((duration - trial.frames as f64 / 120.0).abs() < 1e-9);
        assert_eq!(json["warnings"].as_array().unwrap().len(), 0);
    }
}

#[test]
fn inspect_fails_with_the_line_on_stderr() {
    let dir = std::env::temp_dir().join(format!("gaitkeeper-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.amc");
    std::fs::write(&path, ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 4 5 six\n").unwrap();
    let output = gaitkeeper()
        .args(["inspect", "--json", "--asf"])
        .arg(common::asf_path("07"))
        .arg(&path)
        .output()
        .unwrap();
    assert!(!output.status.success());
    assert!(output.stdout.is_empty());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("bad.amc: line 4, column 16"), "{stderr}");
    assert!(stderr.contains("expected a number"), "{stderr}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn lenient_inspect_drops_a_truncated_last_frame_with_a_warning() {
    let text = {
        let (_, motion) = common::motion("07", "01");
        let full = gaitkeeper::mocap::write_amc(&motion, Vec::new()).unwrap();
        let text = String::from_utf8(full).unwrap();
        let keep = text.lines().count() - 5;
        text.lines().take(keep).collect::<Vec<_>>().join("\n")
    };
    let dir = std::env::temp_dir().join(format!("gaitkeeper-cli-lenient-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("cut.amc");
    std::fs::write(&path, text).unwrap();
    let run = |lenient: bool| {
        let mut command = gaitkeeper();
        command
            .args(["inspect", "--json", "--asf"])
            .arg(common::asf_path("07"))
            .arg(&path);
        if lenient {
            command.arg("--lenient");
        }
        command.output().unwrap()
    };
    let strict = run(false);
    assert!(!strict.status.success());
    assert!(String::from_utf8_lossy(&strict.stderr).contains("frame 316 is incomplete"));
    let lenient = run(true);
    assert!(lenient.status.success());
    let json: serde_json::Value = serde_json::from_slice(&lenient.stdout).unwrap();
    assert_eq!(json["frames"], 315);
    assert_eq!(json["warnings"].as_array().unwrap().len(), 1);
    std::fs::remove_dir_all(&dir).ok();
}
