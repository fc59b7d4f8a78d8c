//! Acclaim motion capture: ASF skeletons, AMC motions, and forward kinematics.
