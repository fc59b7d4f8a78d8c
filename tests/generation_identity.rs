//! Generated walks keep their subject's identity: the recogniser's HMMs and a DTW nearest
//! neighbour over every real walk both name the subject whose model generated them.

mod common;

use gaitkeeper::features::extract_features;
use gaitkeeper::generation::{GenerateOptions, Method, generate};
use gaitkeeper::mocap::{AngleUnit, Motion, MotionLayout};
use gaitkeeper::model::{SubjectModel, TrainConfig};
use gaitkeeper::recognition::dtw_distance;

const SUBJECTS: [&str; 4] = ["07", "16", "35", "39"];
const SEEDS: u64 = 5;

fn walks_of(subject: &str) -> Vec<String> {
    common::trials()
        .into_iter()
        .filter(|t| t.subject == subject)
        .map(|t| t.trial)
        .collect()
}

#[test]
fn generated_walks_are_recognised_as_their_subject_by_hmm_and_dtw() {
    let models: Vec<SubjectModel> = SUBJECTS
        .iter()
        .map(|s| {
            let trials = walks_of(s);
            let training: Vec<&str> = trials.iter().take(3).map(String::as_str).collect();
            common::train(s, &training, &TrainConfig::default())
        })
        .collect();
    let gallery: Vec<(usize, nalgebra::DMatrix<f64>)> = SUBJECTS
        .iter()
        .enumerate()
        .flat_map(|(i, s)| {
            walks_of(s)
                .into_iter()
                .map(move |t| (i, common::motion(s, &t).1))
        })
        .map(|(i, motion)| (i, extract_features(&motion, &models[i].layout).unwrap()))
        .collect();
    for (index, subject) in SUBJECTS.iter().enumerate() {
        let model = &models[index];
        let skeleton = common::skeleton(subject);
        let input = model.generation_input(&skeleton).unwrap();
        for seed in 0..SEEDS {
            let walk = generate(input, &GenerateOptions::new(4, seed, Method::Default)).unwrap();
            let values: Vec<f64> = walk.flatten().collect();
            let motion = Motion::from_values(
                MotionLayout::for_skeleton(&skeleton),
                AngleUnit::Degrees,
                1,
                values,
            )
            .unwrap();
            let x = extract_features(&motion, &model.layout).unwrap();
            let scores: Vec<f64> = models
                .iter()
                .map(|m| m.score_features(&x).unwrap().log_likelihood_per_frame)
                .collect();
            let best = (0..scores.len()).max_by(|&a, &b| scores[a].total_cmp(&scores[b]));
            assert_eq!(best, Some(index), "{subject} seed {seed}: HMM {scores:?}");
            let nearest = gallery
                .iter()
                .map(|(owner, g)| (*owner, dtw_distance(&x, g, None)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|n| n.0);
            assert_eq!(nearest, Some(index), "{subject} seed {seed}: DTW");
        }
    }
}
