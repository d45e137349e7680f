//! The distributed swarm's launcher: everything `swarm` does around the processes of a run.
//!
//! - [`launch`]: `swarm run` — the router, the sim-server, the coordinator and one agent per UAV as OS
//!   processes ([`process`]), watched by the router's own observer ([`observer`]), secured unless told
//!   otherwise ([`launch::secure`]), and the run directory filled with what the run left ([`outputs`]);
//! - [`router`]: the run's router alone (`swarm router`), or its configuration for `zenohd`;
//! - [`certs`], [`bundle`]: the swarm's certificates, and everything one agent host needs;
//! - [`replay`]: a finished run's J and Δ recomputed from its log; [`viewer`]: a finished run in Rerun.
//!
//! The end-to-end tests drive the same pieces.

pub mod bundle;
pub mod certs;
pub mod launch;
pub mod observer;
pub mod outputs;
pub mod process;
pub mod replay;
pub mod router;
pub mod viewer;
