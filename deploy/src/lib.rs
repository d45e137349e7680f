//! Launching and measuring the swarm: [`swarm`] starts the distributed swarm (sim-server, coordinator and one
//! agent per UAV as OS processes over Zenoh) and collects its results; [`testbed`] runs Algorithms 1 and 2
//! unchanged in-process on a synthetic problem, so the maths is checked in seconds.

pub mod swarm;
pub mod testbed;
