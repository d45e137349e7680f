//! Plain geometry shared by every crate: world points, monitor poses, UAV ids, angle wrapping.
//!
//! World frame: x east, y north, z up, metres; yaw in radians, counter-clockwise from +x.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;

/// Identifies one UAV (and its agent process) within a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct UavId(pub u32);

impl fmt::Display for UavId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// A point in the world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Point3 {
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }

    pub fn distance_squared(&self, other: &Point3) -> f64 {
        let (dx, dy, dz) = (self.x - other.x, self.y - other.y, self.z - other.z);
        dx * dx + dy * dy + dz * dz
    }

    pub fn distance(&self, other: &Point3) -> f64 {
        self.distance_squared(other).sqrt()
    }

    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

/// The decision variable of one UAV, x_i = [x, y, yaw] ∈ ℝ² × S¹ (the paper's eq. 1); the altitude is fixed
/// per UAV and is not part of it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MonitorPose {
    pub x: f64,
    pub y: f64,
    /// Radians, kept in (−π, π] by [`MonitorPose::new`].
    pub yaw: f64,
}

impl MonitorPose {
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw: wrap_angle(yaw) }
    }

    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }

    /// Horizontal distance to another pose, metres.
    pub fn planar_distance(&self, other: &MonitorPose) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// Signed smallest rotation from `other.yaw` to `self.yaw`, in (−π, π].
    pub fn yaw_difference(&self, other: &MonitorPose) -> f64 {
        wrap_angle(self.yaw - other.yaw)
    }
}

/// Wraps an angle into (−π, π]. Non-finite input comes back unchanged, for the caller's validation to catch.
pub fn wrap_angle(a: f64) -> f64 {
    if !a.is_finite() {
        return a;
    }
    let mut w = a.rem_euclid(2.0 * PI); // [0, 2π)
    if w > PI {
        w -= 2.0 * PI;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-7.0 * PI) - PI).abs() < 1e-9);
        assert!((wrap_angle(0.1 + 4.0 * PI) - 0.1).abs() < 1e-12);
        assert!(wrap_angle(f64::NAN).is_nan());
    }

    #[test]
    fn yaw_difference_takes_the_short_way_round() {
        let a = MonitorPose::new(0.0, 0.0, 179f64.to_radians());
        let b = MonitorPose::new(0.0, 0.0, -179f64.to_radians());
        assert!((b.yaw_difference(&a) - 2f64.to_radians()).abs() < 1e-12);
        assert!((a.yaw_difference(&b) + 2f64.to_radians()).abs() < 1e-12);
    }
}
