//! Gaussian hidden Markov models on nalgebra: pure maths, no motion-capture types.
