//! agent → sim-server: where to fly next, and asking for a UAV or giving it back.

use crate::codec::{Message, MessageKind};
use crate::validate::{Validate, ValidationError, monitor_pose};
use crate::{MonitorPose, UavId};
use serde::{Deserialize, Serialize};

/// Fly UAV `uav` to `target` during step `step` → `step + 1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseCommand {
    pub uav: UavId,
    pub step: u64,
    pub target: MonitorPose,
}

impl Validate for PoseCommand {
    fn validate(&self) -> Result<(), ValidationError> {
        monitor_pose("target", &self.target)
    }
}

impl Message for PoseCommand {
    const KIND: MessageKind = MessageKind::PoseCommand;
    const MAX_BYTES: usize = 128;
}

/// Ask for a UAV. The altitude slot (14 m + 0.5 m · slot) defaults to the id; the start pose to one the
/// sim-server draws from its seed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpawnRequest {
    pub uav: UavId,
    pub slot: Option<u32>,
    pub start: Option<MonitorPose>,
}

/// Most altitude slots: 14 m + 0.5 m · 255 is already far above any building of interest.
pub const MAX_SLOT: u32 = 255;

impl Validate for SpawnRequest {
    fn validate(&self) -> Result<(), ValidationError> {
        if let Some(slot) = self.slot
            && slot > MAX_SLOT
        {
            return Err(ValidationError::new("slot", format!("{slot} > {MAX_SLOT}")));
        }
        match &self.start {
            Some(p) => monitor_pose("start", p),
            None => Ok(()),
        }
    }
}

impl Message for SpawnRequest {
    const KIND: MessageKind = MessageKind::SpawnRequest;
    const MAX_BYTES: usize = 128;
}

/// Give UAV `uav` back: it lands and leaves the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct DespawnRequest {
    pub uav: UavId,
}

impl Validate for DespawnRequest {
    fn validate(&self) -> Result<(), ValidationError> {
        Ok(())
    }
}

impl Message for DespawnRequest {
    const KIND: MessageKind = MessageKind::DespawnRequest;
    const MAX_BYTES: usize = 64;
}
