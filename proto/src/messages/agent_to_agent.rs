//! agent → agents, in the decentralised swarm (no coordinator): what each agent tells every other of step k.
//!
//! 1. [`PeerFootprint`], with its report: where its detections lie, so that every agent knows whose reports
//!    it must hear (those whose detections can match its own) without receiving the others';
//! 2. [`PeerStatus`], once it has scored its own step: its m_i(k), s_i(k) and Δ_i(k), which the relocation
//!    rule and the recorder read.

use super::MAX_UAVS;
use crate::codec::{Message, MessageKind};
use crate::validate::{Validate, ValidationError, at_most, finite, in_range, monitor_pose, world_point};
use crate::{MonitorPose, Point3, UavId};
use serde::{Deserialize, Serialize};

/// The ground rectangle that holds a report's detections: its south-west and north-east corners, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GroundBox {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

/// Where UAV `uav` is and where its detections of step `step` lie.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PeerFootprint {
    pub uav: UavId,
    pub step: u64,
    pub pose: MonitorPose,
    pub altitude: f64,
    /// `None` when it detected nothing.
    pub detections: Option<GroundBox>,
}

/// UAV `uav`'s own share of step `step`, from the reports it heard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeerStatus {
    pub uav: UavId,
    pub step: u64,
    pub pose: MonitorPose,
    /// m_i(k) = J(k) − J_−i(k).
    pub marginal: f64,
    /// s_i(k): the confidence of the objects it sees best.
    pub own_score: f64,
    /// Δ_i(k); `None` without a previous step.
    pub delta: Option<f64>,
    /// J over the reports it heard (the swarm's J(k) when it heard every member).
    pub heard_score: f64,
    /// The UAVs whose reports it scored with its own, increasing.
    pub heard: Vec<UavId>,
}

impl Validate for PeerFootprint {
    fn validate(&self) -> Result<(), ValidationError> {
        monitor_pose("pose", &self.pose)?;
        in_range("altitude", self.altitude, 0.0, 10_000.0)?;
        if let Some(b) = self.detections {
            world_point("detections.min", &Point3::new(b.min[0], b.min[1], 0.0))?;
            world_point("detections.max", &Point3::new(b.max[0], b.max[1], 0.0))?;
            if b.min[0] > b.max[0] || b.min[1] > b.max[1] {
                return Err(ValidationError::new("detections", "min is not below max"));
            }
        }
        Ok(())
    }
}

impl Validate for PeerStatus {
    fn validate(&self) -> Result<(), ValidationError> {
        monitor_pose("pose", &self.pose)?;
        in_range("marginal", self.marginal, -1e9, 1e9)?;
        in_range("own_score", self.own_score, 0.0, 1e9)?;
        in_range("heard_score", self.heard_score, 0.0, 1e9)?;
        if let Some(d) = self.delta {
            finite("delta", d)?;
        }
        at_most("heard", self.heard.len(), MAX_UAVS)?;
        if self.heard.windows(2).any(|w| w[0] >= w[1]) {
            return Err(ValidationError::new("heard", "not strictly increasing"));
        }
        Ok(())
    }
}

impl Message for PeerFootprint {
    const KIND: MessageKind = MessageKind::PeerFootprint;
    const MAX_BYTES: usize = 128;
}

impl Message for PeerStatus {
    const KIND: MessageKind = MessageKind::PeerStatus;
    const MAX_BYTES: usize = 128 + 4 * MAX_UAVS;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{decode, encode};

    #[test]
    fn statuses_travel_and_bad_ones_are_refused() {
        let status = PeerStatus {
            uav: UavId(3),
            step: 7,
            pose: MonitorPose::new(1.0, 2.0, 0.5),
            marginal: 4.5,
            own_score: 6.0,
            delta: Some(-0.25),
            heard_score: 20.0,
            heard: vec![UavId(1), UavId(3)],
        };
        assert_eq!(decode::<PeerStatus>(&encode(&status)), Ok(status.clone()));
        let unordered = PeerStatus { heard: vec![UavId(3), UavId(1)], ..status.clone() };
        assert!(decode::<PeerStatus>(&encode(&unordered)).is_err());
        let nan = PeerStatus { delta: Some(f64::NAN), ..status };
        assert!(decode::<PeerStatus>(&encode(&nan)).is_err());
        let footprint = PeerFootprint {
            uav: UavId(1),
            step: 7,
            pose: MonitorPose::new(1.0, 2.0, 0.5),
            altitude: 14.0,
            detections: Some(GroundBox { min: [0.0, 0.0], max: [3.0, 4.0] }),
        };
        assert_eq!(decode::<PeerFootprint>(&encode(&footprint)), Ok(footprint));
        let inverted = PeerFootprint { detections: Some(GroundBox { min: [3.0, 0.0], max: [0.0, 4.0] }), ..footprint };
        assert!(decode::<PeerFootprint>(&encode(&inverted)).is_err());
    }
}
