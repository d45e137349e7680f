//! What the coordinator's message of step k says about the swarm beyond Δ_i(k), as one agent reads it: J(k),
//! its own marginal contribution m_i(k) = J(k) − J_−i(k) against the swarm's mean, and where the other UAVs'
//! cameras look. The mechanisms that go beyond the paper ([`super::relocate`], [`super::redundancy`]) read
//! nothing else: no map, no object positions.

use convcao_proto::messages::StepContributions;
use convcao_proto::{MonitorPose, UavId};

/// One agent's reading of the swarm at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwarmSignal {
    /// J(k).
    pub score: f64,
    /// m_i(k) of this UAV.
    pub marginal: f64,
    /// Members scored at this step, this UAV included.
    pub members: usize,
    /// Whether no other member contributes less (ties go to the lower id): of several redundant UAVs, only
    /// the least useful one should leave.
    pub least: bool,
    /// How far ahead of the UAV its camera's optical axis meets the ground, metres: h / tan(pitch down).
    pub footprint_ahead_m: f64,
}

impl SwarmSignal {
    /// The signal of UAV `uav` from the swarm's members' `(id, m_j)` and J(k); `None` when `uav` is not among
    /// them or a value is not finite.
    pub fn of(uav: UavId, score: f64, marginals: &[(UavId, f64)], footprint_ahead_m: f64) -> Option<Self> {
        let &(_, marginal) = marginals.iter().find(|(id, _)| *id == uav)?;
        if !(score.is_finite() && marginal.is_finite() && footprint_ahead_m.is_finite()) {
            return None;
        }
        let least = marginals.iter().all(|&(id, m)| id == uav || m > marginal || (m == marginal && id > uav));
        Some(Self { score, marginal, members: marginals.len(), least, footprint_ahead_m })
    }

    /// [`SwarmSignal::of`] over the coordinator's message.
    pub fn from_message(uav: UavId, message: &StepContributions, footprint_ahead_m: f64) -> Option<Self> {
        let marginals: Vec<(UavId, f64)> = message.contributions.iter().map(|c| (c.uav, c.marginal)).collect();
        Self::of(uav, message.score, &marginals, footprint_ahead_m)
    }

    /// m_i(k) ÷ (J(k)/n): 1 for a UAV that adds as much as the mean member; 0 when J(k) = 0.
    pub fn share(&self) -> f64 {
        if self.score > 0.0 { self.marginal * self.members as f64 / self.score } else { 0.0 }
    }
}

/// Where the optical axis of a camera at `pose` meets the ground, `ahead_m` in front of the UAV.
pub fn footprint_centre(pose: &MonitorPose, ahead_m: f64) -> [f64; 2] {
    let (s, c) = pose.yaw.sin_cos();
    [pose.x + ahead_m * c, pose.y + ahead_m * s]
}

/// The ground distance along which a camera pitched `pitch_down_rad` below the horizon at `altitude_m` looks
/// ahead; 0 for a camera looking straight down or not down at all.
pub fn footprint_ahead(altitude_m: f64, pitch_down_rad: f64) -> f64 {
    let t = pitch_down_rad.tan();
    if altitude_m.is_finite() && t.is_finite() && t > 1e-3 && pitch_down_rad < std::f64::consts::FRAC_PI_2 {
        altitude_m / t
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_least_contributing_member_is_the_one_with_the_smallest_marginal_ties_to_the_lower_id() {
        let m = [(UavId(0), 3.0), (UavId(1), 0.0), (UavId(2), 0.0), (UavId(3), 5.0)];
        let s = |id| SwarmSignal::of(UavId(id), 8.0, &m, 14.0).unwrap();
        assert!(s(1).least && !s(2).least && !s(0).least && !s(3).least);
        assert_eq!(s(3).share(), 5.0 * 4.0 / 8.0);
        assert_eq!(s(1).share(), 0.0);
        assert!(SwarmSignal::of(UavId(9), 8.0, &m, 14.0).is_none(), "not a member");
        assert!(SwarmSignal::of(UavId(0), f64::NAN, &m, 14.0).is_none());
        assert_eq!(SwarmSignal::of(UavId(0), 0.0, &m, 14.0).unwrap().share(), 0.0, "nothing seen: no share");
    }

    #[test]
    fn a_camera_pitched_45_degrees_looks_one_altitude_ahead() {
        assert!((footprint_ahead(14.0, 45f64.to_radians()) - 14.0).abs() < 1e-9);
        assert_eq!(footprint_ahead(14.0, 0.0), 0.0);
        let c = footprint_centre(&MonitorPose::new(1.0, 2.0, std::f64::consts::FRAC_PI_2), 10.0);
        assert!((c[0] - 1.0).abs() < 1e-9 && (c[1] - 12.0).abs() < 1e-9);
    }
}
