//! Cross-format recognition on the shipped data: 07 enrolled from AMC with the default settings
//! (a joint-angle model with a cross-rig model of segment directions beside it) is identified
//! from the BVH conversions of its other walks, and enrolled from BVH (segment directions) from
//! its AMC walks; the BVH and AMC of never-enrolled people are `unknown`, and a folder mixing
//! AMC- and BVH-enrolled models (of both layouts) decides fairly.

mod common;

use common::gaitkeeper;
use gaitkeeper::features::FeatureKind;
use gaitkeeper::mocap::bvh::parse_bvh_str;
use gaitkeeper::mocap::{Motion, Skeleton};
use gaitkeeper::model::{SubjectModel, TrainConfig, TrainingWalk, train_subject};
use gaitkeeper::recognition::{
    CompactModel, GalleryEntry, IdentifyOptions, Layouts, ProbeFeatures, ScoreNormalisation,
    assess_quality, finish, identify, shortlist_gallery,
};
use std::path::Path;

fn segments() -> TrainConfig {
    TrainConfig {
        features: FeatureKind::Segments,
        ..TrainConfig::default()
    }
}

fn train_on(subject: &str, walks: &[(Skeleton, Motion)]) -> SubjectModel {
    train_with(subject, walks, &segments())
}

fn train_with(subject: &str, walks: &[(Skeleton, Motion)], config: &TrainConfig) -> SubjectModel {
    let names: Vec<String> = (0..walks.len()).map(|i| format!("{subject}_{i}")).collect();
    let walks: Vec<TrainingWalk<'_>> = walks
        .iter()
        .zip(&names)
        .map(|((skeleton, motion), name)| TrainingWalk {
            name,
            skeleton,
            motion,
        })
        .collect();
    train_subject(subject, &walks, config).expect("training")
}

fn amc(subject: &str, trials: &[&str]) -> Vec<(Skeleton, Motion)> {
    trials.iter().map(|t| common::motion(subject, t)).collect()
}

fn bvh(subject: &str, trials: &[&str]) -> Vec<(Skeleton, Motion)> {
    trials
        .iter()
        .map(|t| {
            let capture = common::bvh_capture(subject, t);
            (capture.skeleton, capture.motion)
        })
        .collect()
}

/// Who the gallery says each walk is (`None`: unknown).
fn decisions(gallery: &[SubjectModel], walks: &[(Skeleton, Motion)]) -> Vec<Option<String>> {
    let refs: Vec<&SubjectModel> = gallery.iter().collect();
    walks
        .iter()
        .map(|(skeleton, motion)| {
            identify(&refs, skeleton, motion, &IdentifyOptions::default())
                .expect("identify")
                .subject
        })
        .collect()
}

const UNSEEN: [&str; 4] = ["04", "05", "06", "07"];

/// The enrolled people and their training walks.
const ENROLLED: [(&str, [&str; 3]); 4] = [
    ("07", ["01", "02", "03"]),
    ("16", ["15", "16", "21"]),
    ("35", ["01", "02", "05"]),
    ("39", ["01", "02", "03"]),
];

/// Models of `people` trained from their AMC walks with the default settings.
fn enrolled_from_amc(people: &[(&str, [&str; 3])]) -> Vec<SubjectModel> {
    people
        .iter()
        .map(|(s, t)| train_with(s, &amc(s, t), &TrainConfig::default()))
        .collect()
}
const NEVER_ENROLLED: [(&str, &str); 4] = [("02", "01"), ("02", "02"), ("05", "01"), ("06", "01")];

/// Reads walks of one person in one format.
type Reader = fn(&str, &[&str]) -> Vec<(Skeleton, Motion)>;

fn never_enrolled(format: Reader) -> Vec<(Skeleton, Motion)> {
    NEVER_ENROLLED
        .iter()
        .flat_map(|(s, t)| format(s, &[t]))
        .collect()
}

#[test]
fn enrolled_in_one_format_identified_in_the_other() {
    // The other people of the gallery are enrolled from AMC with the defaults, as their walks have
    // no BVH here.
    let others = enrolled_from_amc(&ENROLLED[1..]);
    let seven = Some("07".to_string());
    // Each format with the settings `gaitkeeper train` picks for it: the default for AMC (joint
    // angles, with a cross-rig model beside), segment directions for BVH only.
    let formats: [(Reader, Reader, TrainConfig); 2] =
        [(amc, bvh, TrainConfig::default()), (bvh, amc, segments())];
    for (from, to, config) in formats {
        let enrolled = train_with("07", &from("07", &["01", "02", "03"]), &config);
        assert_eq!(
            enrolled.cross_rig.is_some(),
            config == TrainConfig::default()
        );
        let mut gallery = vec![enrolled];
        gallery.extend(others.iter().cloned());
        let genuine = decisions(&gallery, &to("07", &UNSEEN));
        assert!(
            genuine.iter().all(|d| *d == seven),
            "07's walks: {genuine:?}"
        );
        let impostors = decisions(&gallery, &never_enrolled(to));
        assert!(
            impostors.iter().all(Option::is_none),
            "never enrolled: {impostors:?}"
        );
    }
}

fn identify_cli(models: &Path, walk: &Path, asf: Option<&Path>) -> serde_json::Value {
    let mut args: Vec<&std::ffi::OsStr> = vec!["identify".as_ref(), "--models".as_ref()];
    args.push(models.as_os_str());
    if let Some(asf) = asf {
        args.extend(["--asf".as_ref(), asf.as_os_str()]);
    }
    args.extend([walk.as_os_str(), "--json".as_ref()]);
    serde_json::from_slice(&gaitkeeper(&args).stdout).unwrap()
}

#[test]
fn a_folder_mixing_layouts_and_formats_decides_fairly() {
    let dir = std::env::temp_dir().join(format!("gaitkeeper-mixed-{}", std::process::id()));
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    // 07 from its BVH on the segment layout; 16 and 35 from AMC on their joint angles (the
    // default for AMC).
    let mut args: Vec<std::ffi::OsString> = vec!["train".into()];
    for trial in ["01", "02", "03"] {
        args.push(common::bvh_path("07", trial).into());
    }
    // No `--layout`: a model of BVH walks only is of segment directions by default.
    args.push("--out".into());
    args.push(models.join("07.json").into());
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    gaitkeeper(&refs);
    train_amc_cli(&models, "16", &["15", "16", "21"]);
    train_amc_cli(&models, "35", &["01", "02", "05"]);
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(models.join("07.json")).unwrap()).unwrap();
    assert_eq!(model["layout"]["kind"], "segments");

    for trial in UNSEEN {
        let walk = common::amc_path("07", trial);
        let result = identify_cli(&models, &walk, Some(&common::asf_path("07")));
        assert_eq!(result["subject"], "07", "07_{trial} (AMC): {result}");
        let result = identify_cli(&models, &common::bvh_path("07", trial), None);
        assert_eq!(result["subject"], "07", "07_{trial} (BVH): {result}");
    }
    for (subject, trial) in [("16", "22"), ("16", "31"), ("35", "07"), ("35", "08")] {
        let walk = common::amc_path(subject, trial);
        let result = identify_cli(&models, &walk, Some(&common::asf_path(subject)));
        assert_eq!(result["subject"], subject, "{subject}_{trial}: {result}");
    }
    for (subject, trial) in NEVER_ENROLLED {
        let walk = common::amc_path(subject, trial);
        let result = identify_cli(&models, &walk, Some(&common::asf_path(subject)));
        assert_eq!(
            result["decision"], "unknown",
            "{subject}_{trial} (AMC): {result}"
        );
        let result = identify_cli(&models, &common::bvh_path(subject, trial), None);
        assert_eq!(
            result["decision"], "unknown",
            "{subject}_{trial} (BVH): {result}"
        );
    }

    // `score` of a walk and of its conversion under the segment model: the same likelihood.
    let model_07 = models.join("07.json");
    let scored = |extra: &[&std::ffi::OsStr]| -> f64 {
        let mut args: Vec<&std::ffi::OsStr> = vec!["score".as_ref(), "--json".as_ref()];
        args.extend(extra);
        let rows: serde_json::Value = serde_json::from_slice(&gaitkeeper(&args).stdout).unwrap();
        rows[0]["log_likelihood"].as_f64().unwrap()
    };
    let asf = common::asf_path("07");
    let from_amc = scored(&[
        "--asf".as_ref(),
        asf.as_os_str(),
        model_07.as_os_str(),
        common::amc_path("07", "05").as_os_str(),
    ]);
    let from_bvh = scored(&[
        model_07.as_os_str(),
        common::bvh_path("07", "05").as_os_str(),
    ]);
    assert!(
        (from_amc - from_bvh).abs() < 1e-3 * from_amc.abs(),
        "{from_amc} vs {from_bvh}"
    );

    // Generation uses the joint-angle model kept beside, on the enrolled person's own rig.
    let output = gaitkeeper(&[
        "generate".as_ref(),
        models.join("07.json").as_os_str(),
        "--cycles".as_ref(),
        "2".as_ref(),
        "--format".as_ref(),
        "bvh".as_ref(),
    ]);
    let generated = parse_bvh_str(&String::from_utf8(output.stdout).unwrap()).unwrap();
    let rig = common::bvh_capture("07", "01").skeleton;
    let names: Vec<&str> = generated.joints[1..]
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    let own: Vec<&str> = rig.bones.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, own);
    assert!(generated.frames > 150, "{} frames", generated.frames);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compact_galleries_screen_walks_of_other_rigs_with_the_cross_rig_forms() {
    // A gallery of AMC-enrolled people as the service holds it (compact forms): a BVH probe is
    // screened with the cross-rig forms, and the shortlist rescored exactly decides as exact
    // scoring of every model does.
    let models = enrolled_from_amc(&ENROLLED);
    let layouts = Layouts::default();
    let compact: Vec<CompactModel> = models
        .iter()
        .map(|m| CompactModel::of_model(m, &layouts).expect("diagonal"))
        .collect();
    let entries: Vec<GalleryEntry<'_>> = compact.iter().map(GalleryEntry::Compact).collect();
    let refs: Vec<&SubjectModel> = models.iter().collect();
    let options = IdentifyOptions::default();
    let mut probes = bvh("07", &UNSEEN);
    probes.extend(never_enrolled(bvh));
    for (skeleton, motion) in probes {
        let exact = identify(&refs, &skeleton, &motion, &options).unwrap();
        let mut probe = ProbeFeatures::of_walk(skeleton.clone(), motion.clone());
        let shortlisted = shortlist_gallery(&entries, &mut probe, 2, ScoreNormalisation::Ubm)
            .expect("the cross-rig forms screen a BVH walk");
        assert_eq!(shortlisted.len(), 2);
        let kept: Vec<&SubjectModel> = shortlisted.iter().map(|&i| &models[i]).collect();
        let quality = assess_quality(&skeleton, &motion, &options.quality);
        let screened = finish(&kept, &mut probe, quality, &options).unwrap();
        assert_eq!(screened.decision, exact.decision);
        assert_eq!(screened.subject, exact.subject);
        assert_eq!(screened.candidates[0], exact.candidates[0]);
    }
}

/// Trains `subject` from AMC walks with `gaitkeeper train`'s defaults into `models`.
fn train_amc_cli(models: &Path, subject: &str, trials: &[&str]) {
    let mut args: Vec<std::ffi::OsString> = vec!["train".into(), "--asf".into()];
    args.push(common::asf_path(subject).into());
    for trial in trials {
        args.push(common::amc_path(subject, trial).into());
    }
    args.push("--out".into());
    args.push(models.join(format!("{subject}.json")).into());
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    gaitkeeper(&refs);
}

#[test]
fn enrolled_from_amc_by_default_identified_from_bvh() {
    let dir = std::env::temp_dir().join(format!("gaitkeeper-amc-bvh-{}", std::process::id()));
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    train_amc_cli(&models, "07", &["01", "02", "03"]);
    train_amc_cli(&models, "16", &["15", "16", "21"]);
    train_amc_cli(&models, "35", &["01", "02", "05"]);
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(models.join("07.json")).unwrap()).unwrap();
    assert_ne!(model["layout"]["kind"], "segments");
    assert_eq!(model["cross_rig"]["layout"]["kind"], "segments");
    for trial in UNSEEN {
        let result = identify_cli(&models, &common::bvh_path("07", trial), None);
        assert_eq!(result["subject"], "07", "07_{trial} (BVH): {result}");
        // Its own AMC walks are still scored on the joint angles.
        let walk = common::amc_path("07", trial);
        let result = identify_cli(&models, &walk, Some(&common::asf_path("07")));
        assert_eq!(result["subject"], "07", "07_{trial} (AMC): {result}");
    }
    for (subject, trial) in NEVER_ENROLLED {
        let result = identify_cli(&models, &common::bvh_path(subject, trial), None);
        assert_eq!(
            result["decision"], "unknown",
            "{subject}_{trial} (BVH): {result}"
        );
    }
    // Without the cross-rig model a BVH walk does not fit the joint angles, and says so.
    let lean = dir.join("lean");
    std::fs::create_dir_all(&lean).unwrap();
    let mut args: Vec<std::ffi::OsString> = vec!["train".into(), "--no-cross-rig".into()];
    args.push("--asf".into());
    args.push(common::asf_path("07").into());
    for trial in ["01", "02", "03"] {
        args.push(common::amc_path("07", trial).into());
    }
    args.push("--out".into());
    args.push(lean.join("07.json").into());
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    gaitkeeper(&refs);
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_gaitkeeper"))
        .arg("identify")
        .arg("--models")
        .arg(&lean)
        .arg(common::bvh_path("07", "04"))
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("layout"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn one_model_from_walks_of_both_formats() {
    // Segment directions do not care which rig captured a walk: 07 enrolled from one AMC and two
    // BVH walks is identified from either format.
    let mut walks = amc("07", &["01"]);
    walks.extend(bvh("07", &["02", "03"]));
    let model = train_on("07", &walks);
    let gallery = [model];
    let mut probes = amc("07", &["04", "06"]);
    probes.extend(bvh("07", &["05", "07"]));
    let found = decisions(&gallery, &probes);
    assert!(
        found.iter().all(|d| d.as_deref() == Some("07")),
        "{found:?}"
    );
    let impostors = decisions(&gallery, &never_enrolled(bvh));
    assert!(impostors.iter().all(Option::is_none), "{impostors:?}");
    // No joint-angle model spans two skeletons, so it cannot generate, and says why.
    assert!(gallery[0].generator.is_none());
    let Err(error) = gallery[0].generation_input(&walks[0].0) else {
        panic!("a model of two skeletons generated");
    };
    let error = error.to_string();
    assert!(error.contains("segment directions"), "{error}");
}
