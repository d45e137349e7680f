//! agent → coordinator: the measurement y_i(k) — 3-D detections — and the pose x_i(k) they were taken from.

use crate::codec::{Message, MessageKind};
use crate::validate::{Validate, ValidationError, at_most, in_range, monitor_pose, world_point};
use crate::{ClassId, MonitorPose, Point3, UavId};
use serde::{Deserialize, Serialize};

/// Most detections one UAV may report for one frame.
pub const MAX_DETECTIONS: usize = 4096;

/// One detected object of interest, lifted to the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    pub class: ClassId,
    /// Detector confidence in [0, 1].
    pub confidence: f32,
    /// Centre of the object in the world frame, metres.
    pub point: Point3,
}

impl Validate for Detection {
    fn validate(&self) -> Result<(), ValidationError> {
        in_range("detections.confidence", self.confidence as f64, 0.0, 1.0)?;
        world_point("detections.point", &self.point)
    }
}

/// y_i(k) together with x_i(k).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectionReport {
    pub uav: UavId,
    pub step: u64,
    pub pose: MonitorPose,
    pub altitude: f64,
    pub detections: Vec<Detection>,
}

impl Validate for DetectionReport {
    fn validate(&self) -> Result<(), ValidationError> {
        monitor_pose("pose", &self.pose)?;
        in_range("altitude", self.altitude, 0.0, 10_000.0)?;
        at_most("detections", self.detections.len(), MAX_DETECTIONS)?;
        self.detections.iter().try_for_each(Validate::validate)
    }
}

impl Message for DetectionReport {
    const KIND: MessageKind = MessageKind::DetectionReport;
    const MAX_BYTES: usize = 128 + 40 * MAX_DETECTIONS;
}
