//! Launching and measuring the swarm: [`swarm`] starts the distributed swarm (sim-server, coordinator and one
//! agent per UAV as OS processes over Zenoh) and collects its results; [`replay`] checks a run's log against
//! itself; [`experiment`] runs the paper's evaluation in-process against the baselines; [`eval_detector`] measures the detector on simulator ground truth; [`draw`] draws frames with their
//! detections; [`testbed`] runs Algorithms 1 and 2 unchanged in-process on a synthetic problem, so the maths
//! is checked in seconds.

pub mod bundle;
pub mod certs;
pub mod draw;
pub mod eval_detector;
pub mod experiment;
pub mod replay;
pub mod swarm;
pub mod testbed;
