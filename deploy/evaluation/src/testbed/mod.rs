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
pub use run::{Method, RunResult, run};
pub use world::{TestbedConfig, World};

use convcao_agent::CaoParams;
use convcao_agent::cao::redundancy::RedundancyParams;
use convcao_agent::cao::relocate::RelocationParams;
use convcao_agent::cao::trust::TrustRegionParams;
use convcao_score::{ContributionConfig, DeltaMode};

/// The methods the test bed compares, by name: the two baselines; Algorithm 2 in the paper's form, with the
/// authors' Δ and with the authors' code's settings throughout; the project's estimator and Δ with neither
/// mechanism beyond the paper (`marginal`), with each alone, and the shipped default (`default`).
pub fn standard_methods(steps: u64) -> Vec<(&'static str, Method)> {
    let paper_delta = |delta| ContributionConfig { delta, ..ContributionConfig::paper() };
    let bare = CaoParams {
        relocation: RelocationParams::OFF,
        redundancy: RedundancyParams::OFF,
        trust_region: TrustRegionParams::OFF,
        forgetting: 1.0,
        ..CaoParams::default()
    };
    let redundancy = RedundancyParams { enabled: true, ..RedundancyParams::OFF };
    let trust_region = TrustRegionParams { enabled: true, ..TrustRegionParams::OFF };
    let ours = |params| Method::ConvCao { params, contribution: ContributionConfig::default() };
    vec![
        ("stay", Method::Stay),
        ("random", Method::RandomWalk { params: CaoParams::paper() }),
        ("paper", Method::ConvCao { params: CaoParams::paper(), contribution: paper_delta(DeltaMode::PAPER) }),
        ("undivided", Method::ConvCao { params: CaoParams::paper(), contribution: paper_delta(DeltaMode::Undivided) }),
        (
            "authors",
            Method::ConvCao { params: CaoParams::authors_code(steps), contribution: paper_delta(DeltaMode::Undivided) },
        ),
        ("marginal", ours(bare)),
        ("relocation", ours(CaoParams { relocation: RelocationParams::default(), ..bare })),
        ("redundancy", ours(CaoParams { redundancy, ..bare })),
        ("trust", ours(CaoParams { trust_region, ..bare })),
        ("forgetting", ours(CaoParams { forgetting: 0.97, ..bare })),
        ("default", ours(CaoParams::default())),
    ]
}

#[cfg(test)]
mod convergence_tests;
