//! Warnings at enrollment: a walk whose gait does not fit the subject's other walks (found by
//! leaving each walk out and scoring it against a model of the others), and a model so broad that
//! other people's walks come close to it (scored on a background set of other people's walks).

use super::enrollment::{EnrollmentWarning, WarningCode};
use super::enrollment_plan::training_pieces;
use super::error::ModelError;
use super::subject_model::SubjectModel;
use super::train::{TrainingWalk, fit_features};
use crate::features::{FeatureKind, FeatureLayout, walk_features};
use nalgebra::DMatrix;

/// A left-out walk scoring below this against a model of the subject's other walks is reported
/// as not fitting them. On the shipped data, 39 leave-one-out scores of 07, 16, 35 and 39 (13
/// sets of three walks, slow walks included) lie between −1.1 and 0; another person's walk mixed
/// into three of 07's or 16's scores −12.6 to −38.5.
pub const MISMATCH_BELOW: f64 = -2.5;

/// A model whose median score over the background walks is above this is reported as broad.
/// On the shipped data, models of straight walks (07, 16, 35, 39 from three walks) give the
/// background medians of −14.6 to −27.4, and so does 09's model of the forward walking of
/// `09_12` (−15.6); 09's model of the whole capture (forward, backward and sideways) gives −2.5.
pub const BROAD_ABOVE: f64 = -6.0;

/// [`BROAD_ABOVE`] for models of segment directions, whose scores spread less per channel: the
/// same straight-walk models give the background medians of −3.2 to −13.9 (−3.1 for 09's steady
/// walking), 09's model of the whole capture −0.32.
pub const BROAD_ABOVE_SEGMENTS: f64 = -1.5;

/// The broad-model threshold of a layout.
pub fn broad_above(kind: FeatureKind) -> f64 {
    match kind {
        FeatureKind::JointAngles => BROAD_ABOVE,
        FeatureKind::Segments => BROAD_ABOVE_SEGMENTS,
    }
}

/// Another person's walk, as raw joint-angle features, for judging how broad a model is.
#[derive(Debug, Clone)]
pub struct BackgroundWalk {
    /// Its name.
    pub name: String,
    /// Its channels.
    pub layout: FeatureLayout,
    /// Raw joint-angle features (rows = frames).
    pub raw: DMatrix<f64>,
}

/// Runs the enrollment checks on a model trained from `walks` and adds their warnings to its
/// enrollment report. `background` holds other people's walks (those in another layout are
/// skipped). The walk-mismatch check of a model of segment directions runs on the joint-angle
/// model kept beside it, when there is one (walks of one rig).
pub fn check_enrollment(
    model: &mut SubjectModel,
    walks: &[TrainingWalk<'_>],
    background: &[BackgroundWalk],
) -> Result<(), ModelError> {
    // Joint angles tell people apart better than segment directions: a model of segment
    // directions is checked through the joint-angle model of the same walks kept beside it.
    let judge = model.generator.as_deref().unwrap_or(model);
    let mut warnings = mismatched_walks(judge, walks)?;
    warnings.extend(broad_model(model, background)?);
    if let Some(report) = model.enrollment.as_mut() {
        report.warnings.extend(warnings);
    }
    Ok(())
}

/// Each walk's score against a model trained on the subject's other walks (walks that
/// contributed nothing are skipped); empty with fewer than two contributing walks.
pub fn leave_one_walk_out(
    model: &SubjectModel,
    walks: &[TrainingWalk<'_>],
) -> Result<Vec<(String, f64)>, ModelError> {
    let Some(report) = &model.enrollment else {
        return Ok(Vec::new());
    };
    let pieces = training_pieces(walks, report)?;
    let mut features: Vec<(usize, DMatrix<f64>)> = Vec::with_capacity(pieces.len());
    for (walk, motion) in &pieces {
        let x = walk_features(walks[*walk].skeleton, motion, &model.layout).map_err(|source| {
            ModelError::Features {
                walk: walks[*walk].name.to_string(),
                source,
            }
        })?;
        features.push((*walk, x));
    }
    let contributing: Vec<usize> = (0..walks.len())
        .filter(|i| features.iter().any(|(w, _)| w == i))
        .collect();
    if contributing.len() < 2 {
        return Ok(Vec::new());
    }
    let mut config = model.config.clone();
    config.restarts = 1;
    let mut scores = Vec::with_capacity(contributing.len());
    for &left_out in &contributing {
        let others: Vec<(String, Vec<DMatrix<f64>>)> = contributing
            .iter()
            .filter(|&&i| i != left_out)
            .map(|&i| {
                let own = features
                    .iter()
                    .filter(|(w, _)| *w == i)
                    .map(|(_, x)| x.clone())
                    .collect();
                (walks[i].name.to_string(), own)
            })
            .collect();
        let rest = fit_features(
            &model.subject,
            model.layout.clone(),
            &others,
            &config,
            &|_| {},
        )?;
        let mut frames = Vec::new();
        for (_, x) in features.iter().filter(|(w, _)| *w == left_out) {
            frames.extend(rest.frame_log_likelihoods(x)?);
        }
        scores.push((
            walks[left_out].name.to_string(),
            rest.normalised_score(frames),
        ));
    }
    Ok(scores)
}

fn mismatched_walks(
    model: &SubjectModel,
    walks: &[TrainingWalk<'_>],
) -> Result<Vec<EnrollmentWarning>, ModelError> {
    let scores = leave_one_walk_out(model, walks)?;
    let below: Vec<&(String, f64)> = scores.iter().filter(|(_, s)| *s < MISMATCH_BELOW).collect();
    if scores.len() == 2 {
        // Two walks: when they do not fit each other, neither can be blamed.
        return Ok(if below.len() == 2 {
            vec![EnrollmentWarning {
                code: WarningCode::WalkMismatch,
                message: format!(
                    "the two walks `{}` and `{}` do not fit each other (scores {:.1} and {:.1}, \
                     below {MISMATCH_BELOW}): are both this person's?",
                    scores[0].0, scores[1].0, scores[0].1, scores[1].1
                ),
                sample: None,
            }]
        } else {
            Vec::new()
        });
    }
    Ok(below
        .into_iter()
        .map(|(name, score)| EnrollmentWarning {
            code: WarningCode::WalkMismatch,
            message: format!(
                "`{name}` does not fit this subject's other walks (score {score:.1} against a \
                 model of them, below {MISMATCH_BELOW}): is it another person's walk?"
            ),
            sample: Some(name.clone()),
        })
        .collect())
}

/// The median normalised score of the background walks in the model's layout (`None` if none).
pub fn background_score(
    model: &SubjectModel,
    background: &[BackgroundWalk],
) -> Result<Option<f64>, ModelError> {
    let mut scores = Vec::new();
    for walk in background.iter().filter(|w| w.layout == model.layout) {
        scores.push(model.normalised_score(model.frame_log_likelihoods(&walk.raw)?));
    }
    Ok((!scores.is_empty()).then(|| super::subject_model::median(scores)))
}

fn broad_model(
    model: &SubjectModel,
    background: &[BackgroundWalk],
) -> Result<Option<EnrollmentWarning>, ModelError> {
    let Some(score) = background_score(model, background)? else {
        return Ok(None);
    };
    let above = broad_above(model.layout.kind);
    Ok((score > above).then(|| EnrollmentWarning {
        code: WarningCode::BroadModel,
        message: format!(
            "the model is broad: other people's walks score {score:.1} against it (median of {} \
             background walks; models of steady walking give them below {above}), so it \
             may attract other people's walks; enroll from steady forward walking",
            background
                .iter()
                .filter(|w| w.layout == model.layout)
                .count()
        ),
        sample: None,
    }))
}
