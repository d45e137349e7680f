//! The coordinator's side of the lockstep as a state machine over plain data: no Zenoh, no async, no clock
//! (the caller passes `now`). Per step k, opened by the sim-server's tick k:
//!
//! 1. the members are the agents whose liveliness token exists and whose UAV is in the tick (joins and losses
//!    take effect here, at the boundary);
//! 2. it collects every member's detections of step k, until the caller's timeout (a member that dies
//!    meanwhile is no longer waited for);
//! 3. [`Lockstep::score`] computes J(k) and every Δ_i(k) (Algorithm 1) and returns the step's log record and
//!    its Δ message; the caller logs the one, then publishes the other.
//!
//! A message that does not decode, is out of range, comes from a key that is not its UAV's, or is for a past
//! step is dropped and counted. A report is believed only when it is one its UAV's camera can have made
//! ([`convcao_score::claims`]: the sim's pose, detections in the camera's view): the sim-server names every
//! camera of step k before it sends the step's frames; a report that comes before them is held (at most
//! [`UNCHECKED_PER_UAV`] per UAV and step) until they come. Only a believed report takes its UAV's place in the
//! step, so a second process with the agent's certificate cannot push the real report out with a false one. A coordinator restarted on its log continues after the last logged step, with
//! that step's detections as the previous ones. A restarted sim-server (its ticks count from 0 again, in a new
//! world) starts the scoring afresh; the first step after it is marked.

use crate::runlog::{StepRecord, UavRecord};
use convcao_process::Membership;
use convcao_proto::keys::Keys;
use convcao_proto::messages::{Contribution, DetectionReport, StepCameras, StepContributions, Tick, UavCamera};
use convcao_proto::{Message, Refusals, UavId};
use convcao_score::claims::{self, Suspects};
use convcao_score::{ContributionConfig, ScoreError};
use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// Reports accepted ahead of the step being collected: an agent is at most a step ahead of the coordinator.
pub const AHEAD_STEPS: u64 = 1;
/// Most detections one report may hold (a real frame has tens; the wire format allows more).
pub const MAX_REPORT_DETECTIONS: usize = 128;
/// Most detections of one class one report may put in one cell of the matching radius: a crowd at a bus stop
/// has a handful. Matching costs the product of two UAVs' detections near each other, so this and the caps
/// bound a step's scoring cost (`cargo bench -p convcao-coordinator --bench score -- worst_case`).
pub const MAX_DETECTIONS_PER_CELL: usize = 16;
/// Most detections stored for one step, all reports together: 64 UAVs of 64 (a 320 × 240 frame of this city holds
/// 37 on average over the office parking lots of area #2, 79 at most).
pub const MAX_STEP_DETECTIONS: usize = 4096;

/// Reports of one UAV and step held until the step's cameras come.
pub const UNCHECKED_PER_UAV: usize = 2;

/// A scored step: what goes to the run log, and what goes to the agents.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    pub record: StepRecord,
    pub message: StepContributions,
}

/// The step being collected.
#[derive(Debug, Clone)]
struct Open {
    step: u64,
    opened: Instant,
    members: BTreeSet<UavId>,
}

pub struct Lockstep {
    /// Written into every record (`[run] id`).
    run_id: String,
    keys: Keys,
    steps: u64,
    contribution: ContributionConfig,
    membership: Membership,
    /// The members of the last scored step.
    members: BTreeSet<UavId>,
    refusals: Refusals,
    /// Believed reports by step, for the current step and any that arrive early.
    reports: BTreeMap<u64, BTreeMap<UavId, DetectionReport>>,
    /// The sim's cameras by step, from the open step on.
    cameras: BTreeMap<u64, BTreeMap<UavId, UavCamera>>,
    /// Reports that came before their step's cameras.
    unchecked: BTreeMap<u64, BTreeMap<UavId, Vec<DetectionReport>>>,
    /// Members whose reports were not believed.
    suspects: Suspects,
    /// Steps whose tick never came but whose reports did, scored when a later tick showed them gone by.
    filled: Vec<Scored>,
    current: Option<Open>,
    /// The last scored step's measurements, for Δ.
    previous: Vec<UavRecord>,
    next_step: u64,
    resumed: bool,
    sim_restarted: bool,
}

impl Lockstep {
    /// A coordinator for steps `0..steps`, continuing after `log` (the records of an earlier run of it).
    pub fn new(keys: Keys, steps: u64, contribution: ContributionConfig, log: &[StepRecord]) -> Self {
        let last = log.last();
        Self {
            run_id: last.map(|r| r.run_id.clone()).unwrap_or_default(),
            membership: Membership::new(keys.clone()),
            keys,
            steps,
            contribution,
            members: last.map(|r| r.members.iter().copied().collect()).unwrap_or_default(),
            refusals: Refusals { counts: last.map(|r| r.rejected.clone()).unwrap_or_default() },
            reports: BTreeMap::new(),
            cameras: BTreeMap::new(),
            unchecked: BTreeMap::new(),
            suspects: Suspects::default(),
            filled: Vec::new(),
            current: None,
            previous: last.map(|r| r.uavs.clone()).unwrap_or_default(),
            next_step: last.map_or(0, |r| r.step + 1),
            resumed: last.is_some(),
            sim_restarted: false,
        }
    }

    /// Logs every step under this run id (by default the id of the log it continues, if any).
    pub fn with_run_id(mut self, id: impl Into<String>) -> Self {
        self.run_id = id.into();
        self
    }

    /// Every step has been scored.
    pub fn done(&self) -> bool {
        self.next_step >= self.steps
    }

    pub fn next_step(&self) -> u64 {
        self.next_step
    }

    pub fn refusals_mut(&mut self) -> &mut Refusals {
        &mut self.refusals
    }

    /// When the open step stops waiting for detections, given the timeout.
    pub fn deadline(&self, timeout: Duration) -> Option<Instant> {
        self.current.as_ref().map(|c| c.opened + timeout)
    }

    /// The open step has every live member's detections.
    pub fn ready(&self) -> bool {
        self.current.is_some() && self.waiting().is_empty()
    }

    /// Members of the open step still waited for.
    pub fn waiting(&self) -> BTreeSet<UavId> {
        let Some(open) = &self.current else { return BTreeSet::new() };
        let got = self.reports.get(&open.step);
        open.members
            .iter()
            .filter(|m| self.membership.contains(m) && !got.is_some_and(|g| g.contains_key(m)))
            .copied()
            .collect()
    }

    fn decode<M: Message>(&mut self, what: &str, key: &str, bytes: &[u8]) -> Option<M> {
        self.refusals.decode(what, key, bytes)
    }

    /// A liveliness sample of an agent's token.
    pub fn on_liveliness(&mut self, key: &str, up: bool) {
        self.membership.on_sample(key, up, &mut self.refusals);
    }

    /// A detection report from the key it came on; the UAV and step it was stored for.
    pub fn on_report(&mut self, key: &str, bytes: &[u8]) -> Option<(UavId, u64)> {
        let Ok(uav) = self.keys.uav_of(key) else {
            self.refusals.refuse("detections", key, "foreign_key");
            return None;
        };
        let report = self.decode::<DetectionReport>("detections", key, bytes)?;
        self.report(uav, report, key)
    }

    /// A decoded report that came from UAV `uav`'s key (`key`, for the refusal's log line); the UAV and step it
    /// was stored for, `None` when it was refused.
    pub fn report(&mut self, uav: UavId, report: DetectionReport, key: &str) -> Option<(UavId, u64)> {
        // Only what a member sends for the open step or the next is stored, within per-step bounds.
        let stored = self.reports.get(&report.step);
        let stored_detections = stored.map_or(0, |r| r.values().map(|r| r.detections.len()).sum::<usize>());
        let reason = if report.uav != uav {
            "uav_mismatch"
        } else if !self.membership.contains(&uav) {
            "not_member"
        } else if report.step < self.next_step {
            "stale_step"
        } else if report.step - self.next_step > AHEAD_STEPS {
            "future_step"
        } else if report.detections.len() > MAX_REPORT_DETECTIONS {
            "too_many_detections"
        } else if densest_cell(&report, self.contribution.score.match_radius_m) > MAX_DETECTIONS_PER_CELL {
            "too_dense"
        } else if let Some(cameras) = self.cameras.get(&report.step) {
            // What it claims first: a false report is refused as such, whether or not the real one came.
            if let Err(why) = claims::check_report(&report, cameras.get(&uav)) {
                if self.suspects.refused(uav) {
                    warn!(%uav, "flagged: its reports keep failing the checks against the sim");
                }
                why.reason()
            } else if stored.is_some_and(|r| r.contains_key(&uav)) {
                "duplicate_report"
            } else if stored_detections + report.detections.len() > MAX_STEP_DETECTIONS {
                "step_full"
            } else {
                let step = report.step;
                self.reports.entry(step).or_default().insert(uav, report);
                return Some((uav, step));
            }
        } else {
            let held = self.unchecked.entry(report.step).or_default().entry(uav).or_default();
            if held.len() < UNCHECKED_PER_UAV {
                held.push(report);
                return None;
            }
            "unchecked_full"
        };
        self.refusals.refuse("detections", key, reason);
        None
    }

    /// The sim's cameras of a step, from the key they came on: the reports held for them are checked now.
    pub fn on_cameras(&mut self, key: &str, bytes: &[u8]) -> Vec<(UavId, u64)> {
        match self.decode::<StepCameras>("cameras", key, bytes) {
            Some(c) => self.cameras(&c),
            None => Vec::new(),
        }
    }

    /// Decoded cameras (see [`Lockstep::on_cameras`]); the UAVs and step of the held reports now stored.
    pub fn cameras(&mut self, cameras: &StepCameras) -> Vec<(UavId, u64)> {
        let step = cameras.step;
        // Only the sim-server may send them; a restarted one's step 0 may come before its tick.
        self.cameras.insert(step, claims::by_uav(cameras));
        while self.cameras.len() > AHEAD_STEPS as usize + 2 {
            self.cameras.pop_first();
        }
        let held = self.unchecked.remove(&step).unwrap_or_default();
        let mut stored = Vec::new();
        for (uav, reports) in held {
            let key = self.keys.detections(uav);
            stored.extend(reports.into_iter().filter_map(|r| self.report(uav, r, &key)));
        }
        stored
    }

    /// The members flagged because their reports keep failing the checks, with their refused reports.
    pub fn flagged(&self) -> BTreeMap<UavId, u64> {
        self.suspects.flagged()
    }

    /// A tick of the sim-server. Opens its step; when the sim moved on before the open step was complete,
    /// that step is scored first with what came, and returned.
    pub fn on_tick(&mut self, key: &str, bytes: &[u8], now: Instant) -> Result<Option<Scored>, ScoreError> {
        let Some(tick) = self.decode::<Tick>("tick", key, bytes) else { return Ok(None) };
        self.tick(&tick, now)
    }

    /// A decoded tick (see [`Lockstep::on_tick`]).
    pub fn tick(&mut self, tick: &Tick, now: Instant) -> Result<Option<Scored>, ScoreError> {
        // Ticks only go forward; one far behind is a restarted sim-server with a new world.
        if tick.step.saturating_add(1) < self.next_step {
            warn!(step = tick.step, expected = self.next_step, "the sim-server restarted: scoring afresh");
            self.next_step = tick.step;
            self.current = None;
            self.previous.clear();
            self.reports.clear();
            // Its cameras of this step came just before its tick; the rest are the old world's.
            self.cameras.retain(|s, _| *s == tick.step);
            self.unchecked.retain(|s, _| *s == tick.step);
            self.sim_restarted = true;
        }
        let scored = match &self.current {
            Some(open) if open.step < tick.step => self.score(now)?,
            _ => None,
        };
        self.fill_lost_ticks(tick.step, now)?;
        self.open(tick, now);
        Ok(scored)
    }

    /// Steps before `step` whose tick never came (a message lost while a mesh's links change) but whose reports
    /// did: each is scored from what came, with the last step's members, so that the log has every step. A gap
    /// without reports (this process was not running, or the sim restarted) stays a gap.
    fn fill_lost_ticks(&mut self, step: u64, now: Instant) -> Result<(), ScoreError> {
        while self.current.is_none() && self.next_step < step && self.reports.contains_key(&self.next_step) {
            let lost = self.next_step;
            warn!(step = lost, "its tick never came: scored from the reports that did");
            let members = self.members.intersection(self.membership.live()).copied().collect();
            self.current = Some(Open { step: lost, opened: now, members });
            if let Some(s) = self.score(now)? {
                self.filled.push(s);
            }
        }
        Ok(())
    }

    /// The steps scored by [`Lockstep::fill_lost_ticks`] since the last call, to log after the step returned by
    /// the tick that revealed them.
    pub fn take_filled(&mut self) -> Vec<Scored> {
        std::mem::take(&mut self.filled)
    }

    /// Opens the tick's step, unless it is one already scored (after a restart), already open, or past the
    /// run's last (the sim-server's final tick, which a recorder still waiting for statuses sees).
    fn open(&mut self, tick: &Tick, now: Instant) {
        if tick.step < self.next_step
            || tick.step >= self.steps
            || self.current.as_ref().is_some_and(|c| c.step >= tick.step)
        {
            return;
        }
        let in_world: BTreeSet<UavId> = tick.live.iter().copied().collect();
        let members = self.membership.live().intersection(&in_world).copied().collect();
        if tick.step > self.next_step {
            warn!(expected = self.next_step, step = tick.step, "steps were skipped");
        }
        self.current = Some(Open { step: tick.step, opened: now, members });
        self.next_step = tick.step;
    }

    /// Scores the open step with the reports that came (the members still waited for are logged as
    /// missing). `None` when no step is open.
    pub fn score(&mut self, now: Instant) -> Result<Option<Scored>, ScoreError> {
        let missing = self.waiting();
        let Some(Open { step, opened, members }) = self.current.take() else { return Ok(None) };
        if !missing.is_empty() {
            warn!(step, ?missing, "scoring without every member's detections");
        }
        let wait_ms = now.saturating_duration_since(opened).as_secs_f64() * 1e3;
        let reports: Vec<DetectionReport> =
            self.reports.remove(&step).unwrap_or_default().into_values().filter(|r| members.contains(&r.uav)).collect();
        self.reports.retain(|s, _| *s > step);
        self.cameras.retain(|s, _| *s > step);
        self.unchecked.retain(|s, _| *s > step);
        self.next_step = step + 1;
        let started = Instant::now();
        let uavs: Vec<UavRecord> = reports
            .into_iter()
            .map(|r| UavRecord {
                uav: r.uav,
                pose: r.pose,
                detections: r.detections.len(),
                delta: None,
                own_score: 0.0,
                marginal: 0.0,
                found: r.detections,
                heard: None,
                central_delta: None,
            })
            .collect();
        let (scored, uavs) = UavRecord::score(uavs, &self.previous, &self.contribution)?;
        let compute_ms = started.elapsed().as_secs_f64() * 1e3;
        let joined: Vec<UavId> = members.difference(&self.members).copied().collect();
        let left: Vec<UavId> = self.members.difference(&members).copied().collect();
        if !joined.is_empty() || !left.is_empty() {
            info!(step, ?joined, ?left, "members changed");
        }
        let record = StepRecord {
            run_id: self.run_id.clone(),
            step,
            j: scored.j,
            unique_objects: scored.unique_objects,
            detections: scored.detections,
            members: members.iter().copied().collect(),
            joined,
            left,
            missing: missing.into_iter().collect(),
            uavs,
            wait_ms,
            compute_ms,
            rejected: self.refusals.counts.clone(),
            flagged: self.suspects.flagged().into_keys().collect(),
            resumed: std::mem::take(&mut self.resumed),
            sim_restarted: std::mem::take(&mut self.sim_restarted),
            timeline: None,
        };
        let message = StepContributions {
            step,
            score: record.j,
            contributions: record
                .uavs
                .iter()
                .map(|u| Contribution { uav: u.uav, pose: u.pose, delta: u.delta, marginal: u.marginal })
                .collect(),
        };
        self.members = members;
        self.previous = record.uavs.clone();
        Ok(Some(Scored { record, message }))
    }
}

/// The most detections of one class in one square cell of side `cell` metres.
fn densest_cell(report: &DetectionReport, cell: f64) -> usize {
    let mut counts: BTreeMap<(u16, i64, i64), usize> = BTreeMap::new();
    for d in &report.detections {
        // Coordinates were validated (finite, within MAX_COORDINATE_M), so the casts are exact enough.
        let at = ((d.point.x / cell).floor() as i64, (d.point.y / cell).floor() as i64);
        *counts.entry((d.class.0, at.0, at.1)).or_default() += 1;
    }
    counts.into_values().max().unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::keys::{Role, RunName};
    use convcao_proto::messages::Detection;
    use convcao_proto::{ClassId, MonitorPose, Point3, decode, encode};

    fn keys() -> Keys {
        Keys::new(&RunName::new("t").unwrap())
    }

    fn tick(step: u64, live: &[u32]) -> Vec<u8> {
        encode(&Tick { step, sim_time_s: step as f64 * 2.0, live: live.iter().map(|&i| UavId(i)).collect() })
    }

    /// UAV u's camera: 14 m up at (10 u, 0), looking along +x, 45° down.
    fn camera(uav: u32) -> UavCamera {
        UavCamera {
            uav: UavId(uav),
            pose: convcao_proto::messages::CameraPose {
                position: Point3::new(10.0 * uav as f64, 0.0, 14.0),
                yaw: 0.0,
                pitch: -std::f64::consts::FRAC_PI_4,
                roll: 0.0,
            },
            intrinsics: convcao_proto::messages::Intrinsics {
                width: 320,
                height: 240,
                fx: 160.0,
                fy: 160.0,
                cx: 160.0,
                cy: 120.0,
            },
        }
    }

    /// The sim's cameras of `step` for UAVs `uavs`.
    fn cameras(step: u64, uavs: &[u32]) -> Vec<u8> {
        encode(&StepCameras { step, cameras: uavs.iter().map(|&u| camera(u)).collect() })
    }

    /// Opens `step` as the sim-server does: its cameras, then its tick.
    fn open(l: &mut Lockstep, step: u64, live: &[u32]) -> Option<Scored> {
        let k = keys();
        l.on_cameras(&k.cameras(), &cameras(step, live));
        l.on_tick(&k.tick(), &tick(step, live), Instant::now()).unwrap()
    }

    /// UAV `uav`'s report from its camera: one car `x` metres past the image centre's ground point.
    fn report(uav: u32, step: u64, x: f64) -> Vec<u8> {
        encode(&report_of(uav, step, x))
    }

    fn report_of(uav: u32, step: u64, x: f64) -> DetectionReport {
        let at = 10.0 * uav as f64;
        let car = Detection { class: ClassId::CAR, confidence: 0.9, point: Point3::new(at + 14.0 + x, 3.0, 0.7) };
        DetectionReport {
            uav: UavId(uav),
            step,
            pose: MonitorPose::new(at, 0.0, 0.0),
            altitude: 14.0,
            detections: vec![car],
        }
    }

    fn two_members(log: &[StepRecord]) -> Lockstep {
        let k = keys();
        let mut l = Lockstep::new(k.clone(), 10, ContributionConfig::default(), log);
        l.on_liveliness(&k.alive(Role::Agent, 0), true);
        l.on_liveliness(&k.alive(Role::Agent, 1), true);
        l
    }

    #[test]
    fn a_step_is_scored_once_every_member_reported() {
        let k = keys();
        let mut l = two_members(&[]);
        let now = Instant::now();
        assert!(open(&mut l, 0, &[0, 1]).is_none());
        l.on_report(&k.detections(UavId(0)), &report(0, 0, 0.0));
        assert!(!l.ready(), "still waiting for UAV 1");
        assert_eq!(l.waiting(), BTreeSet::from([UavId(1)]));
        l.on_report(&k.detections(UavId(1)), &report(1, 0, 10.0));
        assert!(l.ready());
        let s = l.score(now).unwrap().unwrap();
        assert_eq!((s.record.step, s.record.unique_objects, s.record.uavs.len()), (0, 2, 2));
        assert!(s.message.contributions.iter().all(|c| c.delta.is_none()), "no previous step yet");
        assert_eq!(s.record.joined, vec![UavId(0), UavId(1)]);
        // Step 1: both have a previous step now, so both get a Δ.
        open(&mut l, 1, &[0, 1]);
        l.on_report(&k.detections(UavId(0)), &report(0, 1, 1.0));
        l.on_report(&k.detections(UavId(1)), &report(1, 1, 10.0));
        let s = l.score(now).unwrap().unwrap();
        assert!(s.record.uavs.iter().all(|u| u.delta.is_some()));
        assert_eq!(l.next_step(), 2);
        // The sim-server's final tick, past the run's last step (9), opens nothing.
        let mut last = two_members(&[]);
        last.on_tick(&k.tick(), &tick(9, &[0, 1]), now).unwrap();
        assert!(last.on_tick(&k.tick(), &tick(10, &[0, 1]), now).unwrap().is_some(), "step 9 is scored");
        assert!(last.done() && last.deadline(Duration::from_secs(1)).is_none(), "and step 10 is not opened");
    }

    #[test]
    fn untrusted_reports_are_refused_and_counted() {
        let k = keys();
        let mut l = two_members(&[]);
        open(&mut l, 3, &[0, 1]);
        l.on_report(&k.detections(UavId(1)), &report(0, 3, 0.0)); // UAV 0's report on UAV 1's key
        l.on_report(&k.detections(UavId(0)), &report(0, 2, 0.0)); // a past step
        l.on_report(&k.detections(UavId(0)), &report(0, u64::MAX, 0.0)); // far ahead, no overflow
        l.on_report("convcao/other/uav/0/detections", &report(0, 3, 0.0));
        assert_eq!(l.on_report(&k.detections(UavId(0)), b"nonsense"), None);
        l.on_report(&k.detections(UavId(7)), &report(7, 3, 0.0)); // not a member
        l.on_report(&k.detections(UavId(0)), &report(0, 5, 0.0)); // two steps ahead
        // The next step, before its cameras: held, then stored when they come.
        assert_eq!(l.on_report(&k.detections(UavId(1)), &report(1, 4, 0.0)), None);
        let kept = l.on_cameras(&k.cameras(), &cameras(4, &[0, 1]));
        assert_eq!(kept, vec![(UavId(1), 4)], "a stored report names its UAV and step");
        let twice = l.on_report(&k.detections(UavId(1)), &report(1, 4, 1.0));
        assert_eq!(twice, None, "a refused report is not stored");
        let mut crowd = decode::<DetectionReport>(&report(0, 3, 0.0)).unwrap();
        crowd.detections = (0..MAX_REPORT_DETECTIONS + 1)
            .map(|i| Detection { point: Point3::new(14.0 + i as f64 * 0.3, 0.0, 0.7), ..crowd.detections[0] })
            .collect();
        l.report(UavId(0), crowd.clone(), &k.detections(UavId(0)));
        crowd.detections = vec![crowd.detections[0]; MAX_DETECTIONS_PER_CELL + 1]; // all on one spot
        l.report(UavId(0), crowd.clone(), &k.detections(UavId(0)));
        crowd.detections.pop();
        l.report(UavId(0), crowd, &k.detections(UavId(0))); // as many as a crowd may be: kept
        let counts = &l.refusals_mut().counts;
        for reason in [
            "uav_mismatch",
            "stale_step",
            "foreign_key",
            "bad_magic",
            "not_member",
            "duplicate_report",
            "too_many_detections",
            "too_dense",
        ] {
            assert_eq!(counts.get(&format!("detections:{reason}")), Some(&1), "{reason}: {counts:?}");
        }
        assert_eq!(counts.get("detections:future_step"), Some(&2), "{counts:?}");
        assert_eq!(l.waiting(), BTreeSet::from([UavId(1)]), "of UAV 0's reports only the last crowd counted");
        // Step numbers at the end of the range are no overflow.
        let mut l = two_members(&[]);
        l.on_tick(&k.tick(), &tick(u64::MAX, &[0]), Instant::now()).unwrap();
        l.on_tick(&k.tick(), &tick(0, &[0]), Instant::now()).unwrap();
    }

    #[test]
    fn a_restarted_coordinator_has_the_previous_step_for_its_first_delta() {
        let k = keys();
        let mut first = two_members(&[]);
        let now = Instant::now();
        open(&mut first, 0, &[0, 1]);
        first.on_report(&k.detections(UavId(0)), &report(0, 0, 0.0));
        first.on_report(&k.detections(UavId(1)), &report(1, 0, 10.0));
        let logged = first.score(now).unwrap().unwrap().record;
        let mut again = two_members(std::slice::from_ref(&logged));
        assert_eq!(again.next_step(), 1);
        open(&mut again, 1, &[0, 1]);
        again.on_report(&k.detections(UavId(0)), &report(0, 1, 1.0));
        again.on_report(&k.detections(UavId(1)), &report(1, 1, 10.0));
        let s = again.score(now).unwrap().unwrap();
        assert!(s.record.resumed);
        assert!(s.record.uavs.iter().all(|u| u.delta.is_some()), "Δ right after the restart: {:?}", s.record.uavs);
        assert!(s.record.joined.is_empty(), "the members carried over from the log");
    }

    #[test]
    fn a_false_report_sent_first_does_not_take_the_real_ones_place() {
        let k = keys();
        let mut l = two_members(&[]);
        open(&mut l, 0, &[0, 1]);
        // Before step 1's cameras: a report from elsewhere, then the real one.
        let mut elsewhere = report_of(1, 1, 0.0);
        elsewhere.pose = MonitorPose::new(60.0, 5.0, 0.0);
        assert_eq!(l.report(UavId(1), elsewhere, &k.detections(UavId(1))), None);
        assert_eq!(l.on_report(&k.detections(UavId(1)), &report(1, 1, 0.0)), None, "held");
        let stored = l.on_cameras(&k.cameras(), &cameras(1, &[0, 1]));
        assert_eq!(stored, vec![(UavId(1), 1)], "the real report, checked when the cameras came");
        // After them: objects behind the camera are refused at once; the real UAV 0 report still goes in.
        let mut behind = report_of(0, 1, 0.0);
        behind.detections[0].point = Point3::new(-30.0, 0.0, 0.0);
        assert_eq!(l.report(UavId(0), behind, &k.detections(UavId(0))), None);
        assert_eq!(l.on_report(&k.detections(UavId(0)), &report(0, 1, 0.0)), Some((UavId(0), 1)));
        let counts = &l.refusals_mut().counts;
        assert_eq!(counts.get("detections:pose_mismatch"), Some(&1), "{counts:?}");
        assert_eq!(counts.get("detections:outside_view"), Some(&1), "{counts:?}");
        open(&mut l, 1, &[0, 1]);
        let s = l.score(Instant::now()).unwrap().unwrap();
        let honest = [report_of(0, 1, 0.0), report_of(1, 1, 0.0)];
        let found: Vec<_> = s.record.uavs.iter().map(|u| (u.uav, u.pose, u.found.clone())).collect();
        assert_eq!(found, honest.iter().map(|r| (r.uav, r.pose, r.detections.clone())).collect::<Vec<_>>());
        // A third refused report flags UAV 1; held reports beyond the limit are refused.
        for _ in 0..2 {
            let mut far = report_of(1, 2, 0.0);
            far.detections[0].point = Point3::new(500.0, 0.0, 0.0);
            l.report(UavId(1), far, &k.detections(UavId(1)));
        }
        l.on_report(&k.detections(UavId(1)), &report(1, 2, 0.0));
        assert_eq!(l.refusals_mut().counts.get("detections:unchecked_full"), Some(&1));
        assert!(l.on_cameras(&k.cameras(), &cameras(2, &[0, 1])).is_empty(), "both held reports were false");
        assert_eq!(l.flagged(), [(UavId(1), 3)].into());
    }

    #[test]
    fn a_step_whose_tick_was_lost_is_scored_from_its_reports() {
        let k = keys();
        let mut l = two_members(&[]);
        open(&mut l, 0, &[0, 1]);
        l.on_report(&k.detections(UavId(0)), &report(0, 0, 0.0));
        l.on_report(&k.detections(UavId(1)), &report(1, 0, 0.0));
        assert_eq!(l.score(Instant::now()).unwrap().unwrap().record.step, 0);
        // Step 1's cameras and reports come, its tick does not; step 2's tick does.
        l.on_cameras(&k.cameras(), &cameras(1, &[0, 1]));
        l.on_report(&k.detections(UavId(0)), &report(0, 1, 0.0));
        l.on_report(&k.detections(UavId(1)), &report(1, 1, 0.0));
        assert!(open(&mut l, 2, &[0, 1]).is_none());
        let filled = l.take_filled();
        assert_eq!(filled.iter().map(|s| (s.record.step, s.record.uavs.len())).collect::<Vec<_>>(), vec![(1, 2)]);
        assert!(filled[0].record.missing.is_empty());
        assert!(l.take_filled().is_empty(), "given out once");
        assert!(l.deadline(Duration::ZERO).is_some(), "step 2 is open");
        // A gap with no report at all (the process was not there) stays a gap.
        let mut late = two_members(&[]);
        open(&mut late, 7, &[0, 1]);
        assert!(late.take_filled().is_empty());
    }
}
