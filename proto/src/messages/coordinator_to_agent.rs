//! coordinator → agents: the score J(k) and every UAV's contribution Δ_i(k) for one step.

use super::MAX_UAVS;
use crate::codec::{Message, MessageKind};
use crate::validate::{Validate, ValidationError, at_most, finite, in_range, monitor_pose};
use crate::{MonitorPose, UavId};
use serde::{Deserialize, Serialize};

/// What the coordinator tells UAV `uav` about step k.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Contribution {
    pub uav: UavId,
    /// The pose x_i(k) the UAV reported; other agents use it to keep their distance.
    pub pose: MonitorPose,
    /// Δ_i(k); `None` when it is undefined (the UAV has no previous step in the run, e.g. it just joined).
    pub delta: Option<f64>,
    /// m_i(k) = J(k) − J_−i(k), the UAV's marginal contribution: near 0 when other UAVs see all it sees.
    pub marginal: f64,
}

/// J(k) and every member's Δ_i(k).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepContributions {
    pub step: u64,
    /// J(k): the unique-object score of the whole swarm.
    pub score: f64,
    pub contributions: Vec<Contribution>,
}

impl Validate for StepContributions {
    fn validate(&self) -> Result<(), ValidationError> {
        in_range("score", self.score, 0.0, 1e9)?;
        at_most("contributions", self.contributions.len(), MAX_UAVS)?;
        for c in &self.contributions {
            monitor_pose("contributions.pose", &c.pose)?;
            if let Some(d) = c.delta {
                finite("contributions.delta", d)?;
            }
            in_range("contributions.marginal", c.marginal, -1e9, 1e9)?;
        }
        Ok(())
    }
}

impl Message for StepContributions {
    const KIND: MessageKind = MessageKind::StepContributions;
    const MAX_BYTES: usize = 64 + 48 * MAX_UAVS;
}
