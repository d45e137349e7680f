//! The paper's evaluation, flown in-process (`convcao_in_process`: the swarm's own agent nodes, coordinator and
//! simulator, no Zenoh) under ConvCAO or a baseline, over suites of conditions and seeds ([`suite`]), with the
//! paper's figures ([`plots`]) and a generated report ([`report`], [`report_md`]); [`command`] is
//! `swarm experiment`, and [`against`] pairs a change with an earlier experiment seed by seed.
//!
//! Every run is one seed: a city, its traffic and the UAVs' start poses in the area all come from it, so every
//! policy is compared with the others on the same worlds, paired by seed.

pub mod against;
pub mod against_plot;
pub mod command;
pub mod plots;
pub mod report;
pub mod report_md;
pub mod reuse;
pub mod suite;

use convcao_in_process::Policy;
use serde::{Deserialize, Serialize};

/// One condition of an experiment: a policy on an area with a swarm size, for a number of steps, over seeds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Condition {
    pub policy: Policy,
    pub area: u8,
    pub uavs: u32,
    pub steps: u64,
    pub seeds: Vec<u64>,
    /// The radio range between UAVs, whole metres (`[coordination] comm_range_m`); `None`: as the run file says.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub comm_range_m: Option<u32>,
}

impl Condition {
    pub fn new(policy: Policy, area: u8, uavs: u32, steps: u64, seeds: Vec<u64>) -> Self {
        Self { policy, area, uavs, steps, seeds, comm_range_m: None }
    }

    /// The condition's directory name, e.g. `convcao-a1-n4`, or `convcao-decentralised-a1-n4-r40` with a
    /// radio range.
    pub fn id(&self) -> String {
        let range = self.comm_range_m.map_or(String::new(), |r| format!("-r{r}"));
        format!("{}-a{}-n{}{range}", self.policy.name(), self.area, self.uavs)
    }
}

/// The share of a run's J the report calls final: the mean over the last `FINAL_STEPS` steps.
pub const FINAL_STEPS: usize = 50;
