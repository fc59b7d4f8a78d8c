//! Broad models must not swallow other people's walks: the gallery 07, 16, 35, 39 plus 09 enrolled
//! from its one mixed capture (forward, backward and sideways walking), a planted wolf trained on
//! several people's walks, normalisation statistics through export and import, and the screened
//! path deciding as the exact one. Every probe is scored against a background model and cohort
//! without its own person (leave-person-out), so nothing of the probe's person helps reject it.

mod common;

use gaitkeeper::model::{
    SubjectModel, TrainConfig, TrainingWalk, train_from_features, train_subject,
};
use gaitkeeper::recognition::{
    Cohort, CompactModel, Decision, GalleryEntry, Identification, IdentifyOptions, Layouts,
    ProbeFeatures, QualityOptions, ScoreNormalisation, assess_quality, calibrate, cohort_stats,
    finish, finish_with_background, shortlist_gallery,
};
use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};

const SPLIT: [(&str, [&str; 7]); 4] = [
    ("07", ["01", "02", "03", "04", "05", "06", "07"]),
    ("16", ["15", "16", "21", "22", "31", "32", "47"]),
    ("35", ["01", "02", "05", "07", "08", "09", "10"]),
    ("39", ["01", "02", "03", "04", "05", "06", "07"]),
];

const NEVER_ENROLLED: [(&str, &str); 7] = [
    ("02", "01"),
    ("02", "02"),
    ("05", "01"),
    ("06", "01"),
    ("10", "04"),
    ("26", "01"),
    ("27", "01"),
];

/// The four from their first three walks, and 09 from 09_12, each with cohort statistics.
fn gallery() -> &'static Vec<SubjectModel> {
    static GALLERY: OnceLock<Vec<SubjectModel>> = OnceLock::new();
    GALLERY.get_or_init(|| {
        let mut models: Vec<SubjectModel> = SPLIT
            .iter()
            .map(|(subject, trials)| common::train(subject, &trials[..3], &TrainConfig::default()))
            .collect();
        models.push(common::train("09", &["12"], &TrainConfig::default()));
        for model in &mut models {
            calibrate(model);
        }
        models
    })
}

/// Background models trained on the shipped cohort without one person, as the evaluation does.
fn background_without(person: &str) -> &'static SubjectModel {
    static BACKGROUNDS: OnceLock<BTreeMap<String, SubjectModel>> = OnceLock::new();
    let all = BACKGROUNDS.get_or_init(|| {
        let cohort = Cohort::shipped();
        cohort
            .people()
            .into_iter()
            .map(|p| {
                let rest = cohort.without(&[p.as_str()]);
                let names = rest.walks.iter().map(|w| w.name.clone()).collect();
                let raw: Vec<_> = rest.walks.iter().map(|w| w.raw.clone()).collect();
                let config = TrainConfig {
                    n_states: 8,
                    ..TrainConfig::default()
                };
                let ubm = train_from_features("ubm", rest.layout.clone(), names, &raw, &config)
                    .expect("background model");
                (p, ubm)
            })
            .collect()
    });
    &all[person]
}

/// The default pipeline's answer for a walk, against a background without the walk's person.
fn judge(gallery: &[&SubjectModel], person: &str, trial: &str) -> Identification {
    let (skeleton, motion) = common::motion(person, trial);
    let options = IdentifyOptions::default();
    assert_eq!(options.normalisation, ScoreNormalisation::Ubm);
    let quality = assess_quality(&skeleton, &motion, &QualityOptions::default());
    finish_with_background(
        gallery,
        &mut ProbeFeatures::new(motion),
        quality,
        &options,
        Some(background_without(person)),
    )
    .expect("identify")
}

/// Every unseen walk of the four enrolled people is matched as its person.
fn assert_unseen_walks_matched(gallery: &[&SubjectModel]) {
    for (subject, trials) in SPLIT {
        for trial in &trials[3..] {
            let result = judge(gallery, subject, trial);
            assert_eq!(
                result.subject.as_deref(),
                Some(subject),
                "{subject}_{trial}: {result:?}"
            );
        }
    }
}

/// Every listed walk comes back `unknown`.
fn assert_unknown(gallery: &[&SubjectModel], walks: &[(&str, &str)]) {
    for (person, trial) in walks {
        let result = judge(gallery, person, trial);
        assert_eq!(
            result.decision,
            Decision::Unknown,
            "{person}_{trial}: {result:?}"
        );
    }
}

#[test]
fn the_broad_model_swallows_no_one() {
    let models = gallery();
    let refs: Vec<&SubjectModel> = models.iter().collect();
    assert_unseen_walks_matched(&refs);
    assert_unknown(&refs, &NEVER_ENROLLED);
    // Leave one enrolled person out at a time: none of its walks is matched to anyone.
    let everyone: Vec<(&str, Vec<&str>)> = SPLIT
        .iter()
        .map(|(s, t)| (*s, t.to_vec()))
        .chain([("09", vec!["12"])])
        .collect();
    for (left_out, trials) in &everyone {
        let rest: Vec<&SubjectModel> = refs
            .iter()
            .copied()
            .filter(|m| m.subject != *left_out)
            .collect();
        for trial in trials {
            let result = judge(&rest, left_out, trial);
            assert_eq!(
                result.decision,
                Decision::Unknown,
                "{left_out}_{trial} left out: {result:?}"
            );
        }
    }
}

#[test]
fn a_planted_wolf_captures_no_one_it_was_not_trained_on() {
    let walks = [
        ("02", "01"),
        ("05", "01"),
        ("06", "01"),
        ("10", "04"),
        ("09", "12"),
    ];
    let data: Vec<_> = walks.iter().map(|(p, t)| common::motion(p, t)).collect();
    let names: Vec<String> = walks.iter().map(|(p, t)| format!("{p}_{t}")).collect();
    let training: Vec<TrainingWalk<'_>> = data
        .iter()
        .zip(&names)
        .map(|((skeleton, motion), name)| TrainingWalk {
            name,
            skeleton,
            motion,
        })
        .collect();
    let mut wolf = train_subject("wolf", &training, &TrainConfig::default()).expect("wolf");
    calibrate(&mut wolf);
    let models = gallery();
    let mut refs: Vec<&SubjectModel> = models[..4].iter().collect();
    refs.push(&wolf);
    assert_unseen_walks_matched(&refs);
    assert_unknown(&refs, &[("26", "01"), ("27", "01")]);
}

#[test]
fn screened_and_exact_paths_decide_alike() {
    let models = gallery();
    let layouts = Layouts::default();
    let compact: Vec<CompactModel> = models
        .iter()
        .map(|m| CompactModel::from_model(m, layouts.intern(&m.layout)).expect("compact"))
        .collect();
    let entries: Vec<GalleryEntry<'_>> = compact.iter().map(GalleryEntry::Compact).collect();
    let refs: Vec<&SubjectModel> = models.iter().collect();
    let probes = [
        ("07", "05"),
        ("16", "32"),
        ("35", "09"),
        ("39", "06"),
        ("02", "01"),
        ("27", "01"),
    ];
    for normalisation in ScoreNormalisation::ALL {
        let options = IdentifyOptions {
            normalisation,
            threshold: normalisation.default_threshold(),
            ..IdentifyOptions::default()
        };
        for (person, trial) in probes {
            let (skeleton, motion) = common::motion(person, trial);
            let quality = assess_quality(&skeleton, &motion, &options.quality);
            let mut probe = ProbeFeatures::new(motion);
            let exact = finish(&refs, &mut probe, quality.clone(), &options).expect("exact");
            // T-norm's cohort is the best other models: the service's shortlist keeps
            // `SHORTLIST_EXTRA` of them beyond those shown, here all four.
            let t_norm = matches!(
                normalisation,
                ScoreNormalisation::TNorm | ScoreNormalisation::ZtNorm
            );
            let keep = if t_norm { models.len() } else { 3 };
            let kept =
                shortlist_gallery(&entries, &mut probe, keep, normalisation).expect("screen");
            assert_eq!(kept.len(), keep);
            let shortlisted: Vec<&SubjectModel> = kept.iter().map(|&i| &models[i]).collect();
            let screened = finish(&shortlisted, &mut probe, quality, &options).expect("screened");
            assert_eq!(
                screened.decision, exact.decision,
                "{person}_{trial} {normalisation}"
            );
            assert_eq!(
                screened.subject, exact.subject,
                "{person}_{trial} {normalisation}"
            );
            if normalisation != ScoreNormalisation::TNorm
                && normalisation != ScoreNormalisation::ZtNorm
            {
                // T-norm's cohort is the other scored models: a shortlist holds fewer of them.
                assert_eq!(
                    screened.candidates[0], exact.candidates[0],
                    "{person}_{trial} {normalisation}"
                );
            }
        }
    }
}

#[test]
fn normalisation_statistics_survive_json_compact_and_checks() {
    let model = &gallery()[0];
    let stats = model
        .cohort
        .clone()
        .expect("trained models carry cohort statistics");
    assert!(
        stats.walks >= 20 && stats.sd > 0.0 && stats.mean < 0.0,
        "{stats:?}"
    );
    let back = SubjectModel::from_json(&model.to_json()).expect("json");
    assert_eq!(back.cohort.as_ref(), Some(&stats));
    let layouts = Layouts::default();
    let compact = CompactModel::from_model(model, layouts.intern(&model.layout)).expect("compact");
    let read = CompactModel::from_bytes(&compact.to_bytes(), &layouts).expect("bytes");
    let (mean, sd) = read
        .cohort_stats()
        .map(|s| (s.mean, s.sd))
        .expect("compact stats");
    assert_eq!((mean, sd), (stats.mean, stats.sd));
    // The statistics of the shipped cohort are what training stores, without the model's person.
    let own = cohort_stats(model, Cohort::shipped()).expect("stats");
    assert_eq!(own, stats);
    // Implausible statistics are refused like any other implausible number.
    for (mean, sd) in [(f64::NAN, 1.0), (-1.0, 0.0), (-1.0, 1e9), (1e3, 1.0)] {
        let mut bad = model.clone();
        bad.cohort = Some(gaitkeeper::model::CohortStats {
            mean,
            sd,
            walks: 20,
        });
        assert!(bad.validate().is_err(), "mean {mean}, sd {sd} accepted");
        assert!(SubjectModel::from_json(&bad.to_json()).is_err());
    }
    // Models written before cohort statistics still read and score.
    let mut value: serde_json::Value = serde_json::from_str(&model.to_json()).expect("value");
    value.as_object_mut().expect("object").remove("cohort");
    let old = SubjectModel::from_json(&value.to_string()).expect("old model");
    assert!(old.cohort.is_none());
}

#[tokio::test]
async fn normalisation_statistics_survive_a_bundle() {
    use gaitkeeper::service::{BUNDLE_FORMAT, Bundle, Service, ServiceConfig};
    const KEY: &str =
        "gk_testadmin_0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";
    let dir = std::env::temp_dir().join(format!("gk-wolves-bundle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let mut config = ServiceConfig::new(format!("sqlite://{}?mode=rwc", dir.join("db").display()));
    config.bootstrap_admin_key = Some(KEY.to_string());
    config.rate_per_s = 0.0;
    let service = Arc::new(Service::open(config).await.expect("open"));
    let who = service.authenticate(KEY, None).await.expect("key");
    let mut model = gallery()[0].clone();
    model.rename("s-07");
    let stats = model.cohort.clone().expect("stats");
    let value: serde_json::Value = serde_json::from_str(&model.to_json()).expect("json");
    let payload = serde_json::json!({
        "subject": {"id": "s-07", "display_name": "Subject 07", "consent_ref": "c-1",
            "retain_until": null},
        "active_version": 1,
        "skeleton_asf": std::fs::read_to_string(common::asf_path("07")).expect("asf"),
        "models": [{"version": 1, "created_at": 1_760_000_000_000_i64, "pipeline": "test",
            "sample_ids": [], "model": value}],
    })
    .to_string();
    let bundle = Bundle {
        format: BUNDLE_FORMAT.to_string(),
        checksum: format!(
            "sha256:{:x}",
            <sha2::Sha256 as sha2::Digest>::digest(payload.as_bytes())
        ),
        signature: None,
        payload,
    };
    service
        .import_bundle(&who, bundle, true, None)
        .await
        .expect("import");
    let exported = service
        .export_subject(&who, "s-07", None)
        .await
        .expect("export");
    let payload: serde_json::Value = serde_json::from_str(&exported.payload).expect("payload");
    let back: SubjectModel =
        serde_json::from_value(payload["models"][0]["model"].clone()).expect("model");
    assert_eq!(back.cohort, Some(stats));
    drop(service);
    let _ = std::fs::remove_dir_all(&dir);
}
