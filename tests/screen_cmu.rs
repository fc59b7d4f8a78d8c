//! Screening with compact `f32` models agrees with exact scoring on the real trials: every probe of
//! the paper split and every never-enrolled walk, under diagonal, spherical and joint-weighted
//! models (to 1e-4 of the exact score near 0, relatively 5e-3 further down; a model that fits
//! terribly may screen higher than it scores, never lower), and screening a gallery of 200 then
//! scoring the shortlist exactly ranks the top five exactly as scoring every model does.

mod common;

use gaitkeeper::features::FeatureLayout;
use gaitkeeper::hmm::CovarianceKind;
use gaitkeeper::model::{SubjectModel, TrainConfig};
use gaitkeeper::recognition::{
    CompactModel, Layouts, Probe, score_gallery, screen_scores, shortlist,
};
use std::sync::Arc;

const ENROLLED: [(&str, [&str; 3]); 4] = [
    ("07", ["01", "02", "03"]),
    ("16", ["15", "16", "21"]),
    ("35", ["01", "02", "05"]),
    ("39", ["01", "02", "03"]),
];
const PROBES: [(&str, &str); 8] = [
    ("07", "04"),
    ("16", "22"),
    ("35", "07"),
    ("39", "04"),
    ("02", "01"),
    ("05", "01"),
    ("06", "01"),
    ("10", "04"),
];

fn gallery(config: &TrainConfig) -> Vec<SubjectModel> {
    ENROLLED
        .iter()
        .map(|(subject, trials)| common::train(subject, trials, config))
        .collect()
}

fn check(config: &TrainConfig) {
    let models = gallery(config);
    let layout = Arc::new(models[0].layout.clone());
    let compact: Vec<CompactModel> = models
        .iter()
        .map(|m| CompactModel::from_model(m, Arc::clone(&layout)).expect("compactable"))
        .collect();
    let compact_refs: Vec<&CompactModel> = compact.iter().collect();
    let model_refs: Vec<&SubjectModel> = models.iter().collect();
    for (subject, trial) in PROBES {
        let (_, motion) = common::motion(subject, trial);
        let probe = Probe::new(&models[0].raw_features(&motion).unwrap());
        let approximate = screen_scores(&compact_refs, &probe);
        let exact = score_gallery(&model_refs, &motion).unwrap();
        for (model, approx) in models.iter().zip(&approximate) {
            let exact = exact.iter().find(|c| c.subject == model.subject).unwrap();
            let approx = approx.unwrap_or_else(|| panic!("{subject}_{trial} unscreened"));
            // Where a model fits at all (exact score above −10, four times the threshold) the
            // screened score is close; where it fits terribly it may only be higher (the floors
            // on tiny state weights), and stays far from any decision. Never meaningfully lower:
            // screening cannot hide a candidate.
            let close = 1e-4 + 5e-3 * exact.score.abs();
            if exact.score >= -10.0 {
                assert!(
                    (approx - exact.score).abs() <= close,
                    "{subject}_{trial} under {}: screened {approx}, exact {}",
                    model.subject,
                    exact.score
                );
            } else {
                assert!(
                    approx >= exact.score - close && approx < -8.0,
                    "{subject}_{trial} under {}: screened {approx}, exact {}",
                    model.subject,
                    exact.score
                );
            }
        }
        let (best, unscreened) = shortlist(&compact_refs, &probe, 1);
        assert!(unscreened.is_empty());
        assert_eq!(models[best[0].index].subject, exact[0].subject);
    }
}

#[test]
fn screened_scores_match_exact_scores_for_diagonal_models() {
    check(&TrainConfig::default());
}

#[test]
fn screened_scores_match_exact_scores_for_spherical_and_weighted_models() {
    let spherical = TrainConfig {
        covariance: CovarianceKind::Spherical,
        ..TrainConfig::default()
    };
    check(&spherical);
    let weighted = TrainConfig {
        joint_weighting: true,
        ..TrainConfig::default()
    };
    check(&weighted);
}

#[test]
fn full_covariance_and_pca_models_have_no_compact_form() {
    let full = TrainConfig {
        covariance: CovarianceKind::Full,
        ..TrainConfig::default()
    };
    let model = &gallery(&full)[0];
    assert!(CompactModel::from_model(model, Arc::new(model.layout.clone())).is_none());
    let other = FeatureLayout::columns(model.layout.len());
    let diagonal = &gallery(&TrainConfig::default())[0];
    assert!(CompactModel::from_model(diagonal, Arc::new(other)).is_none());
}

#[test]
fn compact_bytes_round_trip_and_reject_damage() {
    let model = &gallery(&TrainConfig::default())[0];
    let layouts = Layouts::default();
    let compact = CompactModel::from_model(model, layouts.intern(&model.layout)).unwrap();
    let bytes = compact.to_bytes();
    let back = CompactModel::from_bytes(&bytes, &layouts).unwrap();
    assert_eq!(back, compact);
    assert!(
        Arc::ptr_eq(back.layout(), compact.layout()),
        "one shared layout"
    );
    for cut in [3, 21, 30, bytes.len() - 1] {
        assert!(
            CompactModel::from_bytes(&bytes[..cut], &layouts).is_err(),
            "cut at {cut}"
        );
    }
    let mut bad = bytes.clone();
    bad[0] = b'X';
    assert!(CompactModel::from_bytes(&bad, &layouts).is_err());
    let mut nan = bytes.clone();
    // The slab's last value (after it, one value per channel for frozen channels).
    // (then the cross-rig form's length).
    let at = nan.len() - 4 - 4 * compact.dims() - 4;
    nan[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert!(CompactModel::from_bytes(&nan, &layouts).is_err());

    // Bytes written before cross-rig forms existed still read.
    let mut v3 = bytes[..bytes.len() - 4].to_vec();
    v3[..4].copy_from_slice(b"GKC3");
    assert_eq!(CompactModel::from_bytes(&v3, &layouts).unwrap(), compact);
}

#[test]
fn the_cross_rig_form_travels_with_the_compact_model() {
    let model = &gallery(&TrainConfig::default())[0];
    let beside = model.cross_rig.as_deref().expect("a cross-rig model");
    let layouts = Layouts::default();
    let compact = CompactModel::of_model(model, &layouts).unwrap();
    let cross_rig = compact.cross_rig().expect("a cross-rig form");
    assert_eq!(**cross_rig.layout(), beside.layout);
    assert_eq!(cross_rig.dims(), beside.layout.len());
    let bytes = compact.to_bytes();
    let back = CompactModel::from_bytes(&bytes, &layouts).unwrap();
    assert_eq!(back, compact);
    assert!(back.cross_rig().is_some());
    // A cross-rig form holding one of its own is refused (parsing never nests deeper).
    let nested = cross_rig.to_bytes();
    let own = &bytes[..bytes.len() - 4 - nested.len()];
    let mut deeper = own.to_vec();
    deeper.extend_from_slice(&(bytes.len() as u32).to_le_bytes());
    deeper.extend_from_slice(&bytes);
    let error = CompactModel::from_bytes(&deeper, &layouts).unwrap_err();
    assert!(error.to_string().contains("cross-rig"), "{error}");
    // A wrong cross-rig length is refused.
    let mut short = bytes.clone();
    short.pop();
    assert!(CompactModel::from_bytes(&short, &layouts).is_err());
    // Read in a batch (own forms first, then the cross-rig ones): the same models and errors.
    let batch = CompactModel::from_bytes_batch(
        [&bytes[..], &deeper[..], &nested[..], &short[..]],
        &layouts,
    );
    assert_eq!(batch[0].as_ref().unwrap(), &compact);
    assert!(batch[1].is_err() && batch[3].is_err());
    assert_eq!(batch[2].as_ref().unwrap(), cross_rig);
}

/// A synthetic subject around one of the real models: its mean pose shifted by up to half a
/// within-subject standard deviation per channel and its spreads scaled by up to ±10 %.
fn synthetic(real: &[SubjectModel], index: usize) -> SubjectModel {
    let mut model = real[index % real.len()].clone();
    model.rename(&format!("syn{index:03}"));
    for d in 0..model.normalisation.dims() {
        let wave = ((index * 31 + d * 17) as f64 * 0.618).sin();
        let scale = model.normalisation.scale[d];
        model.normalisation.mean[d] += 0.5 * wave * scale;
        model.normalisation.scale[d] = scale * (1.0 + 0.1 * (wave * 3.7).cos());
    }
    model
}

#[test]
fn shortlist_then_exact_scoring_equals_exhaustive_exact_scoring() {
    let real = gallery(&TrainConfig::default());
    let mut models = real.clone();
    models.extend((real.len()..200).map(|i| synthetic(&real, i)));
    let layouts = Layouts::default();
    let compact: Vec<CompactModel> = models
        .iter()
        .map(|m| CompactModel::from_model(m, layouts.intern(&m.layout)).unwrap())
        .collect();
    let compact_refs: Vec<&CompactModel> = compact.iter().collect();
    let all: Vec<&SubjectModel> = models.iter().collect();
    for (subject, trial) in PROBES {
        let (_, motion) = common::motion(subject, trial);
        let probe = Probe::new(&models[0].raw_features(&motion).unwrap());
        let (best, unscreened) = shortlist(&compact_refs, &probe, 5 + 16);
        assert!(unscreened.is_empty());
        let shortlisted: Vec<&SubjectModel> = best.iter().map(|s| &models[s.index]).collect();
        let mut screened = score_gallery(&shortlisted, &motion).unwrap();
        let mut exhaustive = score_gallery(&all, &motion).unwrap();
        screened.truncate(5);
        exhaustive.truncate(5);
        assert_eq!(screened, exhaustive, "{subject}_{trial}");
    }
}
