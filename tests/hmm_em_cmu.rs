//! EM on real CMU walks never lowers the objective it maximises, for every covariance kind.

mod common;

use gaitkeeper::features::{FeatureLayout, Normalisation, Scaling, extract_features};
use gaitkeeper::hmm::{CovarianceKind, FitOptions, InitMethod, Topology, fit};
use nalgebra::DMatrix;

fn normalised_walks(subject: &str, trials: &[&str]) -> Vec<DMatrix<f64>> {
    let raw: Vec<DMatrix<f64>> = trials
        .iter()
        .map(|trial| {
            let (skeleton, motion) = common::motion(subject, trial);
            extract_features(&motion, &FeatureLayout::joint_angles(&skeleton)).unwrap()
        })
        .collect();
    let refs: Vec<&DMatrix<f64>> = raw.iter().collect();
    let normalisation = Normalisation::fit(&refs, Scaling::PerChannel, 1.0).unwrap();
    raw.iter()
        .map(|x| normalisation.apply(x).unwrap())
        .collect()
}

#[test]
fn em_objective_never_decreases_on_real_walks() {
    let walks = normalised_walks("35", &["01", "02", "05"]);
    let kinds = [
        CovarianceKind::Spherical,
        CovarianceKind::Diagonal,
        CovarianceKind::Full,
        CovarianceKind::Ppca { latent_dims: 6 },
    ];
    for kind in kinds {
        for init in [InitMethod::Default, InitMethod::Paper] {
            let options = FitOptions::new(4)
                .covariance(kind)
                .topology(Topology::Cyclic)
                .init(init)
                .max_iter(40)
                .tol(1e-12);
            let (_, report) = fit(&walks, &options).unwrap();
            let history = &report.log_likelihood_history;
            assert!(history.len() >= 2, "{kind} {init}: {history:?}");
            for pair in history.windows(2) {
                let slack = 1e-9 * pair[0].abs().max(1.0);
                assert!(
                    pair[1] >= pair[0] - slack,
                    "{kind} {init}: objective fell from {} to {}",
                    pair[0],
                    pair[1]
                );
            }
            assert!(
                report.decreases.is_empty(),
                "{kind} {init}: {:?}",
                report.decreases
            );
        }
    }
}
