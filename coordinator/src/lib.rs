//! The coordinator: its side of the lockstep as a state machine over plain data — no Zenoh, no I/O — around
//! the swarm's scoring (`convcao_score`: J and Algorithm 1):
//!
//! - [`lockstep`]: membership, collecting a step's reports, scoring it into a log record and a Δ message;
//! - [`recorder`]: the decentralised swarm's run log — the same scoring, each UAV's own Δ_i beside it;
//! - [`replay`]: a run log's J and Δ recomputed from its own detections and checked;
//! - [`config`]: the coordinator's sections of the run's file, checked.
//!
//! Around them, the process's shell: [`service`] runs the lockstep on Zenoh and [`runlog`] keeps the run log.

pub mod config;
pub mod lockstep;
pub mod recorder;
pub mod replay;
pub mod runlog;
pub mod service;

pub use config::CoordinatorFile;
