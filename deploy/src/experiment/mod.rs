//! The paper's evaluation, run in-process: the swarm's own agent nodes, coordinator and simulator, no Zenoh
//! ([`fly`]), under ConvCAO or a baseline ([`Policy`]), over suites of conditions and seeds ([`suite`]), with the
//! paper's figures ([`plots`]) and a generated report ([`report`]).
//!
//! Every run is one seed: a city, its traffic and the UAVs' start poses in the area all come from it, so every
//! policy is compared with the others on the same worlds, paired by seed.

pub mod against;
pub mod against_plot;
pub mod chart;
pub mod command;
pub mod fly;
pub mod plots;
pub mod report;
pub mod report_md;
pub mod reuse;
pub mod semi_exhaustive;
pub mod suite;

use serde::{Deserialize, Serialize};

/// How the swarm decides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Policy {
    /// Algorithms 1 + 2, as the swarm runs them.
    Convcao,
    /// Algorithms 1 + 2 in the paper's own form: its counterfactual, Δ divided by the step norm, T = 30, ρ = 3.5 m
    /// (`ContributionConfig::paper`, `CaoParams::paper`) — the previous default, for comparison.
    ConvcaoPaper,
    /// Every UAV holds its start pose.
    Stay,
    /// Every UAV moves to a uniformly chosen valid candidate, drawn as Algorithm 2 draws them.
    RandomWalk,
    /// Centralised: 60 random swarm configurations rendered, detected and scored each step; the best is flown.
    SemiExhaustive,
}

impl Policy {
    pub fn name(self) -> &'static str {
        match self {
            Policy::Convcao => "convcao",
            Policy::ConvcaoPaper => "convcao-paper",
            Policy::Stay => "stay",
            Policy::RandomWalk => "random-walk",
            Policy::SemiExhaustive => "semi-exhaustive",
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Policy::Convcao => "ConvCAO",
            Policy::ConvcaoPaper => "ConvCAO, paper form",
            Policy::Stay => "stay",
            Policy::RandomWalk => "random walk",
            Policy::SemiExhaustive => "semi-exhaustive",
        }
    }
}

/// One condition of an experiment: a policy on an area with a swarm size, for a number of steps, over seeds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Condition {
    pub policy: Policy,
    pub area: u8,
    pub uavs: u32,
    pub steps: u64,
    pub seeds: Vec<u64>,
}

impl Condition {
    /// The condition's directory name, e.g. `convcao-a1-n4`.
    pub fn id(&self) -> String {
        format!("{}-a{}-n{}", self.policy.name(), self.area, self.uavs)
    }
}

/// The share of a run's J the report calls final: the mean over the last `FINAL_STEPS` steps.
pub const FINAL_STEPS: usize = 50;
