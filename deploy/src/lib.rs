//! Launching and measuring the swarm. For now: the in-process convergence test bed ([`testbed`]), which
//! runs Algorithms 1 and 2 unchanged on a synthetic problem so the maths is checked in seconds.

pub mod testbed;
