//! A soft redundancy signal in Algorithm 2's choice rule: candidates whose camera footprint lies on another
//! UAV's are marked down.
//!
//! ```text
//! j* = argmax_j  Ĵ_i(x^(j)) − λ · (J/n) · Σ_{o ≠ i} κ(‖f(x^(j)) − f(x_o)‖ / R),    κ(t) = max(0, 1 − t)²
//! ```
//!
//! f(x) is where the optical axis at x meets the ground ([`super::signal::footprint_centre`]), R the
//! `radius_m` within which two footprints count as overlapping, λ the `weight`, J/n the swarm's mean share
//! (so that λ is scale-free). A UAV whose estimator is steep (it sees what nobody else does) barely feels the
//! term; a redundant UAV, whose Ĵ_i is flat, is pushed off the shared ground instead of wandering on it.

use super::signal::{SwarmSignal, footprint_centre};
use convcao_proto::MonitorPose;
use serde::{Deserialize, Serialize};

/// The `[algorithm.redundancy]` section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RedundancyParams {
    pub enabled: bool,
    /// λ, in units of the swarm's mean share J/n.
    pub weight: f64,
    /// R, metres.
    pub radius_m: f64,
}

impl RedundancyParams {
    /// Off: the paper's choice rule.
    pub const OFF: RedundancyParams = RedundancyParams { enabled: false, weight: 0.1, radius_m: 20.0 };

    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if !(self.weight >= 0.0 && self.weight <= 100.0) {
            return Err(("redundancy.weight", format!("{} is not in [0, 100]", self.weight)));
        }
        if !(self.radius_m > 0.0 && self.radius_m <= 1000.0) {
            return Err(("redundancy.radius_m", format!("{} is not in (0, 1000] m", self.radius_m)));
        }
        Ok(())
    }

    /// The penalty of `candidate` given the other UAVs' poses and the step's signal; 0 when off.
    pub fn penalty(&self, candidate: &MonitorPose, others: &[MonitorPose], signal: Option<&SwarmSignal>) -> f64 {
        let Some(s) = signal.filter(|_| self.enabled) else { return 0.0 };
        if s.score <= 0.0 || s.members == 0 {
            return 0.0;
        }
        let mine = footprint_centre(candidate, s.footprint_ahead_m);
        let overlap: f64 = others
            .iter()
            .map(|o| {
                let f = footprint_centre(o, s.footprint_ahead_m);
                let t = (f[0] - mine[0]).hypot(f[1] - mine[1]) / self.radius_m;
                (1.0 - t).max(0.0).powi(2)
            })
            .sum();
        self.weight * s.score / s.members as f64 * overlap
    }
}

impl Default for RedundancyParams {
    fn default() -> Self {
        Self::OFF
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::UavId;

    #[test]
    fn only_candidates_looking_at_another_uavs_ground_pay() {
        let s = SwarmSignal::of(UavId(0), 8.0, &[(UavId(0), 0.0), (UavId(1), 8.0)], 10.0).unwrap();
        let r = RedundancyParams { enabled: true, weight: 0.5, radius_m: 20.0 };
        let other = [MonitorPose::new(0.0, 0.0, 0.0)]; // looks at (10, 0)
        let same = r.penalty(&MonitorPose::new(0.0, 1.0, 0.0), &other, Some(&s));
        let facing_away = r.penalty(&MonitorPose::new(0.0, 1.0, std::f64::consts::PI), &other, Some(&s));
        let far = r.penalty(&MonitorPose::new(0.0, 40.0, 0.0), &other, Some(&s));
        assert!(same > 1.8 && same <= 0.5 * 8.0 / 2.0, "{same}");
        assert!(facing_away == 0.0 && far == 0.0, "{facing_away} {far}");
        assert_eq!(RedundancyParams::OFF.penalty(&MonitorPose::new(0.0, 1.0, 0.0), &other, Some(&s)), 0.0);
        assert_eq!(r.penalty(&MonitorPose::new(0.0, 1.0, 0.0), &other, None), 0.0);
    }
}
