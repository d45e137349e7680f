//! The coordinator: its algorithms as plain functions over plain data, and its side of the lockstep as a
//! state machine — no Zenoh, no I/O:
//!
//! - [`score`]: the unique-object score J of the swarm (the paper's eq. 4, J̄ = Σ_j max_i c_ij), with a spatial
//!   index and one-to-one matching of detections across UAVs;
//! - [`counterfactual`]: Algorithm 1 of the paper, every UAV's contribution Δ_i(k), computed incrementally;
//! - [`lockstep`]: membership, collecting a step's reports, scoring it into a log record and a Δ message;
//! - [`replay`]: a run log's J and Δ recomputed from its own detections and checked;
//! - [`config`]: the coordinator's sections of the run's file, checked.
//!
//! Around them, the process's shell: [`service`] runs the lockstep on Zenoh and [`runlog`] keeps the run log.

pub mod config;
pub mod counterfactual;
pub mod lockstep;
pub mod replay;
pub mod runlog;
pub mod score;
pub mod service;

pub use config::CoordinatorFile;
pub use counterfactual::{ContributionConfig, DeltaMode, StepScore, UavContribution, UavStep, contributions};
pub use score::{Scene, ScoreConfig, ScoreError, ScoreReport, UavDetections, score};
