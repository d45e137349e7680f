//! The swarm in one process: the simulator's lockstep, one agent node per UAV and the coordinator's lockstep —
//! each the very code the distributed processes run — driven by one thread in the order the lockstep imposes on
//! them over Zenoh ([`fly`]), so that for the same run file the J sequence is the distributed run's, bit for
//! bit. Under ConvCAO or one of the baselines it is compared with ([`Policy`]); the centralised one,
//! [`semi_exhaustive`], can only run here, where every candidate configuration can be rendered.

pub mod decentralised;
pub mod fly;
pub mod semi_exhaustive;

pub use fly::{SharedDetector, fly};

use convcao_agent::Steering;
use serde::{Deserialize, Serialize};

/// How the swarm decides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Policy {
    /// Algorithms 1 + 2, as the swarm runs them.
    #[serde(rename = "convcao")]
    ConvCao,
    /// Algorithms 1 + 2 in the paper's own form: its counterfactual, Δ divided by the step norm, T = 30, ρ = 3.5 m
    /// (`ContributionConfig::paper`, `CaoParams::paper`) — the previous default, for comparison.
    #[serde(rename = "convcao-paper")]
    ConvCaoPaper,
    /// Algorithms 1 + 2 without a coordinator: every agent scores its own Δ_i from its neighbours' reports
    /// (`[coordination] mode = "decentralised"`; its `neighbours` and `comm_range_m` as the run file says).
    #[serde(rename = "convcao-decentralised")]
    ConvCaoDecentralised,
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
            Policy::ConvCao => "convcao",
            Policy::ConvCaoPaper => "convcao-paper",
            Policy::ConvCaoDecentralised => "convcao-decentralised",
            Policy::Stay => "stay",
            Policy::RandomWalk => "random-walk",
            Policy::SemiExhaustive => "semi-exhaustive",
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Policy::ConvCao => "ConvCAO",
            Policy::ConvCaoPaper => "ConvCAO, paper form",
            Policy::ConvCaoDecentralised => "ConvCAO, decentralised",
            Policy::Stay => "stay",
            Policy::RandomWalk => "random walk",
            Policy::SemiExhaustive => "semi-exhaustive",
        }
    }
}

impl Policy {
    pub const ALL: [Policy; 6] = [
        Policy::ConvCao,
        Policy::ConvCaoPaper,
        Policy::ConvCaoDecentralised,
        Policy::Stay,
        Policy::RandomWalk,
        Policy::SemiExhaustive,
    ];

    /// How each UAV's own node steers under this policy (the semi-exhaustive search steers them all from
    /// outside, so its nodes hold).
    pub fn steering(self) -> Steering {
        match self {
            Policy::ConvCao | Policy::ConvCaoPaper | Policy::ConvCaoDecentralised => Steering::ConvCao,
            Policy::RandomWalk => Steering::RandomWalk,
            Policy::Stay | Policy::SemiExhaustive => Steering::Stay,
        }
    }
}

impl std::str::FromStr for Policy {
    type Err = String;

    /// A policy by its [`Policy::name`].
    fn from_str(s: &str) -> Result<Self, String> {
        Policy::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Policy::ALL.iter().map(|p| p.name()).collect();
            format!("{s:?} is not a policy: one of {}", names.join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_policy_reads_back_from_its_name_and_an_unknown_one_is_named() {
        for p in Policy::ALL {
            assert_eq!(p.name().parse::<Policy>(), Ok(p));
            assert_eq!(serde_json::to_string(&p).unwrap(), format!("\"{}\"", p.name()));
        }
        let e = "convcoa".parse::<Policy>().unwrap_err();
        assert!(e.contains("convcoa") && e.contains("semi-exhaustive"), "{e}");
    }
}
