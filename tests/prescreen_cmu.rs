//! The staged pipeline (prescreen on sampled frames, HMM screen, exact scoring of the shortlist)
//! answers as exhaustive exact scoring does: on a gallery of the four real models and 2,996
//! perturbed copies of them, with the prescreen forced on and passing on only one model in 32,
//! every real probe (enrolled people's unseen walks and never-enrolled people) gets the same
//! top 5, scores and decision as scoring all 3,000 models exactly, under the normalisations whose
//! score does not depend on the other models.

#[path = "../benches/support/mod.rs"]
#[allow(dead_code)]
mod support;

use gaitkeeper::model::SubjectModel;
use gaitkeeper::recognition::{
    CompactModel, GalleryEntry, IdentifyOptions, Layouts, PrescreenPolicy, ProbeFeatures,
    SHORTLIST_EXTRA, SampledProbe, ScoreNormalisation, assess_quality, finish, prescreen_medians,
    shipped_ubm, shipped_ubms, shortlist_gallery_with,
};

const GALLERY: usize = 3_000;
const PROBES: [(&str, &str); 6] = [
    ("07", "04"),
    ("16", "22"),
    ("39", "04"),
    ("02", "01"),
    ("06", "01"),
    ("10", "04"),
];

#[test]
fn the_staged_pipeline_ranks_and_decides_as_exhaustive_exact_scoring() {
    let real = support::real_models();
    let models: Vec<SubjectModel> = (0..GALLERY).map(|i| support::member(&real, i)).collect();
    let layouts = Layouts::default();
    let compact: Vec<CompactModel> = models
        .iter()
        .map(|m| CompactModel::from_model(m, layouts.intern(&m.layout)).expect("diagonal"))
        .collect();
    let entries: Vec<GalleryEntry<'_>> = compact.iter().map(GalleryEntry::Compact).collect();
    let all: Vec<&SubjectModel> = models.iter().collect();
    let policy = PrescreenPolicy {
        from: 1_000,
        keep_one_in: 32,
        keep_at_least: 1,
        keep_at_most: GALLERY,
    };
    let passed_on = policy.keep(GALLERY).expect("prescreened");
    assert!(passed_on < GALLERY / 30, "{passed_on}");
    let mut matches = 0;
    for normalisation in [
        ScoreNormalisation::Ubm,
        ScoreNormalisation::ZNorm,
        ScoreNormalisation::Reference,
    ] {
        let options = IdentifyOptions {
            normalisation,
            threshold: normalisation.default_threshold(),
            ..IdentifyOptions::default()
        };
        for (person, trial) in PROBES {
            let (skeleton, motion) = support::load(person, trial);
            let quality = assess_quality(&skeleton, &motion, &options.quality);
            let mut probe = ProbeFeatures::new(motion);
            let exhaustive = finish(&all, &mut probe, quality.clone(), &options).expect("exact");
            let kept = shortlist_gallery_with(
                &entries,
                &mut probe,
                options.top_k + SHORTLIST_EXTRA,
                normalisation,
                &shipped_ubms(),
                &policy,
            )
            .expect("shortlist");
            assert_eq!(kept.len(), options.top_k + SHORTLIST_EXTRA);
            let shortlisted: Vec<&SubjectModel> = kept.iter().map(|&i| &models[i]).collect();
            let staged = finish(&shortlisted, &mut probe, quality, &options).expect("staged");
            let what = format!("{person}_{trial} {normalisation}");
            assert_eq!(staged.candidates, exhaustive.candidates, "{what}");
            assert_eq!(staged.decision, exhaustive.decision, "{what}");
            assert_eq!(staged.subject, exhaustive.subject, "{what}");
            matches += usize::from(staged.subject.as_deref() == Some(person));
        }
    }
    // The test bed is not trivial: some enrolled people are recognised among the copies.
    assert!(matches >= 3, "{matches} matches");
}

#[test]
fn the_prescreen_ranks_a_genuine_model_above_most_of_a_crowd() {
    let real = support::real_models();
    let models: Vec<SubjectModel> = (0..400).map(|i| support::member(&real, i)).collect();
    let layouts = Layouts::default();
    let compact: Vec<CompactModel> = models
        .iter()
        .map(|m| CompactModel::from_model(m, layouts.intern(&m.layout)).expect("diagonal"))
        .collect();
    let refs: Vec<&CompactModel> = compact.iter().collect();
    let (_, motion) = support::load("39", "04");
    let ubm = shipped_ubm().expect("background");
    let raw = ubm.raw_features(&motion).expect("features");
    let background = ubm.frame_log_likelihoods(&raw).expect("background");
    let sampled = SampledProbe::new(&raw, Some(&background)).expect("sampled");
    let medians: Vec<f32> = prescreen_medians(&refs, &sampled)
        .into_iter()
        .map(|m| m.expect("scored"))
        .collect();
    // Member 3 is the real model of 39; copies of the other three people score far lower.
    let genuine = medians[3];
    let others_lower = (0..models.len())
        .filter(|&i| i % 4 != 3)
        .filter(|&i| medians[i] < genuine)
        .count();
    assert_eq!(others_lower, 300, "39's model below a copy of someone else");
    // Another channel count is not scored.
    let short = SampledProbe::new(&raw.columns(0, 10).into_owned(), None).expect("sampled");
    assert!(prescreen_medians(&refs, &short).iter().all(Option::is_none));
}
