//! Golden numbers from hmmlearn 0.3.3 (`scripts/hmmlearn_fixtures.py`): scores, emission
//! densities, Viterbi, posteriors and one plain-ML EM step, matched to 1e-8 relative.

use gaitkeeper::hmm::{Covariance, FitOptions, GaussianHmm, Topology, em_step};
use nalgebra::{DMatrix, DVector};
use serde_json::Value;

const REL: f64 = 1e-8;

fn load(kind: &str) -> Value {
    let path = format!(
        "{}/tests/fixtures/hmmlearn/gaussian_{kind}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn vector(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().unwrap().iter().map(vector).collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn close(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() <= REL * want.abs().max(1.0),
        "{what}: got {got}, hmmlearn {want}"
    );
}

fn close_matrix(got: &DMatrix<f64>, want: &DMatrix<f64>, what: &str) {
    assert_eq!(got.shape(), want.shape(), "{what}: shape");
    for (i, (g, w)) in got.iter().zip(want.iter()).enumerate() {
        close(*g, *w, &format!("{what}[{i}]"));
    }
}

fn model_from(f: &Value, prefix: Option<&str>) -> GaussianHmm {
    let p = prefix.map_or(f, |k| &f[k]);
    let kind = f["covariance_type"].as_str().unwrap();
    let means = matrix(&p["means"]);
    let covs: Vec<DMatrix<f64>> = p["covars_full"]
        .as_array()
        .unwrap()
        .iter()
        .map(matrix)
        .collect();
    let covariances = covs
        .iter()
        .map(|c| match kind {
            "spherical" => Covariance::Spherical(c[(0, 0)]),
            "diag" => Covariance::Diagonal(c.diagonal()),
            _ => Covariance::Full(c.clone()),
        })
        .collect();
    GaussianHmm::from_parts(
        DVector::from_vec(vector(&p["startprob"])),
        matrix(&p["transmat"]),
        Topology::Ergodic,
        (0..means.nrows())
            .map(|j| means.row(j).transpose())
            .collect(),
        covariances,
    )
    .unwrap()
}

fn check(kind: &str) {
    let f = load(kind);
    let model = model_from(&f, None);
    let seqs: Vec<DMatrix<f64>> = f["sequences"]
        .as_array()
        .unwrap()
        .iter()
        .map(matrix)
        .collect();
    close(
        model.log_likelihood_many(&seqs).unwrap(),
        f["total_score"].as_f64().unwrap(),
        "total score",
    );
    for (x, want) in seqs.iter().zip(f["per_sequence"].as_array().unwrap()) {
        close(
            model.log_likelihood(x).unwrap(),
            want["score"].as_f64().unwrap(),
            "score",
        );
        close_matrix(
            &model.emission_log_densities(x).unwrap(),
            &matrix(&want["emission_log_densities"]),
            "emission",
        );
        let v = model.decode(x).unwrap();
        close(
            v.log_likelihood,
            want["viterbi_log_prob"].as_f64().unwrap(),
            "viterbi log prob",
        );
        let path: Vec<usize> = vector(&want["viterbi_path"])
            .into_iter()
            .map(|s| s as usize)
            .collect();
        assert_eq!(v.states, path, "viterbi path");
        close_matrix(
            &model.posteriors(x).unwrap(),
            &matrix(&want["posteriors"]),
            "posteriors",
        );
    }
    let (stepped, objective) = em_step(&model, &seqs, &FitOptions::new(3).plain_ml(true)).unwrap();
    close(
        objective,
        f["total_score"].as_f64().unwrap(),
        "EM objective",
    );
    let want = model_from(&f, Some("em_step"));
    close_matrix(
        &DMatrix::from_column_slice(3, 1, stepped.startprob().as_slice()),
        &DMatrix::from_column_slice(3, 1, want.startprob().as_slice()),
        "startprob",
    );
    close_matrix(stepped.transmat(), want.transmat(), "transmat");
    close_matrix(stepped.means(), want.means(), "means");
    for j in 0..3 {
        close_matrix(
            &stepped.covariance(j),
            &want.covariance(j),
            &format!("covariance {j}"),
        );
    }
}

#[test]
fn spherical_matches_hmmlearn() {
    check("spherical");
}

#[test]
fn diag_matches_hmmlearn() {
    check("diag");
}

#[test]
fn full_matches_hmmlearn() {
    check("full");
}
