//! The end-to-end tests, in one test binary (one link of the whole stack): the real `swarm`, `sim-server`,
//! `coordinator`, `agent` and `convcao-view` processes over real Zenoh on loopback, each test on ports the system
//! gives it and a run name of its own. The harness is `convcao_tests` (`tests/src/lib.rs`).

mod bad_input;
mod cli;
mod convergence;
mod coordinator_restart;
mod decentralised;
mod decentralised_swarm;
mod experiment;
mod flood;
mod kill_agent;
mod scale;
mod security;
mod silent_agent;
mod sim_restart;
mod supervision;
mod viewer;
