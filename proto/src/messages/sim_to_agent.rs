//! sim-server → agent: camera frames, UAV states and the world clock.

use super::MAX_UAVS;
use crate::codec::{Message, MessageKind};
use crate::validate::{Validate, ValidationError, at_most, finite, in_range, monitor_pose, world_point};
use crate::{MonitorPose, Point3, UavId};
use serde::{Deserialize, Serialize};

/// Largest image side the simulator renders.
pub const MAX_IMAGE_SIDE: u32 = 1024;
/// Depth values at or below zero mean "no surface hit along this ray".
pub const NO_HIT_DEPTH: f32 = 0.0;
/// Largest depth accepted, metres.
pub const MAX_DEPTH_M: f32 = 10_000.0;

/// Pose of the camera in the world frame: position, and Z-Y-X Euler angles (yaw about +z, then pitch, roll).
/// Pitch is negative when looking down.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraPose {
    pub position: Point3,
    pub yaw: f64,
    pub pitch: f64,
    pub roll: f64,
}

/// Pinhole intrinsics in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

/// One camera frame of one UAV for one step: RGB (row-major, 3 bytes per pixel) and depth (metres along the
/// ray, as AirSim's DepthPerspective; [`NO_HIT_DEPTH`] where nothing was hit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorFrame {
    pub uav: UavId,
    pub step: u64,
    pub camera: CameraPose,
    pub intrinsics: Intrinsics,
    #[serde(with = "super::raw::bytes")]
    pub rgb: Vec<u8>,
    #[serde(with = "super::raw::f32s")]
    pub depth: Vec<f32>,
}

impl Validate for SensorFrame {
    fn validate(&self) -> Result<(), ValidationError> {
        world_point("camera.position", &self.camera.position)?;
        for (field, v) in
            [("camera.yaw", self.camera.yaw), ("camera.pitch", self.camera.pitch), ("camera.roll", self.camera.roll)]
        {
            finite(field, v)?;
        }
        let k = &self.intrinsics;
        if k.width == 0 || k.height == 0 || k.width > MAX_IMAGE_SIDE || k.height > MAX_IMAGE_SIDE {
            return Err(ValidationError::new(
                "intrinsics",
                format!("image {}x{} outside 1..={MAX_IMAGE_SIDE}", k.width, k.height),
            ));
        }
        for (field, v) in [("intrinsics.fx", k.fx), ("intrinsics.fy", k.fy)] {
            in_range(field, v, 1e-3, 1e6)?;
        }
        in_range("intrinsics.cx", k.cx, 0.0, k.width as f64)?;
        in_range("intrinsics.cy", k.cy, 0.0, k.height as f64)?;
        let pixels = k.width as usize * k.height as usize;
        if self.rgb.len() != pixels * 3 {
            return Err(ValidationError::new("rgb", format!("{} bytes for {pixels} pixels", self.rgb.len())));
        }
        if self.depth.len() != pixels {
            return Err(ValidationError::new("depth", format!("{} values for {pixels} pixels", self.depth.len())));
        }
        if let Some(bad) = self.depth.iter().find(|d| !(d.is_finite() && **d <= MAX_DEPTH_M)) {
            return Err(ValidationError::new("depth", format!("value {bad} is not a depth in metres")));
        }
        Ok(())
    }
}

impl Message for SensorFrame {
    const KIND: MessageKind = MessageKind::SensorFrame;
    const MAX_BYTES: usize = crate::codec::MAX_PAYLOAD_BYTES;
}

/// The physical state of one UAV after a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UavState {
    pub uav: UavId,
    pub step: u64,
    pub pose: MonitorPose,
    /// Fixed flight altitude above ground, metres.
    pub altitude: f64,
    /// Horizontal velocity, m/s.
    pub velocity: [f64; 2],
    /// True when the UAV hit a building or another UAV during the last step and stopped.
    pub collided: bool,
}

impl Validate for UavState {
    fn validate(&self) -> Result<(), ValidationError> {
        monitor_pose("pose", &self.pose)?;
        in_range("altitude", self.altitude, 0.0, 10_000.0)?;
        finite("velocity", self.velocity[0])?;
        finite("velocity", self.velocity[1])
    }
}

impl Message for UavState {
    const KIND: MessageKind = MessageKind::UavState;
    const MAX_BYTES: usize = 256;
}

/// The world advanced to `step`; `live` are the UAVs that exist in it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tick {
    pub step: u64,
    pub sim_time_s: f64,
    pub live: Vec<UavId>,
}

impl Validate for Tick {
    fn validate(&self) -> Result<(), ValidationError> {
        in_range("sim_time_s", self.sim_time_s, 0.0, 1e12)?;
        at_most("live", self.live.len(), MAX_UAVS)
    }
}

impl Message for Tick {
    const KIND: MessageKind = MessageKind::Tick;
    const MAX_BYTES: usize = 64 + 8 * MAX_UAVS;
}

/// The camera of one UAV for one step: the pose and intrinsics its frame is taken with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UavCamera {
    pub uav: UavId,
    pub pose: CameraPose,
    pub intrinsics: Intrinsics,
}

/// Where every UAV's camera is at `step`, published before any frame of the step: what a member's claims are
/// checked against (its report's pose, and that its detections lie in its camera's view).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepCameras {
    pub step: u64,
    pub cameras: Vec<UavCamera>,
}

impl Validate for StepCameras {
    fn validate(&self) -> Result<(), ValidationError> {
        at_most("cameras", self.cameras.len(), MAX_UAVS)?;
        for c in &self.cameras {
            world_point("cameras.pose.position", &c.pose.position)?;
            for v in [c.pose.yaw, c.pose.pitch, c.pose.roll] {
                finite("cameras.pose", v)?;
            }
            let k = &c.intrinsics;
            if k.width == 0 || k.height == 0 || k.width > MAX_IMAGE_SIDE || k.height > MAX_IMAGE_SIDE {
                return Err(ValidationError::new("cameras.intrinsics", "image size out of range"));
            }
            for v in [k.fx, k.fy] {
                in_range("cameras.intrinsics.f", v, 1e-3, 1e6)?;
            }
            for v in [k.cx, k.cy] {
                in_range("cameras.intrinsics.c", v, -1e6, 1e6)?;
            }
        }
        Ok(())
    }
}

impl Message for StepCameras {
    const KIND: MessageKind = MessageKind::StepCameras;
    const MAX_BYTES: usize = 64 + 100 * MAX_UAVS;
}
