//! `gaitkeeper eval` on a small manifest: every report file is written and its numbers add up.

use std::process::Command;

#[test]
fn eval_writes_a_consistent_report() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = std::env::temp_dir().join(format!("gaitkeeper-eval-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_gaitkeeper"))
        .args(["eval", "--quick", "--splits", "2", "--manifest"])
        .arg(format!("{root}/data/manifests/small.json"))
        .arg("--data")
        .arg(format!("{root}/data/cmu"))
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    for file in [
        "report.md",
        "report.json",
        "cmc.svg",
        "det.svg",
        "confusion.svg",
    ] {
        let size = std::fs::metadata(out.join(file)).unwrap().len();
        assert!(size > 200, "{file} is only {size} bytes");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let main = report["main_split"].as_array().unwrap();
    let names: Vec<&str> = main.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "paper spherical",
            "paper PPCA",
            "default (diag, 4 states)",
            "DTW 1-NN"
        ]
    );
    for result in main {
        assert_eq!(result["training"]["trials"], 4);
        assert_eq!(result["unseen"]["trials"], 4);
        let cmc = result["unseen_closed_set"]["cmc"].as_array().unwrap();
        assert_eq!(cmc.len(), 2);
        assert_eq!(cmc[1].as_f64().unwrap(), 1.0, "rank 2 of 2 is always right");
    }
    let default = &main[2];
    assert!(default["unseen"]["successes"].as_u64().unwrap() >= 3);
    assert_eq!(default["impostors_rejected"]["trials"], 1);
    let cv = report["cross_validation"].as_array().unwrap();
    assert!(
        cv.iter()
            .all(|c| c["splits"] == 2 && c["pooled"]["trials"] == 8)
    );
    let open = &report["open_set"];
    // Two rotations: the enrolled subject's 2 unseen walks are mated; 4 + 1 walks are non-mated.
    assert_eq!(open["open_set"]["mated"], 4);
    assert_eq!(open["open_set"]["non_mated"], 10);
    let markdown = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(markdown.contains("| paper spherical |"));
    assert!(markdown.contains("## Cross-validation"));
    std::fs::remove_dir_all(&out).ok();
}
