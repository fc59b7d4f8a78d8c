//! gaitkeeper: recognise people by the way they walk, and generate new walks in their style.
//!
//! Layers, lowest first: [`mocap`] (Acclaim ASF/AMC formats and forward kinematics) and [`hmm`]
//! (Gaussian hidden Markov models, pure maths) know nothing of each other; [`features`] turns motion
//! into feature matrices for the models.

pub mod evaluation;
pub mod features;
pub mod generation;
pub mod hmm;
pub mod http;
pub mod mocap;
pub mod model;
pub mod recognition;
pub mod service;
pub mod store;
