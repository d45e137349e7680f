//! The camera model of the wire: how a pixel and its depth become a world point, for any process that reads a
//! [`SensorFrame`](crate::messages::SensorFrame).
//!
//! Camera frame: x right, y down, z forward. The camera's forward axis is (cos ψ cos θ, sin ψ cos θ, sin θ) for
//! yaw ψ and pitch θ (negative looking down), its right axis (sin ψ, −cos ψ, 0) rotated by the roll about the
//! forward axis; pixel centres sit at integer + 0.5; depth is the range along the pixel's ray.

use crate::Point3;
use crate::messages::{CameraPose, Intrinsics};

/// The camera's right, down and forward axes in the world frame.
pub fn axes(pose: &CameraPose) -> [[f64; 3]; 3] {
    let (sy, cy) = pose.yaw.sin_cos();
    let (sp, cp) = pose.pitch.sin_cos();
    let forward = [cy * cp, sy * cp, sp];
    let right0 = [sy, -cy, 0.0];
    // down = forward × right, before roll.
    let down0 = [
        forward[1] * right0[2] - forward[2] * right0[1],
        forward[2] * right0[0] - forward[0] * right0[2],
        forward[0] * right0[1] - forward[1] * right0[0],
    ];
    let (sr, cr) = pose.roll.sin_cos();
    let right: [f64; 3] = std::array::from_fn(|i| cr * right0[i] + sr * down0[i]);
    let down: [f64; 3] = std::array::from_fn(|i| -sr * right0[i] + cr * down0[i]);
    [right, down, forward]
}

/// The world point at `range` metres along the ray through pixel coordinates (u, v).
pub fn unproject(pose: &CameraPose, k: &Intrinsics, u: f64, v: f64, range: f64) -> Point3 {
    Unprojection::new(pose, k).at(u, v, range)
}

/// [`unproject`] for many pixels of one frame: the axes' trigonometry once, not per pixel (the same numbers).
#[derive(Debug, Clone, Copy)]
pub struct Unprojection {
    axes: [[f64; 3]; 3],
    origin: Point3,
    k: Intrinsics,
}

impl Unprojection {
    pub fn new(pose: &CameraPose, k: &Intrinsics) -> Self {
        Self { axes: axes(pose), origin: pose.position, k: *k }
    }

    /// The world point at `range` metres along the ray through pixel coordinates (u, v).
    pub fn at(&self, u: f64, v: f64, range: f64) -> Point3 {
        let (k, a) = (&self.k, &self.axes);
        let c = [(u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0];
        let n = (c[0] * c[0] + c[1] * c[1] + 1.0).sqrt();
        let w: [f64; 3] = std::array::from_fn(|j| (a[0][j] * c[0] + a[1][j] * c[1] + a[2][j] * c[2]) * range / n);
        Point3::new(self.origin.x + w[0], self.origin.y + w[1], self.origin.z + w[2])
    }
}

/// Where a world point appears in the image, pixel coordinates (u, v); `None` when it is not in front of the camera.
pub fn project(pose: &CameraPose, k: &Intrinsics, p: &Point3) -> Option<(f64, f64)> {
    let a = axes(pose);
    let d = [p.x - pose.position.x, p.y - pose.position.y, p.z - pose.position.z];
    let along = |axis: &[f64; 3]| axis[0] * d[0] + axis[1] * d[1] + axis[2] * d[2];
    let (x, y, z) = (along(&a[0]), along(&a[1]), along(&a[2]));
    (z > 1e-9 && z.is_finite()).then(|| (k.fx * x / z + k.cx, k.fy * y / z + k.cy))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looking_down_at_45_degrees() {
        let pose = CameraPose {
            position: Point3::new(0.0, 0.0, 14.0),
            yaw: 0.0,
            pitch: -std::f64::consts::FRAC_PI_4,
            roll: 0.0,
        };
        let k = Intrinsics { width: 320, height: 240, fx: 160.0, fy: 160.0, cx: 160.0, cy: 120.0 };
        let p = unproject(&pose, &k, 160.0, 120.0, 14.0 * 2f64.sqrt());
        assert!(p.distance(&Point3::new(14.0, 0.0, 0.0)) < 1e-9);
        // Right of the image centre is −y when looking along +x; below it is nearer.
        assert!(unproject(&pose, &k, 300.0, 120.0, 20.0).y < 0.0);
        let a = axes(&pose);
        assert!((a[1][2] + std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12, "down has a downward component");
    }

    #[test]
    fn project_undoes_unproject() {
        let pose = CameraPose { position: Point3::new(3.0, -7.0, 15.5), yaw: 2.3, pitch: -0.8, roll: 0.01 };
        let k = Intrinsics { width: 320, height: 240, fx: 160.0, fy: 160.0, cx: 160.0, cy: 120.0 };
        for (u, v, range) in [(0.5, 0.5, 10.0), (160.0, 120.0, 30.0), (319.5, 239.5, 80.0)] {
            let (pu, pv) = project(&pose, &k, &unproject(&pose, &k, u, v, range)).unwrap();
            assert!((pu - u).abs() < 1e-9 && (pv - v).abs() < 1e-9, "({u}, {v}) came back as ({pu}, {pv})");
        }
        assert_eq!(project(&pose, &k, &pose.position), None, "the camera's own centre is not in front of it");
    }

    #[test]
    fn one_unprojection_per_frame_gives_the_same_points_bit_for_bit() {
        let pose = CameraPose { position: Point3::new(3.0, -7.0, 15.5), yaw: 2.3, pitch: -0.8, roll: 0.01 };
        let k = Intrinsics { width: 320, height: 240, fx: 160.0, fy: 160.0, cx: 160.0, cy: 120.0 };
        let ray = Unprojection::new(&pose, &k);
        for (u, v, d) in [(0.5, 0.5, 3.0), (160.0, 120.0, 20.0), (319.5, 239.5, 149.0), (17.5, 201.5, 0.25)] {
            let (a, b) = (unproject(&pose, &k, u, v, d), ray.at(u, v, d));
            assert_eq!((a.x.to_bits(), a.y.to_bits(), a.z.to_bits()), (b.x.to_bits(), b.y.to_bits(), b.z.to_bits()));
        }
    }
}
