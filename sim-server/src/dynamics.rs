//! Multirotor dynamics at a fixed altitude: bounded speed, acceleration and yaw rate, flying towards the
//! commanded (x, y, yaw); a collision with a building or another UAV stops the UAV where it was.

use convcao_proto::MonitorPose;
use serde::{Deserialize, Serialize};

/// Limits of the airframe.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AirframeLimits {
    pub max_speed_mps: f64,
    pub max_accel_mps2: f64,
    pub max_yaw_rate_dps: f64,
    /// Radius of the airframe for collisions, metres.
    pub radius_m: f64,
}

impl Default for AirframeLimits {
    fn default() -> Self {
        // In a 2 s step: 4 m from rest to rest, so one step flies the paper's 3.5 m; 60° of yaw.
        Self { max_speed_mps: 5.0, max_accel_mps2: 4.0, max_yaw_rate_dps: 30.0, radius_m: 0.6 }
    }
}

/// Physical state of one UAV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uav {
    pub pose: MonitorPose,
    pub altitude: f64,
    pub velocity: [f64; 2],
    pub target: MonitorPose,
    pub collided: bool,
}

impl Uav {
    pub fn new(pose: MonitorPose, altitude: f64) -> Self {
        Self { pose, altitude, velocity: [0.0; 2], target: pose, collided: false }
    }

    /// Advances by `h` seconds towards the target. `blocked(x, y)` says whether the airframe at (x, y) would
    /// touch something; then the UAV stops where it is and reports the collision.
    pub fn advance(&mut self, h: f64, limits: &AirframeLimits, blocked: impl Fn(f64, f64) -> bool) {
        let (dx, dy) = (self.target.x - self.pose.x, self.target.y - self.pose.y);
        let dist = dx.hypot(dy);
        // Desired velocity: towards the target, no faster than what can still brake in time.
        // (Braking is planned at 90 % of the limit so the discrete update settles without overshooting.)
        let speed = limits.max_speed_mps.min((1.8 * limits.max_accel_mps2 * dist).sqrt()).min(dist / h);
        let want = if dist > 1e-9 { [dx / dist * speed, dy / dist * speed] } else { [0.0, 0.0] };
        let (ax, ay) = ((want[0] - self.velocity[0]) / h, (want[1] - self.velocity[1]) / h);
        let a = ax.hypot(ay);
        let scale = if a > limits.max_accel_mps2 { limits.max_accel_mps2 / a } else { 1.0 };
        let v = [self.velocity[0] + ax * scale * h, self.velocity[1] + ay * scale * h];
        let (nx, ny) = (self.pose.x + v[0] * h, self.pose.y + v[1] * h);
        let max_turn = limits.max_yaw_rate_dps.to_radians() * h;
        let turn = self.target.yaw_difference(&self.pose).clamp(-max_turn, max_turn);
        if blocked(nx, ny) {
            self.velocity = [0.0; 2];
            self.collided = true;
        } else {
            self.pose = MonitorPose::new(nx, ny, self.pose.yaw + turn);
            self.velocity = v;
        }
        if self.collided {
            self.pose = MonitorPose::new(self.pose.x, self.pose.y, self.pose.yaw + turn);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flies_three_and_a_half_metres_in_one_step_within_limits() {
        let limits = AirframeLimits::default();
        let mut uav = Uav::new(MonitorPose::new(0.0, 0.0, 0.0), 14.0);
        uav.target = MonitorPose::new(3.5, 0.0, 10f64.to_radians());
        let mut last = uav;
        for _ in 0..40 {
            uav.advance(0.05, &limits, |_, _| false);
            let dv = (uav.velocity[0] - last.velocity[0]).hypot(uav.velocity[1] - last.velocity[1]);
            assert!(dv / 0.05 <= limits.max_accel_mps2 + 1e-9);
            assert!(uav.velocity[0].hypot(uav.velocity[1]) <= limits.max_speed_mps + 1e-9);
            last = uav;
        }
        assert!(uav.pose.planar_distance(&uav.target) < 0.05, "{:?}", uav.pose);
        assert!(uav.pose.yaw_difference(&uav.target).abs() < 1e-9);
        assert!(!uav.collided);
    }

    #[test]
    fn stops_and_reports_a_collision() {
        let mut uav = Uav::new(MonitorPose::new(0.0, 0.0, 0.0), 14.0);
        uav.target = MonitorPose::new(10.0, 0.0, 0.0);
        for _ in 0..100 {
            uav.advance(0.05, &AirframeLimits::default(), |x, _| x > 2.0);
        }
        assert!(uav.collided);
        assert!(uav.pose.x <= 2.0 && uav.pose.x > 1.0);
        assert_eq!(uav.velocity, [0.0, 0.0]);
    }
}
