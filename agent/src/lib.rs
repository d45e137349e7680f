//! The agent of one UAV: its algorithms as plain functions over plain data, and the step machine that runs
//! them, all without Zenoh and without I/O:
//!
//! - [`node`]: one UAV's step — frame → detections → Δ → decision → command — driven over Zenoh by
//!   [`service`] (the `agent run` process) or by the in-process runner;
//! - [`cao`]: Algorithm 2 of the paper — J_i accumulation, the local polynomial estimator, random
//!   perturbations scaled by α(k), and the choice of the next monitor pose;
//! - [`detect`]: the detector interface, per-class NMS and 3-D localisation from depth;
//! - [`constraints`]: what a candidate pose must satisfy (step size, operational area, clearance from seen
//!   obstacles, distance to the other UAVs);
//! - [`peers`]: the agent's own Algorithm 1 in the decentralised swarm (no coordinator), and [`heard`]: what it
//!   has heard of each step's members;
//! - [`config`]: the agent's sections of the run's file, checked.
//!
//! Around them, the process's shell: [`service`] runs the node on Zenoh.

pub mod cao;
pub mod config;
pub mod constraints;
pub mod detect;
pub mod heard;
pub mod node;
pub mod peers;
pub mod service;

pub use cao::{Cao, CaoParams, Decision};
pub use config::AgentFile;
pub use constraints::{ConstraintConfig, Constraints, ObstacleMap, Violation};
pub use node::{AgentNode, AgentTimes, FrameOutcome, Steering, StepLine};
