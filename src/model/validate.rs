//! Checks that a subject model is one this build could have trained: consistent shapes, the
//! relations training guarantees (weights summing to the channel count, a calibration that is the
//! mean of its walks' medians and no better than the model's peak density, ...), and every number
//! finite and within plausible bounds. Models read from files or imported bundles are untrusted;
//! what passes here keeps scoring finite and generation bounded.

use super::config::TrainConfig;
use super::error::ModelError;
use super::subject_model::{MODEL_FORMAT_VERSION, SubjectModel};
use crate::features::{FeatureKind, Scaling};
use crate::hmm::{Covariance, CovarianceKind};
use std::collections::HashSet;
use std::fmt::Display;

/// Most feature channels a model may have.
pub const MAX_CHANNELS: usize = 512;
/// Most hidden states a model may have.
pub const MAX_STATES: usize = 64;
/// Largest normalisation mean (degrees).
const MAX_ABS_MEAN_DEG: f64 = 1e4;
/// Range of a normalisation scale (degrees).
const SCALE_RANGE_DEG: (f64, f64) = (1e-3, 1e4);
/// Largest HMM state mean in normalised units.
const MAX_ABS_STATE_MEAN: f64 = 1e3;
/// Range of an HMM variance (normalised units).
const VARIANCE_RANGE: (f64, f64) = (1e-6, 1e4);
/// Range of a full covariance's eigenvalues: joint angles are strongly correlated, so trained
/// full covariances have directions far below the per-channel variance floor (4e-11 seen on CMU).
const EIGENVALUE_RANGE: (f64, f64) = (1e-15, 1e4);
/// Largest PPCA loading.
const MAX_ABS_LOADING: f64 = 1e3;
/// How far below the model's peak per-frame log density its training walks may fit, in nats per
/// unit of joint weight. A Gaussian fitted by maximum likelihood puts its own data about 0.5
/// below its peak (the default CMU models: 0.44 to 0.65; the paper's spherical setting, one variance
/// for every channel, up to 2.6); a reference further down would raise every walk's normalised
/// score, so it is refused.
const MAX_REFERENCE_GAP: f64 = 4.0;
/// Fewest and most cohort walks behind a model's Z-norm statistics.
const MIN_COHORT_WALKS: usize = 2;
const MAX_COHORT_WALKS: usize = 4096;
/// Largest cohort mean magnitude and spread (normalised-score units).
const MAX_ABS_COHORT_SCORE: f64 = 1e4;
use super::subject_model::MIN_COHORT_SD;
/// Longest name in a model (subject, training walk).
const MAX_NAME_CHARS: usize = 256;
/// Most frames of one training walk.
const MAX_WALK_FRAMES: usize = 10_000_000;
/// Most EM iterations or restarts a model may report.
const MAX_ITERATIONS: usize = 1_000_000;

fn bad(field: impl Display, reason: impl Display) -> ModelError {
    ModelError::Invalid(format!("{field}: {reason}"))
}

fn within(field: impl Display, value: f64, lo: f64, hi: f64) -> Result<(), ModelError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(bad(field, format!("{value:?} is outside {lo:?} to {hi:?}")))
    }
}

fn check_name(field: &str, name: &str) -> Result<(), ModelError> {
    if name.chars().count() > MAX_NAME_CHARS || name.chars().any(char::is_control) {
        return Err(bad(
            field,
            format!("at most {MAX_NAME_CHARS} printable characters"),
        ));
    }
    Ok(())
}

/// Largest dimension of a matrix in a model file.
const MAX_MATRIX_DIM: u64 = 1 << 20;

/// Checks every `[data, nrows, ncols]` triple (how nalgebra writes a matrix) in a model file
/// before it is deserialised: dimensions small, and their product the data's length computed
/// without overflow (nalgebra multiplies them unchecked).
pub(crate) fn check_matrix_shapes(value: &serde_json::Value) -> Result<(), ModelError> {
    use serde_json::Value;
    match value {
        Value::Array(items) => {
            if let [Value::Array(data), Value::Number(rows), cols] = items.as_slice()
                && matches!(cols, Value::Number(_) | Value::Null)
            {
                let rows = rows.as_u64();
                let cols = match cols {
                    Value::Null => Some(1),
                    other => other.as_u64(),
                };
                let fits = match (rows, cols) {
                    (Some(r), Some(c)) if r <= MAX_MATRIX_DIM && c <= MAX_MATRIX_DIM => {
                        r.checked_mul(c) == Some(data.len() as u64)
                    }
                    _ => false,
                };
                if !fits {
                    return Err(bad(
                        "matrix",
                        format!(
                            "dimensions {rows:?} x {cols:?} do not fit its {} values",
                            data.len()
                        ),
                    ));
                }
            }
            items.iter().try_for_each(check_matrix_shapes)
        }
        Value::Object(fields) => fields.values().try_for_each(check_matrix_shapes),
        _ => Ok(()),
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

impl SubjectModel {
    /// Checks the model as described in the module docs; the error names the field at fault.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.format_version != MODEL_FORMAT_VERSION {
            return Err(ModelError::UnsupportedVersion {
                found: self.format_version,
                supported: MODEL_FORMAT_VERSION,
            });
        }
        check_name("subject", &self.subject)?;
        self.check_layout()?;
        self.check_normalisation()?;
        self.check_projection()?;
        self.check_hmm()?;
        self.check_weights()?;
        check_config(&self.config, self)?;
        self.check_training()?;
        self.check_calibration()?;
        self.check_cohort()?;
        if let Some(style) = &self.style {
            if self.projection.is_some() {
                return Err(bad("style", "a model of PCA features has no style"));
            }
            style
                .validate(self.hmm.n_states(), self.layout.len())
                .map_err(|e| ModelError::Invalid(e.to_string()))?;
        }
        if let Some(reason) = &self.style_error
            && reason.chars().count() > 2000
        {
            return Err(bad("style_error", "at most 2000 characters"));
        }
        if let Some(rig) = &self.rig {
            self.check_rig(rig)?;
        }
        if let Some(generator) = &self.generator {
            self.check_beside(
                "generator",
                generator,
                FeatureKind::Segments,
                FeatureKind::JointAngles,
            )?;
        }
        if let Some(cross_rig) = &self.cross_rig {
            self.check_beside(
                "cross_rig",
                cross_rig,
                FeatureKind::JointAngles,
                FeatureKind::Segments,
            )?;
        }
        Ok(())
    }

    /// A model kept beside this one in `field` (the cross-rig or the generation model) belongs to
    /// a model of layout kind `owner`, is a sound model of kind `kind` of the same subject, and
    /// keeps no model beside it of its own.
    fn check_beside(
        &self,
        field: &str,
        beside: &SubjectModel,
        owner: FeatureKind,
        kind: FeatureKind,
    ) -> Result<(), ModelError> {
        if self.layout.kind != owner {
            return Err(bad(
                field,
                format!("only models of {} keep one", owner.name()),
            ));
        }
        if beside.layout.kind != kind
            || beside.generator.is_some()
            || beside.cross_rig.is_some()
            || beside.subject != self.subject
        {
            return Err(bad(
                field,
                format!(
                    "must be a model of {} of the same subject with no model beside it",
                    kind.name()
                ),
            ));
        }
        beside.validate().map_err(|e| bad(field, e.to_string()))
    }

    /// A kept rig is a tree in file order (parents first), finite, bounded, and (for a
    /// joint-angle model) has the model's channels.
    fn check_rig(&self, rig: &crate::mocap::Skeleton) -> Result<(), ModelError> {
        const MAX_BONES: usize = 1024;
        if rig.bones.len() > MAX_BONES {
            return Err(bad("rig", format!("more than {MAX_BONES} bones")));
        }
        if rig.topological_order != (0..rig.bones.len()).collect::<Vec<_>>() {
            return Err(bad("rig", "bones must be listed parents first"));
        }
        let finite = |values: &[f64]| values.iter().all(|v| v.is_finite());
        let units = &rig.units;
        let sound_root = finite(&[units.mass, units.length])
            && units.length > 0.0
            && finite(&rig.root.position)
            && finite(&rig.root.orientation)
            && rig.root.order.len() <= 6;
        if !sound_root {
            return Err(bad("rig", "the root or units are not finite"));
        }
        for (index, bone) in rig.bones.iter().enumerate() {
            check_name("rig bone", &bone.name)?;
            let sound = bone.parent.is_none_or(|p| p < index)
                && finite(&bone.direction)
                && finite(&bone.axis)
                && bone.length.is_finite()
                && bone.length >= 0.0
                && bone.dofs.len() <= 7
                && bone.limits.len() <= 7;
            if !sound {
                return Err(bad("rig", format!("bone {index} is not a sound bone")));
            }
        }
        let kind = self.layout.kind;
        if kind == FeatureKind::JointAngles
            && crate::features::FeatureLayout::joint_angles(rig) != self.layout
        {
            return Err(bad("rig", "its joint angles are not the model's channels"));
        }
        Ok(())
    }

    fn check_layout(&self) -> Result<(), ModelError> {
        let d = self.layout.len();
        if !(1..=MAX_CHANNELS).contains(&d) {
            return Err(bad(
                "layout",
                format!("{d} channels; 1 to {MAX_CHANNELS} are allowed"),
            ));
        }
        let mut seen = HashSet::with_capacity(d);
        for (c, channel) in self.layout.channels.iter().enumerate() {
            let name = &channel.bone;
            if name.is_empty() || name.len() > 64 || !name.bytes().all(|b| b.is_ascii_graphic()) {
                return Err(bad(
                    format!("layout.channels[{c}]"),
                    "bone names are 1 to 64 printable ASCII characters",
                ));
            }
            if !seen.insert(channel) {
                return Err(bad(
                    format!("layout.channels[{c}]"),
                    format!("{channel} appears twice"),
                ));
            }
        }
        Ok(())
    }

    fn check_normalisation(&self) -> Result<(), ModelError> {
        let d = self.layout.len();
        let n = &self.normalisation;
        if n.mean.len() != d || n.scale.len() != d {
            return Err(bad(
                "normalisation",
                format!(
                    "{} means and {} scales for {d} channels",
                    n.mean.len(),
                    n.scale.len()
                ),
            ));
        }
        for (c, &mean) in n.mean.iter().enumerate() {
            within(
                format!("normalisation.mean[{c}]"),
                mean,
                -MAX_ABS_MEAN_DEG,
                MAX_ABS_MEAN_DEG,
            )?;
        }
        let floor = match n.scaling {
            Scaling::None => 1.0,
            Scaling::Global | Scaling::PerChannel => self.config.min_scale_deg * (1.0 - 1e-9),
        };
        let (lo, hi) = SCALE_RANGE_DEG;
        for (c, &scale) in n.scale.iter().enumerate() {
            let field = format!("normalisation.scale[{c}]");
            within(&field, scale, lo.max(floor.min(hi)), hi)?;
            let same = match n.scaling {
                Scaling::None => scale == 1.0,
                Scaling::Global => scale == n.scale[0],
                Scaling::PerChannel => true,
            };
            if !same {
                return Err(bad(
                    field,
                    format!("does not fit `{:?}` scaling", n.scaling),
                ));
            }
        }
        Ok(())
    }

    fn check_projection(&self) -> Result<(), ModelError> {
        let Some(p) = &self.projection else {
            return Ok(());
        };
        let d = self.layout.len();
        let k = p.components.ncols();
        if p.components.nrows() != d || k == 0 || k >= d {
            return Err(bad(
                "projection.components",
                format!(
                    "{}x{k}, expected {d}x(1 to {})",
                    p.components.nrows(),
                    d - 1
                ),
            ));
        }
        if !p.components.iter().all(|v| v.is_finite()) {
            return Err(bad("projection.components", "a non-finite entry"));
        }
        let gram = p.components.transpose() * &p.components;
        for i in 0..k {
            for j in 0..k {
                let expected = if i == j { 1.0 } else { 0.0 };
                if (gram[(i, j)] - expected).abs() > 1e-6 {
                    return Err(bad(
                        "projection.components",
                        "the directions are not orthonormal",
                    ));
                }
            }
        }
        within(
            "projection.residual_variance",
            p.residual_variance,
            1e-12,
            VARIANCE_RANGE.1,
        )?;
        within("projection.explained", p.explained, 0.0, 1.0)
    }

    fn check_hmm(&self) -> Result<(), ModelError> {
        let hmm = &self.hmm;
        let s = hmm.n_states();
        if !(1..=MAX_STATES).contains(&s) {
            return Err(bad(
                "hmm",
                format!("{s} states; 1 to {MAX_STATES} are allowed"),
            ));
        }
        let features = self
            .projection
            .as_ref()
            .map_or(self.layout.len(), |p| p.dims());
        if hmm.n_features() != features {
            return Err(bad(
                "hmm",
                format!(
                    "{} features, the layout and projection give {features}",
                    hmm.n_features()
                ),
            ));
        }
        for (i, &mean) in hmm.means().iter().enumerate() {
            within(
                format!("hmm.means[{}][{}]", i / features, i % features),
                mean,
                -MAX_ABS_STATE_MEAN,
                MAX_ABS_STATE_MEAN,
            )?;
        }
        let (lo, hi) = VARIANCE_RANGE;
        for state in 0..s {
            let field = format!("hmm.covariances[{state}]");
            match hmm.covariance_params(state) {
                Covariance::Spherical(v) => within(&field, *v, lo, hi)?,
                Covariance::Diagonal(v) => {
                    for &x in v.iter() {
                        within(&field, x, lo, hi)?;
                    }
                }
                Covariance::Ppca { w, noise_var } => {
                    within(&field, *noise_var, lo, hi)?;
                    for &x in w.iter() {
                        within(&field, x, -MAX_ABS_LOADING, MAX_ABS_LOADING)?;
                    }
                }
                Covariance::Full(matrix) => {
                    let eigen = nalgebra::SymmetricEigen::new(matrix.clone());
                    let (lo, hi) = EIGENVALUE_RANGE;
                    for &x in eigen.eigenvalues.iter() {
                        within(format!("{field} (eigenvalue)"), x, lo, hi)?;
                    }
                }
            }
            let dense = hmm.covariance(state);
            for i in 0..features {
                within(&field, dense[(i, i)], lo, hi)?;
            }
        }
        Ok(())
    }

    fn check_weights(&self) -> Result<(), ModelError> {
        let Some(weights) = &self.weights else {
            return Ok(());
        };
        let d = self.layout.len();
        if weights.len() != d {
            return Err(bad(
                "weights",
                format!("{} weights for {d} channels", weights.len()),
            ));
        }
        if self.projection.is_some()
            || matches!(
                self.hmm.covariance_kind(),
                CovarianceKind::Full | CovarianceKind::Ppca { .. }
            )
        {
            return Err(bad(
                "weights",
                "joint weights need diagonal or spherical covariance on joint angles",
            ));
        }
        for (c, &w) in weights.iter().enumerate() {
            within(format!("weights[{c}]"), w, 1e-6, d as f64)?;
        }
        let sum: f64 = weights.iter().sum();
        if (sum - d as f64).abs() > 1e-6 * d as f64 {
            return Err(bad(
                "weights",
                format!("they sum to {sum}; training makes them sum to {d}"),
            ));
        }
        Ok(())
    }

    fn check_training(&self) -> Result<(), ModelError> {
        let t = &self.training;
        if t.walks.is_empty() || t.walks.len() != t.frames.len() {
            return Err(bad(
                "training",
                format!(
                    "{} walk names and {} frame counts",
                    t.walks.len(),
                    t.frames.len()
                ),
            ));
        }
        for (i, (name, &frames)) in t.walks.iter().zip(&t.frames).enumerate() {
            check_name(&format!("training.walks[{i}]"), name)?;
            if !(1..=MAX_WALK_FRAMES).contains(&frames) {
                return Err(bad(
                    format!("training.frames[{i}]"),
                    format!("{frames} frames; 1 to {MAX_WALK_FRAMES} are allowed"),
                ));
            }
        }
        let report = &self.fit_report;
        let sequences = match &self.enrollment {
            Some(enrollment) => {
                enrollment.validate()?;
                let contributing = enrollment
                    .samples
                    .iter()
                    .filter(|s| !s.kept.is_empty())
                    .count();
                if contributing != t.walks.len()
                    || enrollment.kept_frames() != t.frames.iter().sum::<usize>()
                {
                    return Err(bad(
                        "enrollment",
                        "its kept frames differ from the training walks",
                    ));
                }
                enrollment.kept_ranges()
            }
            None => t.walks.len(),
        };
        if report.n_sequences != sequences || report.n_frames != t.frames.iter().sum::<usize>() {
            return Err(bad(
                "fit_report",
                "its sequence and frame counts differ from the training walks",
            ));
        }
        if report.state_occupancy.len() != self.hmm.n_states()
            || report.iterations > MAX_ITERATIONS
            || report.restarts.len() > MAX_ITERATIONS
            || report.log_likelihood_history.len() > MAX_ITERATIONS
        {
            return Err(bad("fit_report", "its sizes do not fit the model"));
        }
        Ok(())
    }

    /// The highest per-frame log density the model can give any walk (raw-angle scale): the
    /// peak of its best state's (weighted) Gaussian, with the normalisation's Jacobian and the
    /// PCA residual's peak.
    pub fn peak_log_density(&self) -> f64 {
        let hmm = &self.hmm;
        let d = hmm.n_features();
        let ln_2pi = (2.0 * std::f64::consts::PI).ln();
        let weight = |i: usize| self.weights.as_ref().map_or(1.0, |w| w[i]);
        let best = (0..hmm.n_states())
            .map(|state| match hmm.covariance_params(state) {
                Covariance::Spherical(v) => {
                    (0..d).map(|i| -0.5 * weight(i) * (ln_2pi + v.ln())).sum()
                }
                Covariance::Diagonal(v) => (0..d)
                    .map(|i| -0.5 * weight(i) * (ln_2pi + v[i].ln()))
                    .sum(),
                _ => match nalgebra::Cholesky::new(hmm.covariance(state)) {
                    Some(c) => {
                        let log_det: f64 = c.l().diagonal().iter().map(|l| 2.0 * l.ln()).sum();
                        -0.5 * (d as f64 * ln_2pi + log_det)
                    }
                    None => f64::INFINITY,
                },
            })
            .fold(f64::NEG_INFINITY, f64::max);
        let residual = self.projection.as_ref().map_or(0.0, |p| {
            let free = (self.layout.len() - p.dims()) as f64;
            -0.5 * free * (ln_2pi + p.residual_variance.ln())
        });
        best + residual + self.normalisation.log_jacobian_per_frame()
    }

    fn check_calibration(&self) -> Result<(), ModelError> {
        let c = &self.calibration;
        if c.training_frame_median.len() != self.training.walks.len() {
            return Err(bad(
                "calibration.training_frame_median",
                format!(
                    "{} medians for {} training walks",
                    c.training_frame_median.len(),
                    self.training.walks.len()
                ),
            ));
        }
        let peak = self.peak_log_density();
        let total_weight = self
            .weights
            .as_ref()
            .map_or(self.layout.len() as f64, |w| w.sum());
        let lowest = peak - MAX_REFERENCE_GAP * total_weight;
        let highest = peak + 1e-6 * peak.abs().max(1.0);
        for (i, &median) in c.training_frame_median.iter().enumerate() {
            within(
                format!("calibration.training_frame_median[{i}]"),
                median,
                f64::MIN,
                highest,
            )?;
        }
        let mean =
            c.training_frame_median.iter().sum::<f64>() / c.training_frame_median.len() as f64;
        if !close(c.reference, mean) {
            return Err(bad(
                "calibration.reference",
                format!(
                    "{} is not the mean of the training walks' medians ({mean})",
                    c.reference
                ),
            ));
        }
        within("calibration.reference", c.reference, lowest, highest).map_err(|_| {
            bad(
                "calibration.reference",
                format!(
                    "{} must lie within {MAX_REFERENCE_GAP} nats per channel below the model's \
                     peak density {peak:.3}",
                    c.reference
                ),
            )
        })
    }
}

impl SubjectModel {
    /// Cohort statistics: enough walks, a spread within bounds, and a mean no higher than any
    /// walk can score (the model's peak density against its reference).
    fn check_cohort(&self) -> Result<(), ModelError> {
        let Some(stats) = &self.cohort else {
            return Ok(());
        };
        if !(MIN_COHORT_WALKS..=MAX_COHORT_WALKS).contains(&stats.walks) {
            return Err(bad(
                "cohort.walks",
                format!(
                    "{} is outside {MIN_COHORT_WALKS} to {MAX_COHORT_WALKS}",
                    stats.walks
                ),
            ));
        }
        let highest = (self.peak_log_density() - self.calibration.reference)
            / self.layout.len().max(1) as f64;
        within(
            "cohort.mean",
            stats.mean,
            -MAX_ABS_COHORT_SCORE,
            highest + 1e-9,
        )?;
        within("cohort.sd", stats.sd, MIN_COHORT_SD, MAX_ABS_COHORT_SCORE)
    }
}

fn check_config(config: &TrainConfig, model: &SubjectModel) -> Result<(), ModelError> {
    let hmm = &model.hmm;
    if config.n_states != hmm.n_states()
        || config.covariance != hmm.covariance_kind()
        || config.topology != hmm.topology()
    {
        return Err(bad(
            "config",
            "its states, covariance or topology differ from the HMM's",
        ));
    }
    if config.pca_components != model.projection.as_ref().map(|p| p.dims()) {
        return Err(bad("config.pca_components", "differs from the projection"));
    }
    if config.joint_weighting != model.weights.is_some() {
        return Err(bad("config.joint_weighting", "differs from the weights"));
    }
    within("config.min_scale_deg", config.min_scale_deg, 1e-3, 1e3)?;
    within("config.variance_floor", config.variance_floor, 0.0, 1.0)?;
    within("config.tol", config.tol, 0.0, 1.0)?;
    if !(1..=MAX_ITERATIONS).contains(&config.restarts) || config.max_iter > MAX_ITERATIONS {
        return Err(bad("config", "restarts or max_iter out of range"));
    }
    if config.scaling != model.normalisation.scaling {
        return Err(bad("config.scaling", "differs from the normalisation"));
    }
    Ok(())
}
