//! The pinhole camera fixed on a UAV: pose, intrinsics, projection and per-pixel rays.
//!
//! Camera frame: x right, y down, z forward (optical axis). The camera looks along the UAV's yaw, pitched down.

use convcao_proto::Point3;
use convcao_proto::messages::{CameraPose, Intrinsics, MAX_IMAGE_SIDE};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The camera's fixed parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSpec {
    pub width: u32,
    pub height: u32,
    /// Horizontal field of view, degrees.
    pub hfov_deg: f64,
    /// Pitch below the horizon, degrees.
    pub pitch_down_deg: f64,
}

impl Default for CameraSpec {
    fn default() -> Self {
        Self { width: 320, height: 240, hfov_deg: 90.0, pitch_down_deg: 45.0 }
    }
}

#[derive(Debug, Clone, PartialEq, Error)]
#[error("camera `{field}`: {reason}")]
pub struct CameraSpecError {
    pub field: &'static str,
    pub reason: String,
}

impl CameraSpec {
    pub fn validate(&self) -> Result<(), CameraSpecError> {
        let bad = |field, reason: String| Err(CameraSpecError { field, reason });
        for (field, side) in [("width", self.width), ("height", self.height)] {
            if !(8..=MAX_IMAGE_SIDE).contains(&side) {
                return bad(field, format!("{side} px is outside 8..={MAX_IMAGE_SIDE}"));
            }
        }
        if !(10.0..=150.0).contains(&self.hfov_deg) {
            return bad("hfov_deg", format!("{}° is outside 10..=150", self.hfov_deg));
        }
        if !(0.0..=90.0).contains(&self.pitch_down_deg) {
            return bad("pitch_down_deg", format!("{}° is outside 0..=90", self.pitch_down_deg));
        }
        Ok(())
    }

    pub fn intrinsics(&self) -> Intrinsics {
        let f = self.width as f64 / 2.0 / (self.hfov_deg.to_radians() / 2.0).tan();
        Intrinsics {
            width: self.width,
            height: self.height,
            fx: f,
            fy: f,
            cx: self.width as f64 / 2.0,
            cy: self.height as f64 / 2.0,
        }
    }
}

/// A posed camera.
#[derive(Debug, Clone)]
pub struct Camera {
    pub spec: CameraSpec,
    pub k: Intrinsics,
    pub position: Point3,
    pub yaw: f64,
    /// Columns: the camera's right, down and forward axes in the world frame.
    axes: [[f64; 3]; 3],
}

impl Camera {
    pub fn new(spec: CameraSpec, position: Point3, yaw: f64) -> Self {
        let pose = CameraPose { position, yaw, pitch: -spec.pitch_down_deg.to_radians(), roll: 0.0 };
        // The wire's camera model, so that what the simulator renders is what an agent unprojects.
        Self { spec, k: spec.intrinsics(), position, yaw, axes: convcao_proto::camera::axes(&pose) }
    }

    pub fn pose(&self) -> CameraPose {
        CameraPose { position: self.position, yaw: self.yaw, pitch: -self.spec.pitch_down_deg.to_radians(), roll: 0.0 }
    }

    /// World point → camera frame.
    pub fn to_camera(&self, p: &Point3) -> [f64; 3] {
        let d = [p.x - self.position.x, p.y - self.position.y, p.z - self.position.z];
        std::array::from_fn(|i| self.axes[i][0] * d[0] + self.axes[i][1] * d[1] + self.axes[i][2] * d[2])
    }

    /// Camera-frame direction → world frame.
    pub fn to_world_dir(&self, c: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|j| self.axes[0][j] * c[0] + self.axes[1][j] * c[1] + self.axes[2][j] * c[2])
    }

    /// The ray through pixel coordinates (u, v) (pixel centres at +0.5), camera frame, with z = 1.
    pub fn ray_camera(&self, u: f64, v: f64) -> [f64; 3] {
        [(u - self.k.cx) / self.k.fx, (v - self.k.cy) / self.k.fy, 1.0]
    }

    /// The world point at range `range` (metres along the ray) through pixel (u, v): what a depth image unprojects to.
    pub fn unproject(&self, u: f64, v: f64, range: f64) -> Point3 {
        let c = self.ray_camera(u, v);
        let n = (c[0] * c[0] + c[1] * c[1] + 1.0).sqrt();
        let w = self.to_world_dir(c);
        Point3::new(
            self.position.x + w[0] * range / n,
            self.position.y + w[1] * range / n,
            self.position.z + w[2] * range / n,
        )
    }

    /// Pixel coordinates of a camera-frame point in front of the camera.
    pub fn project_camera(&self, c: [f64; 3]) -> (f64, f64) {
        (self.k.fx * c[0] / c[2] + self.k.cx, self.k.fy * c[1] / c[2] + self.k.cy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optical_axis_and_unprojection() {
        let cam = Camera::new(CameraSpec::default(), Point3::new(0.0, 0.0, 14.0), 0.0);
        assert!((cam.k.fx - 160.0).abs() < 1e-9);
        let c = cam.to_camera(&Point3::new(14.0, 0.0, 0.0));
        assert!(c[0].abs() < 1e-9 && c[1].abs() < 1e-9 && (c[2] - 14.0 * 2f64.sqrt()).abs() < 1e-9);
        let p = cam.unproject(160.0, 120.0, 14.0 * 2f64.sqrt());
        assert!(p.distance(&Point3::new(14.0, 0.0, 0.0)) < 1e-9);
        // A point to the camera's right (−y when looking along +x) projects right of centre.
        let (u, _) = cam.project_camera(cam.to_camera(&Point3::new(14.0, -3.0, 0.0)));
        assert!(u > 160.0);
        assert!(CameraSpec { width: 4096, ..Default::default() }.validate().is_err());
    }
}
