//! The coordinator's algorithms, as plain functions over plain data (no Zenoh, no I/O):
//!
//! - [`score`]: the unique-object score J of the swarm (the paper's eq. 4, J̄ = Σ_j max_i c_ij), with a spatial
//!   index and one-to-one matching of detections across UAVs;
//! - [`counterfactual`]: Algorithm 1 of the paper, every UAV's contribution Δ_i(k), computed incrementally.
//!
//! Around them, the process's shell: [`service`] runs the step loop on Zenoh and [`runlog`] keeps the run log.

pub mod counterfactual;
pub mod runlog;
pub mod score;
pub mod service;

pub use counterfactual::{ContributionConfig, DeltaMode, StepScore, UavContribution, UavStep, contributions};
pub use score::{Scene, ScoreConfig, ScoreError, ScoreReport, UavDetections, score};
