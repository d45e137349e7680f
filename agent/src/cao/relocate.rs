//! Relocation of a UAV that contributes nothing: the remedy for the paper's one failure mode.
//!
//! When two UAVs settle on one hot spot, the one that sees the spot less well has m_i = J − J_−i ≈ 0: every
//! object it sees, another UAV sees better. Its Δ_i is then ≈ 0 at every pose near the spot, its estimator is
//! flat, and Algorithm 2's argmax degenerates into a random walk whose steps shrink with α(k) — it never
//! reaches the unwatched spot tens of metres away (on the test bed, about 60 m between hot spots against 28 m
//! RMS in 300 steps).
//!
//! The rule, local to the agent and fed only by the coordinator's few numbers ([`SwarmSignal`]):
//! 1. a UAV whose share m_i/(J/n) stays at or below `share_threshold` for `patience_steps` consecutive steps,
//!    while no other member contributes less, relocates;
//! 2. its destination is the point of the operational area farthest from every other UAV's camera footprint
//!    (`destinations` points drawn in the area, the best kept): the least-watched ground it can know of
//!    without a map;
//! 3. it flies there at full stride, camera ahead, within the same constraints, forgetting the samples of
//!    the crowded spot;
//! 4. the excursion ends as soon as its share rises above the threshold (it found ground nobody else sees),
//!    when its footprint reaches the destination, or after `max_excursion_steps`; Algorithm 2 then resumes
//!    with α(k) back at its start (see [`super::Cao`]).

use super::signal::{SwarmSignal, footprint_centre};
use convcao_proto::{MonitorPose, OperationalArea};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

/// The `[algorithm.relocation]` section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RelocationParams {
    pub enabled: bool,
    /// W: consecutive low-share steps before the UAV leaves.
    pub patience_steps: u32,
    /// τ: a share m_i/(J/n) at or below this counts as contributing nothing.
    pub share_threshold: f64,
    /// The longest excursion, steps.
    pub max_excursion_steps: u32,
    /// Points drawn in the area when choosing a destination.
    pub destinations: usize,
}

impl RelocationParams {
    /// Off: the paper's Algorithm 2.
    pub const OFF: RelocationParams = RelocationParams {
        enabled: false,
        patience_steps: 10,
        share_threshold: 0.1,
        max_excursion_steps: 40,
        destinations: 64,
    };

    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if !(1..=100_000).contains(&self.patience_steps) {
            return Err(("relocation.patience_steps", format!("{} is outside 1..=100000", self.patience_steps)));
        }
        if !(self.share_threshold >= 0.0 && self.share_threshold <= 1.0) {
            return Err(("relocation.share_threshold", format!("{} is not in [0, 1]", self.share_threshold)));
        }
        if !(1..=100_000).contains(&self.max_excursion_steps) {
            let v = self.max_excursion_steps;
            return Err(("relocation.max_excursion_steps", format!("{v} is outside 1..=100000")));
        }
        if !(1..=10_000).contains(&self.destinations) {
            return Err(("relocation.destinations", format!("{} is outside 1..=10000", self.destinations)));
        }
        Ok(())
    }
}

impl Default for RelocationParams {
    fn default() -> Self {
        Self { enabled: true, ..Self::OFF }
    }
}

/// Where the rule stands for one UAV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Algorithm 2, counting consecutive low-share steps.
    Search { low_steps: u32 },
    /// Flying to `destination` for `steps` steps so far.
    Excursion { destination: [f64; 2], steps: u32 },
}

/// What the rule says at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Let Algorithm 2 decide.
    Search,
    /// An excursion starts now: forget the window, then head for the destination.
    Leave([f64; 2]),
    /// Keep heading for the destination.
    Travel([f64; 2]),
    /// The excursion is over: Algorithm 2 resumes from full stride.
    Arrive,
}

/// The rule's state for one UAV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relocation {
    pub params: RelocationParams,
    pub phase: Phase,
}

/// What a destination choice sees: the area and the other UAVs' camera footprints.
pub struct Ground<'a> {
    pub area: &'a OperationalArea,
    pub margin_m: f64,
    pub others: &'a [MonitorPose],
}

impl Relocation {
    pub fn new(params: RelocationParams) -> Self {
        Self { params, phase: Phase::Search { low_steps: 0 } }
    }

    /// One step of the rule at `current`, with the step's signal (`None` when the coordinator sent none).
    pub fn step(
        &mut self,
        current: &MonitorPose,
        signal: Option<&SwarmSignal>,
        ground: &Ground<'_>,
        rng: &mut impl Rng,
    ) -> Verdict {
        let p = self.params;
        if !p.enabled {
            return Verdict::Search;
        }
        let ahead = signal.map_or(0.0, |s| s.footprint_ahead_m);
        let low = signal.map(|s| s.share() <= p.share_threshold);
        match self.phase {
            Phase::Search { low_steps } => {
                let low_steps = match (low, signal) {
                    (Some(true), Some(s)) if s.least => low_steps + 1,
                    (None, _) => low_steps,
                    _ => 0,
                };
                if low_steps < p.patience_steps {
                    self.phase = Phase::Search { low_steps };
                    return Verdict::Search;
                }
                let destination = least_watched(ground, ahead, p.destinations, rng).unwrap_or([current.x, current.y]);
                self.phase = Phase::Excursion { destination, steps: 0 };
                Verdict::Leave(destination)
            }
            Phase::Excursion { destination, steps } => {
                let steps = steps + 1;
                let reached = {
                    let f = footprint_centre(current, ahead);
                    (f[0] - destination[0]).hypot(f[1] - destination[1]) <= ahead.max(1.0)
                        || (current.x - destination[0]).hypot(current.y - destination[1]) <= 1.0
                };
                if low == Some(false) || reached || steps >= p.max_excursion_steps {
                    self.phase = Phase::Search { low_steps: 0 };
                    return Verdict::Arrive;
                }
                self.phase = Phase::Excursion { destination, steps };
                Verdict::Travel(destination)
            }
        }
    }
}

/// Of `count` points drawn uniformly in the area (inside its margin), the one farthest from every other
/// UAV's footprint centre; `None` when the area has no room or no point could be drawn.
pub fn least_watched(ground: &Ground<'_>, ahead_m: f64, count: usize, rng: &mut impl Rng) -> Option<[f64; 2]> {
    let ([x0, y0], [x1, y1]) = ground.area.bounding_box();
    if !(x1 > x0 && y1 > y0) {
        return None;
    }
    let watched: Vec<[f64; 2]> = ground.others.iter().map(|o| footprint_centre(o, ahead_m)).collect();
    let mut best: Option<([f64; 2], f64)> = None;
    let mut drawn = 0;
    // Rejection sampling; a bounded number of tries so that a sliver of an area cannot stall the agent.
    for _ in 0..count.saturating_mul(20) {
        if drawn == count {
            break;
        }
        let p = [rng.random_range(x0..x1), rng.random_range(y0..y1)];
        if !ground.area.contains_with_margin(p[0], p[1], ground.margin_m) {
            continue;
        }
        drawn += 1;
        let clearance = watched.iter().map(|w| (w[0] - p[0]).hypot(w[1] - p[1])).fold(f64::INFINITY, f64::min);
        if best.is_none_or(|(_, c)| clearance > c) {
            best = Some((p, clearance));
        }
    }
    best.map(|(p, _)| p)
}

/// The candidate that brings the UAV nearest to `destination`, its camera turned toward it: distance to the
/// destination plus `yaw_weight_m_per_rad` × the angle between the camera and the bearing to the destination.
pub fn toward(destination: [f64; 2], candidates: &[MonitorPose], yaw_weight_m_per_rad: f64) -> Option<MonitorPose> {
    let cost = |c: &MonitorPose| {
        let (dx, dy) = (destination[0] - c.x, destination[1] - c.y);
        let off_bearing = if dx.hypot(dy) > 1e-6 { convcao_proto::wrap_angle(dy.atan2(dx) - c.yaw).abs() } else { 0.0 };
        dx.hypot(dy) + yaw_weight_m_per_rad * off_bearing
    };
    candidates.iter().copied().min_by(|a, b| cost(a).total_cmp(&cost(b)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::UavId;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn signal(marginal: f64, least: bool) -> SwarmSignal {
        let mut s = SwarmSignal::of(UavId(0), 20.0, &[(UavId(0), marginal), (UavId(1), 10.0)], 14.0).unwrap();
        s.least = least;
        s
    }

    #[test]
    fn a_uav_that_adds_nothing_leaves_for_the_ground_nobody_watches_and_resumes_when_it_finds_some() {
        let area = OperationalArea::Circle { center: [0.0, 0.0], radius: 70.0 };
        let others = [MonitorPose::new(40.0, 0.0, 0.0)];
        let ground = Ground { area: &area, margin_m: 1.0, others: &others };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut r = Relocation::new(RelocationParams { patience_steps: 3, ..Default::default() });
        let here = MonitorPose::new(38.0, 2.0, 0.0);
        assert_eq!(r.step(&here, Some(&signal(5.0, true)), &ground, &mut rng), Verdict::Search, "it contributes");
        assert_eq!(r.step(&here, Some(&signal(0.0, true)), &ground, &mut rng), Verdict::Search);
        assert_eq!(r.step(&here, Some(&signal(0.0, false)), &ground, &mut rng), Verdict::Search, "another adds less");
        for _ in 0..2 {
            assert_eq!(r.step(&here, Some(&signal(0.0, true)), &ground, &mut rng), Verdict::Search);
        }
        assert_eq!(r.step(&here, None, &ground, &mut rng), Verdict::Search, "no signal: no evidence either way");
        let Verdict::Leave(to) = r.step(&here, Some(&signal(0.0, true)), &ground, &mut rng) else { panic!() };
        // The other UAV's camera looks at (54, 0): the destination lies across the area from it.
        assert!(to[0] < -30.0 && area.contains_with_margin(to[0], to[1], 1.0), "{to:?}");
        assert_eq!(r.step(&here, Some(&signal(0.0, true)), &ground, &mut rng), Verdict::Travel(to));
        assert_eq!(r.step(&here, Some(&signal(4.0, true)), &ground, &mut rng), Verdict::Arrive, "found its own");
        assert_eq!(r.phase, Phase::Search { low_steps: 0 });
    }

    #[test]
    fn an_excursion_ends_at_the_destination_or_after_its_longest() {
        let area = OperationalArea::Circle { center: [0.0, 0.0], radius: 70.0 };
        let ground = Ground { area: &area, margin_m: 1.0, others: &[] };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let params = RelocationParams { patience_steps: 1, max_excursion_steps: 3, ..Default::default() };
        let mut r = Relocation::new(params);
        let here = MonitorPose::new(0.0, 0.0, 0.0);
        assert!(matches!(r.step(&here, Some(&signal(0.0, true)), &ground, &mut rng), Verdict::Leave(_)));
        assert!(matches!(r.step(&here, Some(&signal(0.0, true)), &ground, &mut rng), Verdict::Travel(_)));
        assert!(matches!(r.step(&here, Some(&signal(0.0, true)), &ground, &mut rng), Verdict::Travel(_)));
        assert_eq!(r.step(&here, Some(&signal(0.0, true)), &ground, &mut rng), Verdict::Arrive, "third step");
        r.phase = Phase::Excursion { destination: [14.0, 0.5], steps: 0 };
        assert_eq!(r.step(&here, Some(&signal(0.0, true)), &ground, &mut rng), Verdict::Arrive, "footprint on it");
        let mut off = Relocation::new(RelocationParams::OFF);
        for _ in 0..50 {
            assert_eq!(off.step(&here, Some(&signal(0.0, true)), &ground, &mut rng), Verdict::Search);
        }
    }

    #[test]
    fn toward_picks_the_nearest_candidate_and_prefers_the_camera_ahead() {
        let c = [MonitorPose::new(1.0, 0.0, 0.0), MonitorPose::new(0.0, 1.0, 0.0), MonitorPose::new(1.0, 0.0, 3.0)];
        assert_eq!(toward([10.0, 0.0], &c, 1.0), Some(c[0]));
        assert_eq!(toward([0.0, 10.0], &c, 0.0), Some(c[1]));
        assert_eq!(toward([0.0, 10.0], &[], 1.0), None);
    }
}
