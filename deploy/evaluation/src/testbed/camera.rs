//! The test bed's camera and detector model.

use convcao_proto::{MonitorPose, Point3};

/// A pinhole camera fixed on the UAV, pitched down, with the detector's confidence model.
#[derive(Debug, Clone, Copy)]
pub struct Camera {
    /// tan(hFOV/2).
    tan_half_h: f64,
    /// tan(vFOV/2).
    tan_half_v: f64,
    pitch_down: f64,
    /// Range scale of the confidence, metres.
    range_scale_m: f64,
}

impl Camera {
    /// 90° horizontal FOV, the vertical FOV of a 320×240 image, pitched 45° down, 30 m range scale.
    pub fn test_bed() -> Self {
        let tan_half_h = 45f64.to_radians().tan();
        Self { tan_half_h, tan_half_v: tan_half_h * 240.0 / 320.0, pitch_down: 45f64.to_radians(), range_scale_m: 30.0 }
    }

    /// The camera's pitch below the horizon, radians.
    pub fn pitch_down(&self) -> f64 {
        self.pitch_down
    }

    /// Confidence of an object at `object` for a UAV at `pose`, altitude `altitude`:
    /// 0 outside the frustum, else exp(−(r/30)²)·(1 − (u² + v²)/4).
    pub fn confidence(&self, pose: &MonitorPose, altitude: f64, object: &Point3) -> f64 {
        let (sy, cy) = pose.yaw.sin_cos();
        let (sp, cp) = self.pitch_down.sin_cos();
        let v = [object.x - pose.x, object.y - pose.y, object.z - altitude];
        let forward = [cy * cp, sy * cp, -sp];
        let right = [sy, -cy, 0.0];
        let down = [-cy * sp, -sy * sp, -cp];
        let dot = |a: [f64; 3]| a[0] * v[0] + a[1] * v[1] + a[2] * v[2];
        let depth = dot(forward);
        if depth <= 0.0 {
            return 0.0;
        }
        let u = dot(right) / depth / self.tan_half_h;
        let w = dot(down) / depth / self.tan_half_v;
        if u.abs() > 1.0 || w.abs() > 1.0 {
            return 0.0;
        }
        let r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        (-r2 / (self.range_scale_m * self.range_scale_m)).exp() * (1.0 - (u * u + w * w) / 4.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optical_axis_hits_the_ground_one_altitude_ahead() {
        let cam = Camera::test_bed();
        let pose = MonitorPose::new(0.0, 0.0, 0.0);
        let on_axis = cam.confidence(&pose, 14.0, &Point3::new(14.0, 0.0, 0.0));
        let r2: f64 = 14.0 * 14.0 * 2.0;
        assert!((on_axis - (-r2 / 900.0).exp()).abs() < 1e-12, "centre of the image: no edge penalty");
        assert_eq!(cam.confidence(&pose, 14.0, &Point3::new(-5.0, 0.0, 0.0)), 0.0, "behind");
        assert_eq!(cam.confidence(&pose, 14.0, &Point3::new(0.5, 0.0, 0.0)), 0.0, "below the frame's bottom edge");
        assert_eq!(cam.confidence(&pose, 14.0, &Point3::new(14.0, 30.0, 0.0)), 0.0, "outside the 90° cone");
        let turned = MonitorPose::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        assert!((cam.confidence(&turned, 14.0, &Point3::new(0.0, 14.0, 0.0)) - on_axis).abs() < 1e-12);
        // At the left edge (u = −1 … just inside) the confidence loses a quarter.
        let edge = cam.confidence(&pose, 14.0, &Point3::new(14.0, 19.79, 0.0));
        assert!(edge > 0.0 && edge < on_axis * 0.8);
    }
}
