//! The one identification pipeline, for the CLI and the service alike: the probe's features are
//! computed once per layout; [`shortlist_gallery`] prescreens a large gallery's compact models on
//! a few frames ([`super::prescreen`]), screens the best of them with the HMM and keeps the best
//! few (with every model that has no compact form); [`finish`] scores those exactly, normalises
//! the scores and decides. Exact scores, ranking and decision are those of scoring every model
//! whenever the stages' shortlists hold the exact top candidates (measured by `gallery_scale`).

use super::compact::CompactModel;
use super::identify::{Candidate, Identification, IdentifyOptions, decide, rank};
use super::normalisation::{
    RawScore, ScoreNormalisation, T_NORM_COHORT, normalise, shipped_ubms, ubm_ratio, z_norm,
};
use super::prescreen::{PrescreenPolicy, SampledProbe, prescreen_with};
use super::quality::Quality;
use super::screen::{Probe, screen_scores};
use crate::features::{FeatureLayout, extract_features, walk_features};
use crate::mocap::{Motion, Skeleton};
use crate::model::{ModelError, SubjectModel};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// A probe walk and its raw features, computed once per feature layout asked for.
#[derive(Debug, Clone)]
pub struct ProbeFeatures {
    motion: Motion,
    skeleton: Option<Skeleton>,
    features: Vec<(FeatureLayout, Result<DMatrix<f64>, ModelError>)>,
}

impl ProbeFeatures {
    /// The probe, before any feature is computed; without its skeleton it has joint-angle
    /// features only.
    pub fn new(motion: Motion) -> ProbeFeatures {
        ProbeFeatures {
            motion,
            skeleton: None,
            features: Vec::new(),
        }
    }

    /// The probe captured on `skeleton`, which gives it features in every layout.
    pub fn of_walk(skeleton: Skeleton, motion: Motion) -> ProbeFeatures {
        ProbeFeatures {
            motion,
            skeleton: Some(skeleton),
            features: Vec::new(),
        }
    }

    /// The walk.
    pub fn motion(&self) -> &Motion {
        &self.motion
    }

    /// Raw features in `layout` (computed on first request).
    pub fn raw(&mut self, layout: &FeatureLayout) -> &Result<DMatrix<f64>, ModelError> {
        let at = match self.features.iter().position(|(l, _)| l == layout) {
            Some(at) => at,
            None => {
                let raw = match &self.skeleton {
                    Some(skeleton) => walk_features(skeleton, &self.motion, layout),
                    None => extract_features(&self.motion, layout),
                }
                .map_err(|source| ModelError::Features {
                    walk: "probe".into(),
                    source,
                });
                self.features.push((layout.clone(), raw));
                self.features.len() - 1
            }
        };
        &self.features[at].1
    }

    fn computed(&self, layout: &FeatureLayout) -> Option<&Result<DMatrix<f64>, ModelError>> {
        self.features
            .iter()
            .find(|(l, _)| l == layout)
            .map(|(_, raw)| raw)
    }
}

/// How a gallery entry scores: screened in compact form, or only exactly.
#[derive(Debug, Clone, Copy)]
pub enum GalleryEntry<'a> {
    /// Screened first; re-scored exactly if shortlisted.
    Compact(&'a CompactModel),
    /// Scored exactly whenever the gallery is.
    Exact(&'a SubjectModel),
}

/// Models re-scored exactly beyond the `top_k` shown: enough for T-norm's cohort of the best others.
pub const SHORTLIST_EXTRA: usize = T_NORM_COHORT;

/// The gallery entries to score exactly, as indices into `entries`: the `keep` best compact
/// entries by their screened score under `normalisation`, plus every entry without a compact form
/// or that screening could not score. Fails only when no entry could take the probe at all.
/// Under [`ScoreNormalisation::Ubm`] the screens measure frames against the shipped background
/// model of each layout.
pub fn shortlist_gallery(
    entries: &[GalleryEntry<'_>],
    probe: &mut ProbeFeatures,
    keep: usize,
    normalisation: ScoreNormalisation,
) -> Result<Vec<usize>, ModelError> {
    shortlist_gallery_with(
        entries,
        probe,
        keep,
        normalisation,
        &shipped_ubms(),
        &PrescreenPolicy::default(),
    )
}

/// [`shortlist_gallery`] against other background models (one per layout at most), prescreening
/// as `prescreen` says.
pub fn shortlist_gallery_with(
    entries: &[GalleryEntry<'_>],
    probe: &mut ProbeFeatures,
    keep: usize,
    normalisation: ScoreNormalisation,
    backgrounds: &[&SubjectModel],
    prescreen: &PrescreenPolicy,
) -> Result<Vec<usize>, ModelError> {
    let mut exact = Vec::new();
    let mut own: Groups<'_> = Vec::new();
    for (index, entry) in entries.iter().enumerate() {
        match entry {
            GalleryEntry::Exact(_) => exact.push(index),
            GalleryEntry::Compact(compact) => join(&mut own, compact, index),
        }
    }
    // Models of a layout the probe lacks score it with the cross-rig models kept beside them, when
    // the probe has their layout (else they stay, to report why the probe does not fit).
    let mut groups: Groups<'_> = Vec::new();
    let mut readable: Vec<(&FeatureLayout, bool)> = Vec::new();
    for (layout, members) in own {
        if probe.raw(layout).is_ok() {
            merge(&mut groups, layout, members);
            continue;
        }
        let mut alone = Vec::new();
        for (index, compact) in members {
            let beside = compact.cross_rig().filter(|beside| {
                let layout = &**beside.layout();
                match readable.iter().find(|(l, _)| std::ptr::eq(*l, layout)) {
                    Some(&(_, reads)) => reads,
                    None => {
                        let reads = probe.raw(layout).is_ok();
                        readable.push((layout, reads));
                        reads
                    }
                }
            });
            match beside {
                Some(beside) => join(&mut groups, beside, index),
                None => alone.push((index, compact)),
            }
        }
        if !alone.is_empty() {
            merge(&mut groups, layout, alone);
        }
    }
    let mut first_error = None;
    let mut screened: Vec<(f64, usize)> = Vec::new();
    for (layout, members) in groups {
        let raw = match probe.raw(layout) {
            Ok(raw) => raw,
            Err(error) => {
                first_error.get_or_insert_with(|| error.clone());
                continue;
            }
        };
        let (mut members, mut compact): (Vec<usize>, Vec<&CompactModel>) =
            members.into_iter().unzip();
        let ubm_frames = backgrounds
            .iter()
            .find(|ubm| normalisation == ScoreNormalisation::Ubm && ubm.layout == *layout)
            .and_then(|ubm| ubm.frame_log_likelihoods(raw).ok());
        let screen_probe = ubm_frames
            .as_deref()
            .and_then(|frames| Probe::with_background(raw, frames))
            .unwrap_or_else(|| Probe::new(raw));
        if let Some(passed_on) = prescreen.keep(compact.len())
            && let Some(sampled) = SampledProbe::new(raw, ubm_frames.as_deref())
        {
            (members, compact) =
                prescreened(&members, &compact, &sampled, passed_on, normalisation);
        }
        for ((&index, model), score) in members
            .iter()
            .zip(&compact)
            .zip(screen_scores(&compact, &screen_probe))
        {
            match score {
                Some(score) => screened.push((screening_key(model, score, normalisation), index)),
                None => exact.push(index),
            }
        }
    }
    let order = |a: &(f64, usize), b: &(f64, usize)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
    if screened.len() > keep && keep > 0 {
        screened.select_nth_unstable_by(keep - 1, order);
    }
    screened.truncate(keep);
    screened.sort_by(order);
    exact.extend(screened.into_iter().map(|(_, index)| index));
    if exact.is_empty()
        && let Some(error) = first_error
    {
        return Err(error);
    }
    Ok(exact)
}

/// Compact models by layout, each with the index of the gallery entry it scores for.
type Groups<'a> = Vec<(&'a FeatureLayout, Vec<(usize, &'a CompactModel)>)>;

/// Adds `compact` (scoring for entry `index`) to the group of its layout.
fn join<'a>(groups: &mut Groups<'a>, compact: &'a CompactModel, index: usize) {
    let layout = &**compact.layout();
    match groups.iter_mut().find(|(l, _)| same_layout(l, layout)) {
        Some((_, own)) => own.push((index, compact)),
        None => groups.push((layout, vec![(index, compact)])),
    }
}

/// Adds `members` to the group of `layout` (a new one if there is none).
fn merge<'a>(
    groups: &mut Groups<'a>,
    layout: &'a FeatureLayout,
    members: Vec<(usize, &'a CompactModel)>,
) {
    match groups.iter_mut().find(|(l, _)| same_layout(l, layout)) {
        Some((_, own)) => own.extend(members),
        None => groups.push((layout, members)),
    }
}

/// Whether two layouts are one (shared layouts compare by address first).
fn same_layout(a: &FeatureLayout, b: &FeatureLayout) -> bool {
    std::ptr::eq(a, b) || a == b
}

/// The `keep` best of `members` (with their compact models) by the prescreen, plus those it
/// could not score, for the HMM screen to take or pass on.
fn prescreened<'m>(
    members: &[usize],
    compact: &[&'m CompactModel],
    probe: &SampledProbe,
    keep: usize,
    normalisation: ScoreNormalisation,
) -> (Vec<usize>, Vec<&'m CompactModel>) {
    let keys = prescreen_with(compact, probe, |model, median| {
        let reference = (f64::from(median) - model.reference()) / model.dims() as f64;
        screening_key(model, reference, normalisation)
    });
    let mut scored: Vec<(f64, usize)> = Vec::with_capacity(keys.len());
    let mut unscored = Vec::new();
    for (at, key) in keys.into_iter().enumerate() {
        match key {
            Some(key) => scored.push((key, at)),
            None => unscored.push(at),
        }
    }
    let order = |a: &(f64, usize), b: &(f64, usize)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
    if scored.len() > keep && keep > 0 {
        scored.select_nth_unstable_by(keep - 1, order);
    }
    scored.truncate(keep);
    let mut kept: Vec<usize> = scored.into_iter().map(|(_, at)| at).collect();
    kept.extend(unscored);
    kept.sort_unstable();
    (
        kept.iter().map(|&at| members[at]).collect(),
        kept.iter().map(|&at| compact[at]).collect(),
    )
}

/// What the shortlist is ordered by: the screened reference score, Z-normalised for Z-norm and
/// ZT-norm; for the background ratio, the median of the ratios when screening had the background's
/// frames, else the raw median (the background's share is about the same for every model).
fn screening_key(model: &CompactModel, reference: f64, normalisation: ScoreNormalisation) -> f64 {
    match normalisation {
        ScoreNormalisation::ZNorm | ScoreNormalisation::ZtNorm => {
            z_norm(reference, model.cohort_stats().as_ref())
        }
        ScoreNormalisation::Ubm => reference + model.reference() / model.dims().max(1) as f64,
        ScoreNormalisation::Reference | ScoreNormalisation::TNorm => reference,
    }
}

/// Scores `models` exactly, normalises and decides (match when the probe passed the quality gate
/// and the best normalised score reaches the threshold), against the shipped background model of
/// each model's layout.
pub fn finish(
    models: &[&SubjectModel],
    probe: &mut ProbeFeatures,
    quality: Quality,
    options: &IdentifyOptions,
) -> Result<Identification, ModelError> {
    finish_with_backgrounds(models, probe, quality, options, &shipped_ubms())
}

/// [`finish`] against another background model (leave-person-out evaluation).
pub fn finish_with_background(
    models: &[&SubjectModel],
    probe: &mut ProbeFeatures,
    quality: Quality,
    options: &IdentifyOptions,
    background: Option<&SubjectModel>,
) -> Result<Identification, ModelError> {
    finish_with_backgrounds(models, probe, quality, options, background.as_slice())
}

/// [`finish`] against the given background models (one per layout; a model whose layout none
/// has falls back as [`normalise`] says).
pub fn finish_with_backgrounds(
    models: &[&SubjectModel],
    probe: &mut ProbeFeatures,
    quality: Quality,
    options: &IdentifyOptions,
    backgrounds: &[&SubjectModel],
) -> Result<Identification, ModelError> {
    let candidates = if models.is_empty() {
        Vec::new()
    } else {
        score_exactly(models, probe, options.normalisation, backgrounds)?
    };
    Ok(decide(candidates, quality, options))
}

/// The model of `model`'s subject that reads the probe: `model` itself when the probe has its
/// layout, else the cross-rig model kept beside it when the probe has that layout (a walk of
/// another rig); the probe's features in the chosen layout are computed.
fn reading<'m>(model: &'m SubjectModel, probe: &mut ProbeFeatures) -> &'m SubjectModel {
    if probe.raw(&model.layout).is_err()
        && let Some(cross_rig) = model.cross_rig.as_deref()
        && probe.raw(&cross_rig.layout).is_ok()
    {
        return cross_rig;
    }
    model
}

/// Exact normalised scores of the probe under every model whose layout it has (or whose
/// cross-rig model's layout it has), best first;
/// fails only if none can score it. `backgrounds` are the universal background models of
/// [`ScoreNormalisation::Ubm`], one per layout: each model is compared with the one of its own
/// layout, so models of different layouts in one gallery are judged on the same footing.
pub fn score_exactly(
    models: &[&SubjectModel],
    probe: &mut ProbeFeatures,
    normalisation: ScoreNormalisation,
    backgrounds: &[&SubjectModel],
) -> Result<Vec<Candidate>, ModelError> {
    let models: Vec<&SubjectModel> = models.iter().map(|model| reading(model, probe)).collect();
    let models = &models[..];
    let ubms: Vec<&SubjectModel> = match normalisation {
        ScoreNormalisation::Ubm => backgrounds
            .iter()
            .copied()
            .filter(|ubm| models.iter().any(|m| m.layout == ubm.layout))
            .collect(),
        _ => Vec::new(),
    };
    let probe = &*probe;
    let ubm_frames: Vec<(&FeatureLayout, Vec<f64>)> = ubms
        .iter()
        .filter_map(|ubm| {
            let raw = probe.computed(&ubm.layout)?.as_ref().ok()?;
            Some((&ubm.layout, ubm.frame_log_likelihoods(raw).ok()?))
        })
        .collect();
    let scored: Vec<Result<(Candidate, RawScore, &SubjectModel), ModelError>> = models
        .par_iter()
        .map(|model| {
            let raw = match probe.computed(&model.layout) {
                Some(Ok(raw)) => raw,
                Some(Err(error)) => return Err(error.clone()),
                None => return Err(ModelError::NoWalks),
            };
            let frames = model.probe_log_likelihoods(raw)?;
            let count = frames.len().max(1) as f64;
            let log_likelihood: f64 = frames.iter().sum();
            let ubm = ubm_frames
                .iter()
                .find(|(layout, _)| **layout == model.layout)
                .and_then(|(_, ubm)| ubm_ratio(&frames, ubm, model.layout.len()));
            let reference = model.normalised_score(frames);
            Ok((
                Candidate {
                    subject: model.subject.clone(),
                    score: reference,
                    log_likelihood,
                    log_likelihood_per_frame: log_likelihood / count,
                },
                RawScore {
                    reference,
                    ubm_ratio: ubm,
                },
                *model,
            ))
        })
        .collect();
    let mut first_error = None;
    let mut candidates = Vec::with_capacity(scored.len());
    let mut raw = Vec::with_capacity(scored.len());
    let mut stats = Vec::with_capacity(scored.len());
    for result in scored {
        match result {
            Ok((candidate, score, model)) => {
                candidates.push(candidate);
                raw.push(score);
                stats.push(model.cohort.as_ref());
            }
            Err(error) => {
                first_error.get_or_insert(error);
            }
        }
    }
    if candidates.is_empty()
        && let Some(error) = first_error
    {
        return Err(error);
    }
    for (candidate, score) in candidates
        .iter_mut()
        .zip(normalise(&raw, &stats, normalisation))
    {
        candidate.score = score;
    }
    rank(&mut candidates);
    Ok(candidates)
}
