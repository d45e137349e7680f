//! Every message of the swarm, one module per direction of a link.

pub mod agent_to_agent;
pub mod agent_to_coordinator;
pub mod agent_to_sim;
pub mod coordinator_to_agent;
mod raw;
pub mod sim_to_agent;
pub mod sim_to_evaluator;

pub use agent_to_agent::{GroundBox, PeerFootprint, PeerStatus};
pub use agent_to_coordinator::{Detection, DetectionReport, MAX_DETECTIONS};
pub use agent_to_sim::{DespawnRequest, PoseCommand, SpawnRequest};
pub use coordinator_to_agent::{Contribution, StepContributions};
pub use sim_to_agent::{
    CameraPose, Intrinsics, MAX_IMAGE_SIDE, NO_HIT_DEPTH, SensorFrame, StepCameras, Tick, UavCamera, UavState,
};
pub use sim_to_evaluator::{GroundTruth, TruthObject};

/// Most UAVs one run may hold; bounds every per-member list on the wire.
pub const MAX_UAVS: usize = 1024;
