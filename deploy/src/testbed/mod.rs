//! The convergence test bed: Algorithms 1 and 2, unchanged, on a synthetic problem that is hard in the way the
//! real one is — the UAVs must find hot spots nobody announces, and spread over them instead of crowding.
//!
//! - A disc area of radius 70 m. UAV i flies at 14 + 0.5·i m with a pinhole camera of 90° horizontal FOV, the
//!   vertical FOV of a 320×240 image, pitched 45° down ([`camera`]).
//! - As many clusters of objects as UAVs, centres at radius U(35, 50) m at equally spaced angles from a random
//!   base angle, each jittered by U(−0.3, 0.3) rad; 6–11 objects per cluster, offsets N(0, 3 m) ([`world`]).
//! - An object's confidence for a UAV is 0 outside its frustum, otherwise exp(−(r/30 m)²)·(1 − (u² + v²)/4),
//!   r the 3-D range, u, v the normalised image coordinates. De-duplication is perfect: every object has a
//!   class of its own, so the unchanged matcher merges exactly the detections of one object.
//! - The reference optimum is the sum over clusters of the best single-UAV pose for that cluster alone
//!   ([`optimum`]); starts are uniform in the disc of radius 63 m with uniform yaw; 300 steps ([`run`]).

pub mod camera;
pub mod optimum;
pub mod report;
pub mod run;
pub mod world;

pub use optimum::reference_optimum;
pub use report::{Comparison, compare};
pub use run::{Policy, RunResult, run};
pub use world::{TestbedConfig, World};

use convcao_agent::CaoParams;
use convcao_coordinator::DeltaMode;

/// The policies the test bed compares, by name: the two baselines, Algorithm 2 with the paper's and with the
/// authors' Δ, and the authors' code's settings throughout.
pub fn standard_policies(steps: u64) -> Vec<(&'static str, Policy)> {
    vec![
        ("stay", Policy::Stay),
        ("random", Policy::RandomWalk { params: CaoParams::paper() }),
        ("paper", Policy::ConvCao { params: CaoParams::paper(), delta: DeltaMode::PAPER }),
        ("undivided", Policy::ConvCao { params: CaoParams::paper(), delta: DeltaMode::Undivided }),
        ("authors", Policy::ConvCao { params: CaoParams::authors_code(steps), delta: DeltaMode::Undivided }),
    ]
}
