//! The agent's part in the decentralised swarm, where no coordinator scores the step: each agent scores its own
//! share with the coordinator's code (`convcao_score::local`) from its own report and those of its neighbours,
//! and tells every other agent the little that Algorithm 2 and the relocation rule read of the swarm.
//!
//! Per step k, after its report y_i(k):
//! 1. [`Peers::footprint`]: where its detections lie, for every agent;
//! 2. [`Peers::to_hear`]: from the footprints of step k, whose reports it must hear — the UAVs whose detections
//!    can match its own ([`Neighbourhood::Matching`]) or every one ([`Neighbourhood::Everyone`]);
//! 3. [`Peers::score`]: m_i(k), s_i(k) and Δ_i(k) from those reports: its [`PeerStatus`], for every agent;
//! 4. [`Peers::contributions`]: the statuses of step k as the node reads a coordinator's Δ(k) message.
//!
//! With every agent a neighbour each Δ_i(k) and J(k) is the coordinator's, bit for bit: the same reports,
//! scored by the same code. Plain data in, plain data out: the shell carries the messages.

use convcao_process::config::{ConfigError, check_range};
use convcao_proto::messages::{
    Contribution, DetectionReport, GroundBox, PeerFootprint, PeerStatus, StepContributions, Tick,
};
use convcao_proto::{MonitorPose, UavId};
use convcao_score::local::{self, OwnPrevious};
use convcao_score::{ContributionConfig, ScoreError, UavStep};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Who scores the step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoordinationMode {
    /// The coordinator process scores every step and sends Δ(k) (the paper's Algorithm 1).
    #[default]
    Central,
    /// No coordinator: every agent scores its own Δ_i(k) from its neighbours' reports.
    Decentralised,
}

/// Whose reports an agent hears in the decentralised mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Neighbourhood {
    /// The UAVs whose detections lie within the match radius of its own (of step k, and of k − 1 under the
    /// paper's counterfactual).
    Matching,
    /// The UAVs linked to it by a chain of such neighbours: every UAV whose detections can join a group that
    /// holds one of its own, so its m_i is the coordinator's (a chain through a UAV it does not hear is what
    /// makes [`Neighbourhood::Matching`] differ).
    #[default]
    Connected,
    /// Every UAV it can hear: the coordinator's answer, bit for bit, within unlimited range.
    Everyone,
}

/// `[coordination]` of the run's file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoordinationSection {
    pub mode: CoordinationMode,
    pub neighbours: Neighbourhood,
    /// The radio range between two UAVs (3-D distance, metres): an agent hears nothing of a UAV farther away.
    /// Absent: unlimited.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub comm_range_m: Option<f64>,
}

impl Default for CoordinationSection {
    fn default() -> Self {
        Self { mode: CoordinationMode::Central, neighbours: Neighbourhood::Connected, comm_range_m: None }
    }
}

impl CoordinationSection {
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self.comm_range_m {
            Some(r) => check_range("coordination.comm_range_m", r, 0.1, 1e6),
            None => Ok(()),
        }
    }

    /// Whether UAVs at `a` and `b` (pose and altitude) can hear each other.
    pub fn in_range(&self, a: (&MonitorPose, f64), b: (&MonitorPose, f64)) -> bool {
        self.comm_range_m.is_none_or(|r| {
            let (dx, dy, dz) = (a.0.x - b.0.x, a.0.y - b.0.y, a.1 - b.1);
            (dx * dx + dy * dy + dz * dz).sqrt() <= r
        })
    }
}

/// One agent's scoring of its own share.
#[derive(Debug, Clone)]
pub struct Peers {
    uav: UavId,
    contribution: ContributionConfig,
    neighbourhood: Neighbourhood,
    /// Its own last scored step, for Δ_i.
    previous: Option<(u64, OwnPrevious)>,
}

impl Peers {
    pub fn new(uav: UavId, contribution: ContributionConfig, neighbourhood: Neighbourhood) -> Self {
        Self { uav, contribution, neighbourhood, previous: None }
    }

    pub fn uav(&self) -> UavId {
        self.uav
    }

    /// Forgets the previous step (a restarted simulator's new world).
    pub fn restart(&mut self) {
        self.previous = None;
    }

    /// What every agent is told of `report`: the pose and where its detections lie.
    pub fn footprint(report: &DetectionReport) -> PeerFootprint {
        PeerFootprint {
            uav: report.uav,
            step: report.step,
            pose: report.pose,
            altitude: report.altitude,
            detections: local::extent(&report.detections),
        }
    }

    /// Whose reports of step k to hear, besides its own, from the footprints of step k it received (any
    /// order; its own among them or not). Increasing ids.
    pub fn to_hear(&self, own: &DetectionReport, footprints: &[PeerFootprint]) -> Vec<UavId> {
        let others = footprints.iter().filter(|f| f.uav != self.uav && f.step == own.step);
        let mut ids: Vec<UavId> = match self.neighbourhood {
            Neighbourhood::Everyone => others.map(|f| f.uav).collect(),
            Neighbourhood::Matching => {
                let mine = self.own_extent(own);
                let extents: Vec<_> = others.map(|f| (f.uav, f.detections)).collect();
                local::neighbours(mine, &extents, self.contribution.score.match_radius_m)
            }
            Neighbourhood::Connected => {
                let radius = self.contribution.score.match_radius_m;
                let mut reached: Vec<GroundBox> = self.own_extent(own).into_iter().collect();
                let mut rest: Vec<&PeerFootprint> = others.filter(|f| f.detections.is_some()).collect();
                let mut ids = Vec::new();
                // Breadth first over "their detections can match": each round adds the UAVs near any reached.
                loop {
                    let (near, far): (Vec<&PeerFootprint>, Vec<&PeerFootprint>) = rest.into_iter().partition(|f| {
                        f.detections.is_some_and(|e| reached.iter().any(|r| local::within(r, &e, radius)))
                    });
                    if near.is_empty() {
                        break;
                    }
                    reached.extend(near.iter().filter_map(|f| f.detections));
                    ids.extend(near.iter().map(|f| f.uav));
                    rest = far;
                }
                ids
            }
        };
        ids.sort();
        ids.dedup();
        ids
    }

    /// Where its detections lie: those of step k, and of k − 1 under the paper's counterfactual (which scores
    /// i's detections of k − 1 against the others' of k).
    fn own_extent(&self, own: &DetectionReport) -> Option<GroundBox> {
        let now = local::extent(&own.detections);
        if self.contribution.counterfactual != convcao_score::Counterfactual::PreviousDetections {
            return now;
        }
        match (now, self.previous_of(own.step).and_then(|p| local::extent(&p.detections))) {
            (Some(a), Some(b)) => Some(local::union(a, b)),
            (a, b) => a.or(b),
        }
    }

    fn previous_of(&self, step: u64) -> Option<&OwnPrevious> {
        self.previous.as_ref().filter(|(s, _)| s.checked_add(1) == Some(step)).map(|(_, p)| p)
    }

    /// Scores its own step from `own` and the `heard` reports of the same step (others are ignored), and
    /// remembers what the next Δ_i needs. Δ_i is taken only against the step just before.
    pub fn score(&mut self, own: &DetectionReport, heard: &[DetectionReport]) -> Result<PeerStatus, ScoreError> {
        let mut reports: Vec<&DetectionReport> =
            heard.iter().filter(|r| r.step == own.step && r.uav != self.uav).collect();
        reports.push(own);
        reports.sort_by_key(|r| r.uav);
        let steps: Vec<UavStep<'_>> =
            reports.iter().map(|r| UavStep { uav: r.uav, pose: r.pose, detections: &r.detections }).collect();
        let scored = local::own_contribution(self.uav, &steps, self.previous_of(own.step), &self.contribution)?;
        self.previous = Some((
            own.step,
            OwnPrevious { pose: own.pose, detections: own.detections.clone(), marginal: scored.marginal },
        ));
        Ok(PeerStatus {
            uav: self.uav,
            step: own.step,
            pose: own.pose,
            marginal: scored.marginal,
            own_score: scored.own_score,
            delta: scored.delta,
            heard_score: scored.heard_j,
            heard: reports.iter().map(|r| r.uav).collect(),
        })
    }

    /// The statuses of step k it received (its own among them) as the node reads the coordinator's Δ(k):
    /// every member's pose, Δ and m, and J(k) — exact when it heard every member's report, else the sum of the
    /// members' own scores s_j(k).
    pub fn contributions(own: &PeerStatus, statuses: &[PeerStatus]) -> StepContributions {
        let mut members: Vec<&PeerStatus> =
            statuses.iter().filter(|s| s.step == own.step && s.uav != own.uav).collect();
        members.push(own);
        members.sort_by_key(|s| s.uav);
        members.dedup_by_key(|s| s.uav);
        let heard_all = members.iter().all(|m| own.heard.binary_search(&m.uav).is_ok());
        let score = if heard_all { own.heard_score } else { members.iter().map(|m| m.own_score).sum() };
        StepContributions {
            step: own.step,
            score,
            contributions: members
                .iter()
                .map(|m| Contribution { uav: m.uav, pose: m.pose, delta: m.delta, marginal: m.marginal })
                .collect(),
        }
    }
}

/// The decentralised swarm's progress, as an observer (the launcher, a viewer) sees it without a coordinator: step k is done when every
/// member the sim's tick named has published its status (or a status of a later step came: the rest are late),
/// and its J is the one of the status that heard the most (every member's, when one heard them all).
#[derive(Debug, Default)]
pub struct StatusSteps {
    members: BTreeMap<u64, Vec<UavId>>,
    statuses: BTreeMap<u64, Vec<PeerStatus>>,
    /// The last step given out.
    done: Option<u64>,
}

/// Steps kept while waiting for their statuses.
const STEPS_KEPT: usize = 8;

impl StatusSteps {
    pub fn on_tick(&mut self, tick: &Tick) -> Vec<StepContributions> {
        if self.done.is_some_and(|d| tick.step <= d) {
            // A restarted simulator counts from 0 again.
            *self = Self::default();
        }
        self.members.insert(tick.step, tick.live.clone());
        self.trim();
        self.ready()
    }

    pub fn on_status(&mut self, status: PeerStatus) -> Vec<StepContributions> {
        if self.done.is_some_and(|d| status.step <= d) {
            return Vec::new();
        }
        let kept = self.statuses.entry(status.step).or_default();
        if kept.iter().all(|s| s.uav != status.uav) {
            kept.push(status);
        }
        self.trim();
        self.ready()
    }

    fn trim(&mut self) {
        while self.members.len() > STEPS_KEPT {
            self.members.pop_first();
        }
        while self.statuses.len() > STEPS_KEPT {
            self.statuses.pop_first();
        }
    }

    fn ready(&mut self) -> Vec<StepContributions> {
        let mut out = Vec::new();
        let newest = self.statuses.last_key_value().map(|(&k, _)| k);
        while let Some((&step, statuses)) = self.statuses.first_key_value() {
            let complete =
                self.members.get(&step).is_some_and(|m| m.iter().all(|u| statuses.iter().any(|s| s.uav == *u)));
            if !complete && newest == Some(step) {
                break;
            }
            let (_, statuses) = self.statuses.pop_first().expect("a first");
            let best = statuses.iter().max_by_key(|s| (s.heard.len(), std::cmp::Reverse(s.uav))).expect("not empty");
            out.push(Peers::contributions(best, &statuses));
            self.members.retain(|&k, _| k > step);
            self.done = Some(step);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::messages::Detection;
    use convcao_proto::{ClassId, Point3};

    fn report(uav: u32, step: u64, cars: &[(f64, f64)]) -> DetectionReport {
        DetectionReport {
            uav: UavId(uav),
            step,
            pose: MonitorPose::new(cars.first().map_or(0.0, |c| c.0), 0.0, 0.0),
            altitude: 14.0 + uav as f64,
            detections: cars
                .iter()
                .map(|&(x, y)| Detection { class: ClassId::CAR, confidence: 0.8, point: Point3::new(x, y, 0.7) })
                .collect(),
        }
    }

    #[test]
    fn an_agent_hears_those_whose_detections_can_match_its_own_and_scores_with_them() {
        let step = |k| [report(0, k, &[(0.0, 0.0)]), report(1, k, &[(1.0, 0.0)]), report(2, k, &[(90.0, 0.0)])];
        let footprints: Vec<PeerFootprint> = step(0).iter().map(Peers::footprint).collect();
        let mut matching = Peers::new(UavId(0), ContributionConfig::default(), Neighbourhood::Matching);
        let mut everyone = Peers::new(UavId(0), ContributionConfig::default(), Neighbourhood::Everyone);
        assert_eq!(matching.to_hear(&step(0)[0], &footprints), vec![UavId(1)]);
        // A chain 0 – 1 – 3 (3 within the radius of 1, not of 0): only the connected neighbourhood hears 3.
        let chain = [report(0, 0, &[(0.0, 0.0)]), report(1, 0, &[(2.0, 0.0)]), report(3, 0, &[(4.0, 0.0)])];
        let chained: Vec<PeerFootprint> = chain.iter().chain(&step(0)[2..]).map(Peers::footprint).collect();
        assert_eq!(matching.to_hear(&chain[0], &chained), vec![UavId(1)]);
        let connected = Peers::new(UavId(0), ContributionConfig::default(), Neighbourhood::Connected);
        assert_eq!(connected.to_hear(&chain[0], &chained), vec![UavId(1), UavId(3)]);
        assert_eq!(everyone.to_hear(&step(0)[0], &footprints), vec![UavId(1), UavId(2)]);
        for k in 0..2 {
            let s = step(k);
            let near = matching.score(&s[0], &s[1..2]).unwrap();
            let all = everyone.score(&s[0], &s[1..]).unwrap();
            assert_eq!(near.heard, vec![UavId(0), UavId(1)]);
            assert_eq!(near.marginal.to_bits(), all.marginal.to_bits(), "the far UAV's car is not 0's business");
            assert_eq!(near.delta.is_some(), k == 1, "Δ from the second step on");
            // J(k) for the relocation rule: exact when every member was heard, the sum of own scores else.
            let others = [
                PeerStatus { uav: UavId(1), own_score: 0.0, ..near.clone() },
                PeerStatus { uav: UavId(2), own_score: 0.8, heard: vec![UavId(2)], ..near.clone() },
            ];
            assert_eq!(Peers::contributions(&all, &others).score, all.heard_score);
            let partial = Peers::contributions(&near, &others);
            assert_eq!(partial.score, near.own_score + 0.8);
            assert_eq!(partial.contributions.iter().map(|c| c.uav.0).collect::<Vec<_>>(), vec![0, 1, 2]);
        }
        // A step that does not follow the last one gets no Δ.
        let s = step(5);
        assert_eq!(matching.score(&s[0], &s[1..2]).unwrap().delta, None);
    }

    #[test]
    fn a_radio_range_bounds_who_hears_whom_and_is_checked() {
        let c = CoordinationSection { comm_range_m: Some(20.0), ..Default::default() };
        let (a, b) = (MonitorPose::new(0.0, 0.0, 0.0), MonitorPose::new(16.0, 0.0, 0.0));
        assert!(c.in_range((&a, 14.0), (&b, 26.0)), "20 m apart in 3-D");
        assert!(!c.in_range((&a, 14.0), (&b, 27.0)));
        assert!(CoordinationSection::default().in_range((&a, 0.0), (&MonitorPose::new(1e5, 0.0, 0.0), 0.0)));
        c.validate().unwrap();
        let e = CoordinationSection { comm_range_m: Some(-1.0), ..c }.validate().unwrap_err();
        assert!(e.to_string().starts_with("coordination.comm_range_m"), "{e}");
    }

    fn observed(uav: u32, step: u64, heard: &[u32]) -> PeerStatus {
        PeerStatus {
            uav: UavId(uav),
            step,
            pose: MonitorPose::new(0.0, 0.0, 0.0),
            marginal: 0.0,
            own_score: 1.0,
            delta: None,
            heard_score: 5.0,
            heard: heard.iter().map(|&u| UavId(u)).collect(),
        }
    }

    #[test]
    fn a_step_is_done_when_every_member_told_or_a_later_step_began() {
        let mut steps = StatusSteps::default();
        let tick = |step, live: &[u32]| Tick { step, sim_time_s: 0.0, live: live.iter().map(|&u| UavId(u)).collect() };
        assert!(steps.on_status(observed(0, 0, &[0, 1])).is_empty(), "no tick yet");
        assert!(steps.on_tick(&tick(0, &[0, 1])).is_empty(), "UAV 1 has not told");
        let done = steps.on_status(observed(1, 0, &[0, 1]));
        assert_eq!(done.len(), 1);
        assert_eq!((done[0].step, done[0].score, done[0].contributions.len()), (0, 5.0, 2), "J of one that heard all");
        // UAV 1 is silent at step 1: step 1 is given out when step 2's first status comes.
        steps.on_tick(&tick(1, &[0, 1]));
        assert!(steps.on_status(observed(0, 1, &[0])).is_empty());
        let late = steps.on_status(observed(0, 2, &[0]));
        assert_eq!(late.iter().map(|c| (c.step, c.score)).collect::<Vec<_>>(), vec![(1, 5.0)]);
        assert!(steps.on_status(observed(1, 1, &[0, 1])).is_empty(), "step 1 is done");
    }
}
