//! sim-server → evaluation tools only: ground truth. Agents and the coordinator never subscribe to it.

use crate::codec::{Message, MessageKind};
use crate::validate::{Validate, ValidationError, at_most, world_point};
use crate::{ClassId, Point3};
use serde::{Deserialize, Serialize};

/// Most objects one ground-truth report may list.
pub const MAX_TRUTH_OBJECTS: usize = 100_000;

/// One object of interest as it really is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthObject {
    pub id: u64,
    pub class: ClassId,
    pub position: Point3,
    /// Bit a set when the object lies inside operational area a + 1 (bit 0 ↔ area #1).
    pub areas: u8,
}

/// Every object of interest in the world at one step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    pub step: u64,
    pub objects: Vec<TruthObject>,
}

impl Validate for GroundTruth {
    fn validate(&self) -> Result<(), ValidationError> {
        at_most("objects", self.objects.len(), MAX_TRUTH_OBJECTS)?;
        self.objects.iter().try_for_each(|o| world_point("objects.position", &o.position))
    }
}

impl Message for GroundTruth {
    const KIND: MessageKind = MessageKind::GroundTruth;
    const MAX_BYTES: usize = 64 + 40 * MAX_TRUTH_OBJECTS;
}
