//! Training a subject model from walks: features, normalisation, HMM fit.

use super::config::TrainConfig;
use super::enrollment::EnrollmentReport;
use super::enrollment_plan::{plan_enrollment, training_pieces};
use super::error::ModelError;
use super::subject_model::{Calibration, MODEL_FORMAT_VERSION, SubjectModel, TrainingSummary};
use crate::features::{
    FeatureKind, FeatureLayout, Normalisation, Projection, SegmentRig, segment_layout,
    walk_features,
};
use crate::generation::{GaitStyle, StyleWalk};
use crate::hmm::{CovarianceKind, fit_with_progress};
use crate::mocap::{Motion, Skeleton};
use nalgebra::DMatrix;
use std::borrow::Cow;

/// Why a model of segment directions cannot generate when no joint-angle model could be kept
/// beside it (its walks are on different skeletons).
pub const SEGMENTS_CANNOT_GENERATE: &str = "it was trained on rig-independent segment directions, \
     which do not determine joint angles, and no joint-angle model of its walks could be trained \
     beside it to generate from";

/// Why a model of segment directions has no style of its own.
const GENERATION_BESIDE: &str = "segment directions do not determine joint angles: generation \
     uses the joint-angle model kept beside it";

/// One training walk and the skeleton it was captured with.
#[derive(Debug, Clone, Copy)]
pub struct TrainingWalk<'a> {
    /// A name for reports (e.g. `07_01`).
    pub name: &'a str,
    /// The subject's skeleton.
    pub skeleton: &'a Skeleton,
    /// The walk.
    pub motion: &'a Motion,
}

/// The layout `kind` asks for: the segment layout, checked to be computable on every walk's
/// skeleton, or the joint-angle layout of the first walk, checked to be every walk's.
fn training_layout(
    walks: &[TrainingWalk<'_>],
    kind: FeatureKind,
) -> Result<FeatureLayout, ModelError> {
    let first = walks.first().ok_or(ModelError::NoWalks)?;
    if kind == FeatureKind::Segments {
        for walk in walks {
            SegmentRig::new(walk.skeleton, walk.motion).map_err(|source| ModelError::Features {
                walk: walk.name.to_string(),
                source,
            })?;
        }
        return Ok(segment_layout());
    }
    let layout = FeatureLayout::joint_angles(first.skeleton);
    for walk in walks {
        let own = FeatureLayout::joint_angles(walk.skeleton);
        if own != layout {
            let (missing, extra) = layout.difference(&own);
            return Err(ModelError::Features {
                walk: walk.name.to_string(),
                source: crate::features::FeatureError::LayoutMismatch { missing, extra },
            });
        }
    }
    Ok(layout)
}

/// Raw features of every walk in the layout `kind` asks for (joint angles: the first walk's).
pub fn training_features(
    walks: &[TrainingWalk<'_>],
    kind: FeatureKind,
) -> Result<(FeatureLayout, Vec<DMatrix<f64>>), ModelError> {
    let layout = training_layout(walks, kind)?;
    let features = walks
        .iter()
        .map(|walk| {
            walk_features(walk.skeleton, walk.motion, &layout).map_err(|source| {
                ModelError::Features {
                    walk: walk.name.to_string(),
                    source,
                }
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((layout, features))
}

/// Trains `subject`'s model from raw features already in `layout`.
pub fn train_from_features(
    subject: &str,
    layout: FeatureLayout,
    names: Vec<String>,
    raw: &[DMatrix<f64>],
    config: &TrainConfig,
) -> Result<SubjectModel, ModelError> {
    let walks: Vec<(String, Vec<DMatrix<f64>>)> = names
        .into_iter()
        .zip(raw)
        .map(|(name, x)| (name, vec![x.clone()]))
        .collect();
    let model = fit_features(subject, layout, &walks, config, &|_| {})?;
    // What is stored must pass the checks every model read back will face.
    model.validate()?;
    Ok(model)
}

/// Fits a model to training walks, each given as its stretches' raw features (one HMM sequence
/// per stretch), reporting the HMM fit's progress (0 to 1).
pub(super) fn fit_features(
    subject: &str,
    layout: FeatureLayout,
    walks: &[(String, Vec<DMatrix<f64>>)],
    config: &TrainConfig,
    progress: &dyn Fn(f64),
) -> Result<SubjectModel, ModelError> {
    let names: Vec<String> = walks.iter().map(|(name, _)| name.clone()).collect();
    let raw: Vec<DMatrix<f64>> = walks
        .iter()
        .flat_map(|(_, pieces)| pieces.iter().cloned())
        .collect();
    if raw.is_empty() {
        return Err(ModelError::NoWalks);
    }
    let refs: Vec<&DMatrix<f64>> = raw.iter().collect();
    let normalisation =
        Normalisation::fit(&refs, config.scaling, config.min_scale_deg).map_err(|source| {
            ModelError::Features {
                walk: names.first().cloned().unwrap_or_default(),
                source,
            }
        })?;
    let normalised = raw
        .iter()
        .map(|x| normalisation.apply(x))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|source| ModelError::Features {
            walk: names.first().cloned().unwrap_or_default(),
            source,
        })?;
    let projection = match config.pca_components {
        Some(k) => {
            let refs: Vec<&DMatrix<f64>> = normalised.iter().collect();
            Some(
                Projection::fit(&refs, k).map_err(|source| ModelError::Features {
                    walk: names.first().cloned().unwrap_or_default(),
                    source,
                })?,
            )
        }
        None => None,
    };
    let reduced: Vec<DMatrix<f64>> = match &projection {
        Some(p) => normalised.iter().map(|z| p.project(z)).collect(),
        None => normalised,
    };
    let weights = if config.joint_weighting {
        if matches!(
            config.covariance,
            CovarianceKind::Full | CovarianceKind::Ppca { .. }
        ) {
            return Err(ModelError::Invalid(
                "joint weighting needs diagonal or spherical covariance".into(),
            ));
        }
        if projection.is_some() {
            return Err(ModelError::Invalid(
                "joint weighting applies to joint angles, not to PCA components".into(),
            ));
        }
        let scale = &normalisation.scale;
        Some(scale / (scale.sum() / scale.len() as f64))
    } else {
        None
    };
    let (hmm, fit_report) = fit_with_progress(&reduced, &config.fit_options(), progress)?;
    let mut model = SubjectModel {
        format_version: MODEL_FORMAT_VERSION,
        subject: subject.to_string(),
        layout,
        normalisation,
        projection,
        weights,
        hmm,
        config: config.clone(),
        fit_report,
        calibration: Calibration {
            training_frame_median: Vec::new(),
            reference: 0.0,
        },
        training: TrainingSummary {
            walks: names,
            frames: walks
                .iter()
                .map(|(_, pieces)| pieces.iter().map(DMatrix::nrows).sum())
                .collect(),
        },
        style: None,
        style_error: Some("trained on plain feature matrices".into()),
        rig: None,
        generator: None,
        cross_rig: None,
        enrollment: None,
        cohort: None,
    };
    let medians = walks
        .iter()
        .map(|(_, pieces)| model.training_frame_median(pieces))
        .collect::<Result<Vec<f64>, _>>()?;
    model.calibration = Calibration {
        reference: medians.iter().sum::<f64>() / medians.len() as f64,
        training_frame_median: medians,
    };
    Ok(model)
}

/// Raw features in `layout` of each training stretch.
fn pieces_features(
    walks: &[TrainingWalk<'_>],
    pieces: &[(usize, Cow<'_, Motion>)],
    layout: &FeatureLayout,
) -> Result<Vec<DMatrix<f64>>, ModelError> {
    pieces
        .iter()
        .map(|(walk, motion)| {
            walk_features(walks[*walk].skeleton, motion, layout).map_err(|source| {
                ModelError::Features {
                    walk: walks[*walk].name.to_string(),
                    source,
                }
            })
        })
        .collect()
}

/// The stretches' features grouped by the walk they come from, with the walk's name.
fn grouped_by_walk(
    walks: &[TrainingWalk<'_>],
    pieces: &[(usize, Cow<'_, Motion>)],
    features: &[DMatrix<f64>],
) -> Vec<(String, Vec<DMatrix<f64>>)> {
    let mut grouped: Vec<(String, Vec<DMatrix<f64>>)> = Vec::new();
    let mut owner: Option<usize> = None;
    for ((walk, _), x) in pieces.iter().zip(features) {
        if owner != Some(*walk) {
            grouped.push((walks[*walk].name.to_string(), Vec::new()));
            owner = Some(*walk);
        }
        if let Some((_, group)) = grouped.last_mut() {
            group.push(x.clone());
        }
    }
    grouped
}

/// The model of segment directions kept beside a joint-angle model, fitted to the same stretches
/// of the same walks; `None` when some walk's skeleton lacks a segment (the joint-angle model then
/// scores walks of its own layout only).
fn cross_rig_model(
    subject: &str,
    walks: &[TrainingWalk<'_>],
    pieces: &[(usize, Cow<'_, Motion>)],
    enrollment: &EnrollmentReport,
    config: &TrainConfig,
    progress: &dyn Fn(f64),
) -> Option<SubjectModel> {
    let segments = TrainConfig {
        features: FeatureKind::Segments,
        cross_rig: false,
        ..config.clone()
    };
    let layout = training_layout(walks, FeatureKind::Segments).ok()?;
    let features = pieces_features(walks, pieces, &layout).ok()?;
    let grouped = grouped_by_walk(walks, pieces, &features);
    let mut model = fit_features(subject, layout, &grouped, &segments, progress).ok()?;
    model.enrollment = Some(enrollment.clone());
    model.style_error = Some(SEGMENTS_SCORE_ONLY.to_string());
    Some(model)
}

/// Why the segment model kept beside a joint-angle model has no style: its owner generates.
const SEGMENTS_SCORE_ONLY: &str = "a model of segment directions kept beside a joint-angle model \
     scores walks of other rigs; the joint-angle model generates";

/// Trains `subject`'s model from walks.
pub fn train_subject(
    subject: &str,
    walks: &[TrainingWalk<'_>],
    config: &TrainConfig,
) -> Result<SubjectModel, ModelError> {
    train_subject_with_progress(subject, walks, config, &|_| {})
}

/// [`train_subject`], reporting the fraction done (0 to 1, rising): features, the HMM fit (most
/// of the time), then the generation style. With [`TrainConfig::steady_walking`] the model
/// covers each walk's steady walking only; the model's [`EnrollmentReport`] says what was kept.
pub fn train_subject_with_progress(
    subject: &str,
    walks: &[TrainingWalk<'_>],
    config: &TrainConfig,
    progress: &dyn Fn(f64),
) -> Result<SubjectModel, ModelError> {
    let layout = training_layout(walks, config.features)?;
    let enrollment = plan_enrollment(walks, config);
    let pieces = training_pieces(walks, &enrollment)?;
    let features = pieces_features(walks, &pieces, &layout)?;
    let grouped = grouped_by_walk(walks, &pieces, &features);
    progress(0.05);
    let cross_rig = layout.kind == FeatureKind::JointAngles && config.cross_rig;
    let share = if cross_rig { 0.55 } else { 0.85 };
    let mut model = fit_features(subject, layout, &grouped, config, &|p| {
        progress(0.05 + share * p)
    })?;
    if cross_rig {
        model.cross_rig = cross_rig_model(subject, walks, &pieces, &enrollment, config, &|p| {
            progress(0.6 + 0.3 * p)
        })
        .map(Box::new);
    }
    model.enrollment = Some(enrollment);
    progress(0.9);
    let learnt = if model.layout.kind == FeatureKind::Segments {
        Err(SEGMENTS_CANNOT_GENERATE.to_string())
    } else if model.projection.is_some() {
        Err("generation needs joint-angle features, not PCA components".to_string())
    } else {
        let style_walks: Vec<StyleWalk<'_>> = pieces
            .iter()
            .zip(&features)
            .map(|((walk, motion), x)| (walks[*walk].skeleton, motion.as_ref(), x))
            .collect();
        GaitStyle::learn(
            &model.hmm,
            &model.normalisation,
            &model.layout,
            &style_walks,
        )
        .map_err(|e| e.to_string())
        .and_then(GaitStyle::at_stored_precision)
        .and_then(|style| {
            style
                .validate(model.hmm.n_states(), model.layout.len())
                .map_err(|e| e.to_string())?;
            Ok(style)
        })
    };
    (model.style, model.style_error) = match learnt {
        Ok(style) => (Some(style), None),
        Err(reason) => (None, Some(reason)),
    };
    if model.layout.kind == FeatureKind::Segments {
        // Generation needs joint angles: a model of them on the same walks, kept beside.
        let angles = TrainConfig {
            features: FeatureKind::JointAngles,
            cross_rig: false,
            ..config.clone()
        };
        match train_subject(subject, walks, &angles) {
            Ok(generator) if generator.style.is_some() => {
                model.generator = Some(Box::new(generator));
                model.style_error = Some(GENERATION_BESIDE.to_string());
            }
            Ok(generator) => {
                model.style_error = generator.style_error;
            }
            Err(error) => {
                model.style_error = Some(format!("{SEGMENTS_CANNOT_GENERATE} ({error})"));
            }
        }
    }
    // What is stored must pass the checks every model read back will face.
    model.validate()?;
    progress(1.0);
    Ok(model)
}
