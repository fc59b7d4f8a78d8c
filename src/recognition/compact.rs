//! Compact single-precision copies of subject models, for screening large galleries.
//!
//! A diagonal (or spherical) model's normalisation, joint weights and log-Jacobian fold into
//! per-state means, half-precisions and constants on the raw joint-angle scale, so the emission
//! log density of a raw frame `x` in state `k` is `c_k − Σ_d h_kd (x_d − m_kd)²`. Stored as one
//! `f32` slab that ends with the value each channel is scored at when frozen in a probe (2.2 kB in
//! memory for 4 states × 56 channels, a sixth of the full model), it scores a walk to within about
//! 1e-4 of the exact normalised score where a model fits (the error grows to about 0.5 % of the
//! score for a model that fits terribly); the exact `f64` model re-scores whatever is shown or
//! decided on.

use crate::features::FeatureLayout;
use crate::hmm::Covariance;
use crate::model::{CohortStats, MIN_COHORT_SD, SubjectModel};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Most states a compact model handles (the screening kernels are unrolled per state count).
pub const MAX_COMPACT_STATES: usize = 8;

/// Bytes written since models carry the compact form of their cross-rig model; [`MAGIC_V3`] bytes
/// (without it), [`MAGIC_V2`] bytes (without where frozen channels are scored either) and
/// [`MAGIC_V1`] bytes (without cohort statistics either) still read.
const MAGIC: &[u8; 4] = b"GKC4";
const MAGIC_V3: &[u8; 4] = b"GKC3";
const MAGIC_V2: &[u8; 4] = b"GKC2";
const MAGIC_V1: &[u8; 4] = b"GKC1";

/// A subject model reduced to what scoring needs, in `f32`.
#[derive(Debug, Clone)]
pub struct CompactModel {
    layout: Arc<FeatureLayout>,
    /// At most [`MAX_COMPACT_STATES`]; the counts are kept small because a gallery holds a
    /// million of these headers.
    states: u8,
    dims: u32,
    reference: f64,
    /// The model's Z-norm statistics (mean, sd); NaN without them.
    cohort: [f64; 2],
    /// `means (states × dims) | half_precisions (states × dims) | constants (states) |
    /// start (states) | transitions (states × states, row = from) | frozen_at (dims)`: one
    /// allocation, read front to back. `frozen_at` is, per channel, the raw value a channel
    /// frozen in the probe is scored at, as [`SubjectModel::thaw`] does: the model's mean pose
    /// where it saw the channel move, NaN where the probe's own value is kept; absent for bytes
    /// written before (frozen channels keep theirs).
    slab: Box<[f32]>,
    /// The compact form of the model of segment directions kept beside a joint-angle model, which
    /// screens walks of other rigs.
    cross_rig: Option<Box<CompactModel>>,
}

impl PartialEq for CompactModel {
    /// Equal values (NaN where frozen channels keep the probe's value equals NaN).
    fn eq(&self, other: &CompactModel) -> bool {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        self.layout == other.layout
            && self.states == other.states
            && self.dims == other.dims
            && self.reference == other.reference
            && self.cohort.map(f64::to_bits) == other.cohort.map(f64::to_bits)
            && bits(&self.slab) == bits(&other.slab)
            && self.cross_rig == other.cross_rig
    }
}

/// Shared feature layouts: models with equal layouts hold one copy, and bytes are parsed once.
#[derive(Debug, Default)]
pub struct Layouts {
    known: Mutex<KnownLayouts>,
}

/// Layouts seen so far.
#[derive(Debug, Default)]
struct KnownLayouts {
    /// Every layout, by its JSON.
    by_json: HashMap<Vec<u8>, Arc<FeatureLayout>>,
    /// The last [`RECENT_LAYOUTS`] layouts looked up, compared byte for byte before any hashing:
    /// a gallery's models share one or two layouts, and hashing a layout's JSON (about 1.7 KB)
    /// for every model took 8% of the CPU of a 100,000-subject start.
    recent: Vec<(Vec<u8>, Arc<FeatureLayout>)>,
}

/// Layouts [`KnownLayouts::recent`] keeps.
const RECENT_LAYOUTS: usize = 4;

impl KnownLayouts {
    fn get(&mut self, json: &[u8]) -> Option<Arc<FeatureLayout>> {
        if let Some((_, layout)) = self.recent.iter().find(|(bytes, _)| bytes == json) {
            return Some(Arc::clone(layout));
        }
        let layout = Arc::clone(self.by_json.get(json)?);
        self.remember(json, &layout);
        Some(layout)
    }

    fn insert(&mut self, json: &[u8], layout: &Arc<FeatureLayout>) {
        self.by_json.insert(json.to_vec(), Arc::clone(layout));
        self.remember(json, layout);
    }

    fn remember(&mut self, json: &[u8], layout: &Arc<FeatureLayout>) {
        if self.recent.len() == RECENT_LAYOUTS {
            self.recent.remove(0);
        }
        self.recent.push((json.to_vec(), Arc::clone(layout)));
    }
}

impl Layouts {
    /// The shared copy of `layout`.
    pub fn intern(&self, layout: &FeatureLayout) -> Arc<FeatureLayout> {
        let json = serde_json::to_vec(layout).unwrap_or_default();
        let mut known = self.known.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(shared) = known.get(&json) {
            return shared;
        }
        let shared = Arc::new(layout.clone());
        known.insert(&json, &shared);
        shared
    }

    fn parse(&self, json: &[u8]) -> Result<Arc<FeatureLayout>, CompactError> {
        let mut known = self.known.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(shared) = known.get(json) {
            return Ok(shared);
        }
        let layout: FeatureLayout =
            serde_json::from_slice(json).map_err(|e| CompactError(format!("layout: {e}")))?;
        let shared = Arc::new(layout);
        known.insert(json, &shared);
        Ok(shared)
    }
}

/// Why bytes are not a compact model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("compact model bytes are invalid: {0}")]
pub struct CompactError(String);

impl CompactModel {
    /// The compact form of `model` with that of the cross-rig model kept beside it (when that
    /// one has a compact form), their layouts shared through `layouts`; `None` as for
    /// [`CompactModel::from_model`].
    pub fn of_model(model: &SubjectModel, layouts: &Layouts) -> Option<CompactModel> {
        let mut compact = CompactModel::from_model(model, layouts.intern(&model.layout))?;
        compact.attach_cross_rig(model, layouts);
        Some(compact)
    }

    /// Adds the compact form of the cross-rig model kept beside `model` (this model's full form),
    /// when it has one. Galleries built in bulk attach them after building every model's own
    /// form, so that the forms every probe screens lie together in memory.
    pub fn attach_cross_rig(&mut self, model: &SubjectModel, layouts: &Layouts) {
        self.cross_rig = model
            .cross_rig
            .as_deref()
            .and_then(|beside| CompactModel::from_model(beside, layouts.intern(&beside.layout)))
            .map(Box::new);
    }

    /// The compact form of `model` alone (without its cross-rig model), or `None` when it
    /// cannot have one (full or PPCA covariance, PCA features, or more than
    /// [`MAX_COMPACT_STATES`] states): such models are scored exactly.
    pub fn from_model(model: &SubjectModel, layout: Arc<FeatureLayout>) -> Option<CompactModel> {
        let hmm = &model.hmm;
        let (states, dims) = (hmm.n_states(), hmm.n_features());
        if model.projection.is_some()
            || states == 0
            || states > MAX_COMPACT_STATES
            || dims != model.layout.len()
            || *layout != model.layout
        {
            return None;
        }
        let ln_2pi = (2.0 * std::f64::consts::PI).ln();
        let jacobian = model.normalisation.log_jacobian_per_frame();
        let (centre, scale) = (&model.normalisation.mean, &model.normalisation.scale);
        let weight = |d: usize| model.weights.as_ref().map_or(1.0, |w| w[d]);
        let mut slab = vec![0.0f32; Self::slab_len(states, dims)];
        let (means, rest) = slab.split_at_mut(states * dims);
        let (halves, rest) = rest.split_at_mut(states * dims);
        let (constants, rest) = rest.split_at_mut(states);
        let (start, transitions) = rest.split_at_mut(states);
        for k in 0..states {
            let variance = |d: usize| match hmm.covariance_params(k) {
                Covariance::Spherical(v) => Some(*v),
                Covariance::Diagonal(v) => Some(v[d]),
                _ => None,
            };
            let mut constant = jacobian;
            for d in 0..dims {
                let v = variance(d)?;
                let w = weight(d);
                means[k * dims + d] = (centre[d] + scale[d] * hmm.means()[(d, k)]) as f32;
                halves[k * dims + d] = (0.5 * w / (scale[d] * scale[d] * v)) as f32;
                constant -= 0.5 * w * (ln_2pi + v.ln());
            }
            constants[k] = constant as f32;
            start[k] = hmm.startprob()[k] as f32;
            for j in 0..states {
                transitions[k * states + j] = hmm.transmat()[(k, j)] as f32;
            }
        }
        if slab.iter().any(|v| !v.is_finite()) {
            return None;
        }
        slab.reserve_exact(dims);
        slab.extend((0..dims).map(|d| {
            if model.moves(d) {
                centre[d] as f32
            } else {
                f32::NAN
            }
        }));
        Some(CompactModel {
            layout,
            states: u8::try_from(states).ok()?,
            dims: u32::try_from(dims).ok()?,
            reference: model.calibration.reference,
            cohort: model
                .cohort
                .as_ref()
                .map_or([f64::NAN; 2], |c| [c.mean, c.sd]),
            slab: slab.into_boxed_slice(),
            cross_rig: None,
        })
    }

    fn slab_len(states: usize, dims: usize) -> usize {
        2 * states * dims + 2 * states + states * states
    }

    /// The feature layout the model expects.
    pub fn layout(&self) -> &Arc<FeatureLayout> {
        &self.layout
    }

    /// Hidden states.
    pub fn states(&self) -> usize {
        usize::from(self.states)
    }

    /// Feature channels.
    pub fn dims(&self) -> usize {
        self.dims as usize
    }

    /// The calibration reference of the normalised score.
    pub fn reference(&self) -> f64 {
        self.reference
    }

    /// The compact form of the cross-rig model kept beside this one, when there is one.
    pub fn cross_rig(&self) -> Option<&CompactModel> {
        self.cross_rig.as_deref()
    }

    /// The model's Z-norm statistics, when it has them.
    pub fn cohort_stats(&self) -> Option<CohortStats> {
        let [mean, sd] = self.cohort;
        (!sd.is_nan()).then_some(CohortStats { mean, sd, walks: 2 })
    }

    /// Per-state means on the raw scale (`states × dims`, state-major).
    pub(super) fn means(&self) -> &[f32] {
        &self.slab[..self.states() * self.dims()]
    }

    /// Per-state `h_kd = w_d / (2 s_d² v_kd)`.
    pub(super) fn half_precisions(&self) -> &[f32] {
        &self.slab[self.states() * self.dims()..2 * self.states() * self.dims()]
    }

    /// Per-state constants (log normaliser, weights and log-Jacobian folded in).
    pub(super) fn constants(&self) -> &[f32] {
        let at = 2 * self.states() * self.dims();
        &self.slab[at..at + self.states()]
    }

    /// Start probabilities.
    pub(super) fn start(&self) -> &[f32] {
        let at = 2 * self.states() * self.dims() + self.states();
        &self.slab[at..at + self.states()]
    }

    /// Transition probabilities, row = from.
    pub(super) fn transitions(&self) -> &[f32] {
        let at = 2 * self.states() * self.dims() + 2 * self.states();
        &self.slab[at..at + self.states() * self.states()]
    }

    /// Per channel, where the channel is scored when frozen in the probe (NaN: at the probe's
    /// value); empty for bytes written before.
    fn frozen_at(&self) -> &[f32] {
        &self.slab[Self::slab_len(self.states(), self.dims())..]
    }

    /// The per-state constants with the probe's frozen channels (channel, value) scored where
    /// the exact model scores them: for each channel the model saw move, the state's term at the
    /// probe's value is added back and its term at the model's mean pose taken off, so the
    /// emission kernels, which sum every channel at the probe's value, agree with the thawed probe.
    pub(super) fn constants_thawed(&self, frozen: &[(usize, f32)]) -> [f32; MAX_COMPACT_STATES] {
        let mut out = [0.0f32; MAX_COMPACT_STATES];
        out[..self.states()].copy_from_slice(self.constants());
        let (means, halves) = (self.means(), self.half_precisions());
        for &(d, x) in frozen {
            let Some(&at) = self.frozen_at().get(d) else {
                continue;
            };
            if at.is_nan() {
                continue;
            }
            for (k, constant) in out[..self.states()].iter_mut().enumerate() {
                let (m, h) = (
                    f64::from(means[k * self.dims() + d]),
                    f64::from(halves[k * self.dims() + d]),
                );
                let shift = h * ((f64::from(x) - m).powi(2) - (f64::from(at) - m).powi(2));
                *constant = (f64::from(*constant) + shift) as f32;
            }
        }
        out
    }

    /// Asks the CPU to start loading what scoring this model reads (its slab), so that a kernel
    /// can fetch the next model while it scores this one.
    #[inline(always)]
    pub(super) fn prefetch(&self) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            const LINE: usize = 64 / std::mem::size_of::<f32>();
            for at in (0..self.slab.len()).step_by(LINE) {
                // SAFETY: a prefetch only hints; `at` is inside the slab.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(self.slab.as_ptr().add(at).cast()) };
            }
        }
    }

    /// Bytes in memory, slab and header (the cross-rig form's included).
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.slab.len() * 4
            + self.cross_rig.as_ref().map_or(0, |c| c.memory_bytes())
    }

    /// The storable form: magic, state and channel counts, reference, cohort mean and spread (NaN
    /// without statistics), the layout as JSON (length first), the slab, then where frozen
    /// channels are scored (one value per channel, NaN for the probe's own), then the cross-rig
    /// form's bytes (length first, 0 without one); little endian.
    pub fn to_bytes(&self) -> Vec<u8> {
        let layout = serde_json::to_vec(&*self.layout).unwrap_or_default();
        let mut out = Vec::with_capacity(24 + layout.len() + self.slab.len() * 4);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&u32::from(self.states).to_le_bytes());
        out.extend_from_slice(&self.dims.to_le_bytes());
        out.extend_from_slice(&self.reference.to_le_bytes());
        let [mean, sd] = self.cohort;
        out.extend_from_slice(&mean.to_le_bytes());
        out.extend_from_slice(&sd.to_le_bytes());
        out.extend_from_slice(&(layout.len() as u32).to_le_bytes());
        out.extend_from_slice(&layout);
        let (own, frozen_at) = self
            .slab
            .split_at(Self::slab_len(self.states(), self.dims()));
        let unknown;
        let frozen_at = if frozen_at.len() == self.dims() {
            frozen_at
        } else {
            unknown = vec![f32::NAN; self.dims()];
            &unknown
        };
        for value in own.iter().chain(frozen_at) {
            out.extend_from_slice(&value.to_le_bytes());
        }
        let cross_rig = self
            .cross_rig
            .as_ref()
            .map(|c| c.to_bytes())
            .unwrap_or_default();
        out.extend_from_slice(&(cross_rig.len() as u32).to_le_bytes());
        out.extend_from_slice(&cross_rig);
        out
    }

    /// Reads [`CompactModel::to_bytes`] output, sharing its layout through `layouts`.
    pub fn from_bytes(bytes: &[u8], layouts: &Layouts) -> Result<CompactModel, CompactError> {
        CompactModel::with_parsed_cross_rig(CompactModel::parse_own(bytes, layouts), layouts)
    }

    /// Reads many models' bytes as [`CompactModel::from_bytes`] does, every model's own form
    /// first and then the cross-rig forms, so that the forms every probe screens lie together in
    /// memory (interleaved with the cross-rig forms, screening took about 30% more CPU).
    pub fn from_bytes_batch<'b>(
        bytes: impl IntoIterator<Item = &'b [u8]>,
        layouts: &Layouts,
    ) -> Vec<Result<CompactModel, CompactError>> {
        let own: Vec<_> = bytes
            .into_iter()
            .map(|bytes| CompactModel::parse_own(bytes, layouts))
            .collect();
        own.into_iter()
            .map(|parsed| CompactModel::with_parsed_cross_rig(parsed, layouts))
            .collect()
    }

    /// A model's own form with its cross-rig form read from the bytes [`CompactModel::parse_own`]
    /// left over (none when empty); a cross-rig form must keep none of its own.
    fn with_parsed_cross_rig(
        parsed: Result<(CompactModel, &[u8]), CompactError>,
        layouts: &Layouts,
    ) -> Result<CompactModel, CompactError> {
        let (mut own, beside) = parsed?;
        if !beside.is_empty() {
            let (cross_rig, deeper) = CompactModel::parse_own(beside, layouts)?;
            if !deeper.is_empty() {
                return Err(CompactError(
                    "a cross-rig form keeps no cross-rig form of its own".into(),
                ));
            }
            own.cross_rig = Some(Box::new(cross_rig));
        }
        Ok(own)
    }

    /// The model's own form in `bytes` (without its cross-rig form), and the bytes of its
    /// cross-rig form (empty without one).
    fn parse_own<'b>(
        bytes: &'b [u8],
        layouts: &Layouts,
    ) -> Result<(CompactModel, &'b [u8]), CompactError> {
        let fail = |why: &str| CompactError(why.to_string());
        let word = |at: usize| -> Result<u32, CompactError> {
            bytes
                .get(at..at + 4)
                .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .ok_or_else(|| fail("truncated header"))
        };
        let float = |at: usize| -> Result<f64, CompactError> {
            bytes
                .get(at..at + 8)
                .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
                .ok_or_else(|| fail("truncated header"))
        };
        let (with_cohort, with_frozen, with_cross_rig) = match bytes.get(..4) {
            Some(magic) if magic == MAGIC => (true, true, true),
            Some(magic) if magic == MAGIC_V3 => (true, true, false),
            Some(magic) if magic == MAGIC_V2 => (true, false, false),
            Some(magic) if magic == MAGIC_V1 => (false, false, false),
            _ => return Err(fail("missing header")),
        };
        let (states, dims) = (word(4)? as usize, word(8)? as usize);
        let reference = float(12)?;
        let (cohort, at) = if with_cohort {
            let (mean, sd) = (float(20)?, float(28)?);
            let cohort = match (mean.is_nan(), sd.is_nan()) {
                (true, true) => None,
                _ if mean.is_finite()
                    && mean.abs() <= 1e4
                    && (MIN_COHORT_SD..=1e4).contains(&sd) =>
                {
                    Some((mean, sd))
                }
                _ => return Err(fail("cohort statistics out of range")),
            };
            (cohort, 36)
        } else {
            (None, 20)
        };
        let layout_len = word(at)? as usize;
        let body_at = at + 4 + layout_len;
        let layout_json = bytes
            .get(at + 4..body_at)
            .ok_or_else(|| fail("truncated layout"))?;
        let layout = layouts.parse(layout_json)?;
        if states == 0 || states > MAX_COMPACT_STATES || dims != layout.len() {
            return Err(fail("state or channel count out of range"));
        }
        let body = &bytes[body_at..];
        let slab_bytes = Self::slab_len(states, dims) * 4;
        let frozen_bytes = if with_frozen { dims * 4 } else { 0 };
        let own_bytes = slab_bytes + frozen_bytes;
        let beside = if with_cross_rig {
            let len = body
                .get(own_bytes..own_bytes + 4)
                .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
                .ok_or_else(|| fail("truncated cross-rig length"))?;
            body.get(own_bytes + 4..)
                .filter(|beside| beside.len() == len)
                .ok_or_else(|| fail("wrong length"))?
        } else {
            if body.len() != own_bytes {
                return Err(fail("wrong length"));
            }
            &[]
        };
        let body = &body[..own_bytes];
        let floats = |bytes: &[u8]| -> Box<[f32]> {
            bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        };
        let slab = floats(body);
        let (own, frozen_at) = slab.split_at(slab_bytes / 4);
        if !reference.is_finite()
            || own.iter().any(|v| !v.is_finite())
            || frozen_at.iter().any(|v| v.is_infinite())
        {
            return Err(fail("non-finite value"));
        }
        let own = CompactModel {
            layout,
            states: states as u8,
            dims: dims as u32,
            reference,
            cohort: cohort.map_or([f64::NAN; 2], |(mean, sd)| [mean, sd]),
            slab,
            cross_rig: None,
        };
        Ok((own, beside))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_layouts_share_one_copy_past_the_recent_ones() {
        let layouts = Layouts::default();
        let all: Vec<FeatureLayout> = (1..=2 * RECENT_LAYOUTS)
            .map(FeatureLayout::columns)
            .collect();
        let first: Vec<Arc<FeatureLayout>> = all.iter().map(|l| layouts.intern(l)).collect();
        for round in 0..2 {
            for (layout, shared) in all.iter().zip(&first).rev() {
                let json = serde_json::to_vec(layout).unwrap();
                let again = if round == 0 {
                    layouts.intern(layout)
                } else {
                    layouts.parse(&json).unwrap()
                };
                assert!(Arc::ptr_eq(&again, shared));
                assert_eq!(*again, *layout);
            }
        }
        assert!(!Arc::ptr_eq(&first[0], &first[1]));
    }
}
