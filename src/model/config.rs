//! Training settings of a subject model: features, normalisation and the HMM fit, with the defaults
//! that evaluation found best.

use crate::features::{FeatureKind, Scaling};
use crate::hmm::{CovarianceKind, FitOptions, InitMethod, Topology};
use serde::{Deserialize, Serialize};

/// How a subject's walks become a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Hidden states. Default 4 (the paper's).
    pub n_states: usize,
    /// Emission covariance. Default diagonal.
    pub covariance: CovarianceKind,
    /// Transition topology. Default cyclic left-right (the paper's).
    pub topology: Topology,
    /// Initialiser. Default k-means++ with cycle ordering.
    pub init: InitMethod,
    /// EM restarts; the best objective wins. Default 3.
    pub restarts: usize,
    /// Seed of every random step. Default 0.
    pub seed: u64,
    /// EM iterations per restart. Default 100.
    pub max_iter: usize,
    /// Relative per-frame convergence tolerance. Default 1e-6.
    pub tol: f64,
    /// Feature scaling after centring on the mean pose. Default per channel.
    pub scaling: Scaling,
    /// Smallest channel scale in degrees, so near-constant channels are not blown up. Default 1.
    pub min_scale_deg: f64,
    /// HMM variance floor as a fraction of the global variance. Default 0.01.
    pub variance_floor: f64,
    /// Reduce the normalised features to this many principal components (the residual is scored
    /// as isotropic noise). Default none.
    #[serde(default)]
    pub pca_components: Option<usize>,
    /// Weigh each joint angle's log density by its spread over the training walks (large, informative
    /// motions such as hip and knee flexion count more than near-constant channels). Diagonal or
    /// spherical covariance only. Default off.
    #[serde(default)]
    pub joint_weighting: bool,
    /// Train on the steady walking of each walk only (turns, stops, backward and sideways steps
    /// dropped, as [`find_steady_walking`](super::find_steady_walking) finds them). Default on
    /// (off for the paper's settings and in model files written before it existed).
    #[serde(default)]
    pub steady_walking: bool,
    /// Feature layout: the skeleton's joint angles (scores walks of the same skeleton layout
    /// only, and can generate), or segment directions (the same from any rig; cannot generate).
    /// Default joint angles.
    #[serde(default, skip_serializing_if = "FeatureKind::is_default")]
    pub features: FeatureKind,
    /// Keep beside a joint-angle model a model of segment directions of the same walks, which
    /// scores walks captured on other rigs (a BVH of a person enrolled from AMC, say). Default on
    /// (off for the paper's settings and in model files written before it existed).
    #[serde(default)]
    pub cross_rig: bool,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            n_states: 4,
            covariance: CovarianceKind::Diagonal,
            topology: Topology::Cyclic,
            init: InitMethod::Default,
            restarts: 3,
            seed: 0,
            max_iter: 100,
            tol: 1e-6,
            scaling: Scaling::PerChannel,
            min_scale_deg: 1.0,
            variance_floor: 0.01,
            pca_components: None,
            joint_weighting: false,
            steady_walking: true,
            features: FeatureKind::JointAngles,
            cross_rig: true,
        }
    }
}

impl TrainConfig {
    /// The paper's setting: 4 cyclic states, its K-means initialiser, one run, the given covariance.
    pub fn paper(covariance: CovarianceKind) -> TrainConfig {
        TrainConfig {
            covariance,
            init: InitMethod::Paper,
            restarts: 1,
            scaling: Scaling::Global,
            steady_walking: false,
            cross_rig: false,
            ..TrainConfig::default()
        }
    }

    /// The HMM fit options these settings imply.
    pub fn fit_options(&self) -> FitOptions {
        FitOptions::new(self.n_states)
            .covariance(self.covariance)
            .topology(self.topology)
            .init(self.init)
            .restarts(self.restarts)
            .seed(self.seed)
            .max_iter(self.max_iter)
            .tol(self.tol)
            .variance_floor(self.variance_floor)
    }
}
