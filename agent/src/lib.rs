//! The agent's algorithms, as plain functions over plain data (no Zenoh, no I/O):
//!
//! - [`cao`]: Algorithm 2 of the paper — J_i accumulation, the local polynomial estimator, random
//!   perturbations scaled by α(k), and the choice of the next monitor pose;
//! - [`detect`]: the detector interface, per-class NMS and 3-D localisation from depth;
//! - [`constraints`]: what a candidate pose must satisfy (step size, operational area, clearance from seen
//!   obstacles, distance to the other UAVs);
//! - [`picture`]: frames with their detections drawn, for people to look at.

pub mod cao;
pub mod constraints;
pub mod detect;
pub mod picture;

pub use cao::{Cao, CaoParams, Decision};
pub use constraints::{ConstraintConfig, Constraints, ObstacleMap, Violation};
