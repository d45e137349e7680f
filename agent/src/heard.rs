//! What an agent has heard of the swarm in the decentralised mode, step by step: each step's members (the
//! sim's tick lists the live UAVs), their footprints and their statuses. Plain data: the shell feeds it what
//! the network brings and asks whom it still waits for.
//!
//! What a neighbour claims is checked against the sim's cameras of the step ([`convcao_score::claims`]), which
//! the sim-server sends before the step's frames: a footprint or status whose pose is not the camera's is refused
//! and does not take the real one's place (one that comes before the cameras is kept unchecked).
//!
//! Only the step being flown and the next [`STEPS_AHEAD`] are kept: a fast neighbour's message for the next step
//! may come before this agent's frame, anything further ahead (or behind) is refused.

use crate::peers::CoordinationSection;
use convcao_proto::messages::{PeerFootprint, PeerStatus, StepCameras, Tick, UavCamera};
use convcao_proto::{MonitorPose, UavId};
use convcao_score::claims::{self, Implausible};
use std::collections::{BTreeMap, BTreeSet};

/// Steps after the one being flown whose messages are kept.
pub const STEPS_AHEAD: u64 = 2;

#[derive(Debug, Clone, Default)]
struct Round {
    /// From the tick of the step; `None` until it came.
    members: Option<BTreeSet<UavId>>,
    /// The sim's cameras of the step; `None` until they came.
    cameras: Option<BTreeMap<UavId, UavCamera>>,
    footprints: BTreeMap<UavId, PeerFootprint>,
    statuses: BTreeMap<UavId, PeerStatus>,
}

impl Round {
    /// Whether `uav` claims the pose (and altitude) of its camera in the step's cameras; unchecked before they came.
    fn check_pose(&self, uav: UavId, pose: &MonitorPose, altitude: Option<f64>) -> Result<(), Unheard> {
        let Some(cameras) = &self.cameras else { return Ok(()) };
        let camera = cameras.get(&uav).ok_or(Unheard::Implausible(Implausible::NoCamera))?;
        claims::check_pose(pose, altitude, camera).map_err(Unheard::Implausible)
    }
}

/// Why a message was not kept (the shell counts it by this reason).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unheard {
    /// The payload's UAV is not the one whose key it came on.
    UavMismatch,
    /// Its step was flown already, or is too far ahead.
    OutOfStep,
    /// A second message of the same UAV and step: the first is kept.
    Duplicate,
    /// What it claims is not what the sim says.
    Implausible(Implausible),
}

impl Unheard {
    pub fn reason(self) -> &'static str {
        match self {
            Unheard::UavMismatch => "uav_mismatch",
            Unheard::OutOfStep => "out_of_step",
            Unheard::Duplicate => "duplicate",
            Unheard::Implausible(why) => why.reason(),
        }
    }
}

#[derive(Debug, Clone)]
pub struct Heard {
    uav: UavId,
    /// The step being flown: nothing before it is kept. `None` before the first: the newest steps heard are kept.
    current: Option<u64>,
    rounds: BTreeMap<u64, Round>,
    /// Members whose liveliness went, left out of the rounds until it comes back.
    gone: BTreeSet<UavId>,
    /// The newest cameras from beyond the steps kept (an agent cut off comes back steps behind): the sim's, so
    /// kept for when this agent reaches their step.
    ahead_cameras: Option<StepCameras>,
}

impl Heard {
    pub fn new(uav: UavId) -> Self {
        Self { uav, current: None, rounds: BTreeMap::new(), gone: BTreeSet::new(), ahead_cameras: None }
    }

    /// Starts flying `step`: earlier steps are forgotten. A step before the current one is a restarted
    /// simulator's: everything is forgotten.
    pub fn open(&mut self, step: u64) {
        if self.current.is_some_and(|c| step < c) {
            self.rounds.clear();
        }
        self.current = Some(step);
        self.rounds.retain(|&s, _| s >= step && s <= step + STEPS_AHEAD);
        if let Some(cameras) = self.ahead_cameras.take_if(|c| c.step <= step + STEPS_AHEAD) {
            let _ = self.on_cameras(&cameras);
        }
    }

    fn round(&mut self, step: u64) -> Result<&mut Round, Unheard> {
        match self.current {
            Some(c) if step < c || step > c + STEPS_AHEAD => return Err(Unheard::OutOfStep),
            Some(_) => {}
            // A joining agent hears the swarm before its first frame: the newest steps are kept.
            None => {
                while self.rounds.len() > STEPS_AHEAD as usize
                    && self.rounds.first_key_value().is_some_and(|(&s, _)| s < step)
                {
                    self.rounds.pop_first();
                }
            }
        }
        Ok(self.rounds.entry(step).or_default())
    }

    pub fn on_tick(&mut self, tick: &Tick) -> Result<(), Unheard> {
        let round = self.round(tick.step)?;
        round.members = Some(tick.live.iter().copied().collect());
        Ok(())
    }

    /// The sim's cameras of a step.
    pub fn on_cameras(&mut self, cameras: &StepCameras) -> Result<(), Unheard> {
        if self.current.is_some_and(|c| cameras.step > c + STEPS_AHEAD) {
            self.ahead_cameras = Some(cameras.clone());
            return Ok(());
        }
        self.round(cameras.step)?.cameras = Some(claims::by_uav(cameras));
        Ok(())
    }

    /// The sim's camera of `uav` at `step`, once the step's cameras came.
    pub fn camera(&self, step: u64, uav: UavId) -> Option<&UavCamera> {
        self.rounds.get(&step)?.cameras.as_ref()?.get(&uav)
    }

    /// An agent's liveliness came or went: one that went is not waited for.
    pub fn on_liveliness(&mut self, uav: UavId, up: bool) {
        if up {
            self.gone.remove(&uav);
        } else {
            self.gone.insert(uav);
        }
    }

    /// Whether `uav`'s liveliness went (and has not come back).
    pub fn is_gone(&self, uav: UavId) -> bool {
        self.gone.contains(&uav)
    }

    /// A footprint that came on the key of UAV `sender`.
    pub fn on_footprint(&mut self, sender: UavId, f: PeerFootprint) -> Result<(), Unheard> {
        if f.uav != sender {
            return Err(Unheard::UavMismatch);
        }
        let round = self.round(f.step)?;
        round.check_pose(f.uav, &f.pose, Some(f.altitude))?;
        if round.footprints.contains_key(&f.uav) {
            return Err(Unheard::Duplicate);
        }
        round.footprints.insert(f.uav, f);
        Ok(())
    }

    /// A status that came on the key of UAV `sender`.
    pub fn on_status(&mut self, sender: UavId, s: PeerStatus) -> Result<(), Unheard> {
        if s.uav != sender {
            return Err(Unheard::UavMismatch);
        }
        let round = self.round(s.step)?;
        round.check_pose(s.uav, &s.pose, None)?;
        if round.statuses.contains_key(&s.uav) {
            return Err(Unheard::Duplicate);
        }
        round.statuses.insert(s.uav, s);
        Ok(())
    }

    /// The members of `step` besides this agent that are still alive; `None` before its tick came.
    fn others(&self, step: u64) -> Option<impl Iterator<Item = UavId> + '_> {
        let members = self.rounds.get(&step)?.members.as_ref()?;
        Some(members.iter().copied().filter(|u| *u != self.uav && !self.gone.contains(u)))
    }

    /// The members of `step` whose footprint has not come (`None`: the member set is not known yet).
    pub fn missing_footprints(&self, step: u64) -> Option<Vec<UavId>> {
        let round = self.rounds.get(&step)?;
        Some(self.others(step)?.filter(|u| !round.footprints.contains_key(u)).collect())
    }

    /// The members of `step` whose status has not come (`None`: the member set is not known yet).
    pub fn missing_statuses(&self, step: u64) -> Option<Vec<UavId>> {
        let round = self.rounds.get(&step)?;
        Some(self.others(step)?.filter(|u| !round.statuses.contains_key(u)).collect())
    }

    /// The footprints of `step` within radio range of `own` (its own among them), by UAV.
    pub fn footprints(&self, step: u64, own: &PeerFootprint, range: &CoordinationSection) -> Vec<PeerFootprint> {
        let Some(round) = self.rounds.get(&step) else { return vec![*own] };
        let mut all: Vec<PeerFootprint> = round.footprints.values().filter(|f| f.uav != own.uav).copied().collect();
        all.push(*own);
        all.sort_by_key(|f| f.uav);
        all.into_iter().filter(|f| in_range(range, own, f)).collect()
    }

    /// The statuses of `step` of the UAVs whose footprint of that step is within radio range of `own` (a status
    /// without its footprint cannot be placed, and is left out), by UAV.
    pub fn statuses(&self, step: u64, own: &PeerFootprint, range: &CoordinationSection) -> Vec<PeerStatus> {
        let Some(round) = self.rounds.get(&step) else { return Vec::new() };
        round
            .statuses
            .values()
            .filter(|s| round.footprints.get(&s.uav).is_some_and(|f| in_range(range, own, f)))
            .cloned()
            .collect()
    }
}

fn in_range(range: &CoordinationSection, a: &PeerFootprint, b: &PeerFootprint) -> bool {
    range.in_range((&a.pose, a.altitude), (&b.pose, b.altitude))
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::MonitorPose;

    fn footprint(uav: u32, step: u64, x: f64) -> PeerFootprint {
        PeerFootprint { uav: UavId(uav), step, pose: MonitorPose::new(x, 0.0, 0.0), altitude: 20.0, detections: None }
    }

    fn status(uav: u32, step: u64) -> PeerStatus {
        PeerStatus {
            uav: UavId(uav),
            step,
            pose: MonitorPose::new(0.0, 0.0, 0.0),
            marginal: 1.0,
            own_score: 1.0,
            delta: None,
            heard_score: 1.0,
            heard: vec![UavId(uav)],
        }
    }

    fn tick(step: u64, live: &[u32]) -> Tick {
        Tick { step, sim_time_s: step as f64, live: live.iter().map(|&u| UavId(u)).collect() }
    }

    #[test]
    fn it_waits_for_the_ticks_members_and_refuses_what_does_not_belong() {
        let mut heard = Heard::new(UavId(0));
        // Before its first frame a joining agent keeps what it hears of the newest steps.
        for k in 0..10 {
            heard.on_tick(&tick(k, &[0, 1])).unwrap();
        }
        heard.open(9);
        assert_eq!(heard.missing_footprints(9), Some(vec![UavId(1)]));
        assert_eq!(heard.missing_footprints(6), None, "older steps were not kept");
        let mut heard = Heard::new(UavId(0));
        heard.open(3);
        assert_eq!(heard.on_footprint(UavId(1), footprint(1, 3, 0.0)), Ok(()));
        assert_eq!(heard.missing_footprints(3), None, "no tick yet: the members are not known");
        heard.on_tick(&tick(3, &[0, 1, 2])).unwrap();
        assert_eq!(heard.missing_footprints(3), Some(vec![UavId(2)]));
        // Agent 1 cannot speak for 2, twice for itself, or for a step gone by or far ahead.
        assert_eq!(heard.on_footprint(UavId(1), footprint(2, 3, 0.0)), Err(Unheard::UavMismatch));
        assert_eq!(heard.on_footprint(UavId(1), footprint(1, 3, 5.0)), Err(Unheard::Duplicate));
        assert_eq!(heard.on_footprint(UavId(2), footprint(2, 2, 0.0)), Err(Unheard::OutOfStep));
        assert_eq!(heard.on_footprint(UavId(2), footprint(2, 3 + STEPS_AHEAD + 1, 0.0)), Err(Unheard::OutOfStep));
        // A message of the next step is kept for it.
        heard.on_status(UavId(2), status(2, 4)).unwrap();
        // A member whose liveliness went is not waited for.
        heard.on_liveliness(UavId(2), false);
        assert_eq!(heard.missing_footprints(3), Some(vec![]));
        heard.on_liveliness(UavId(2), true);
        heard.on_footprint(UavId(2), footprint(2, 3, 200.0)).unwrap();
        assert_eq!(heard.missing_footprints(3), Some(vec![]));
        assert_eq!(heard.missing_statuses(3), Some(vec![UavId(1), UavId(2)]));
        heard.on_status(UavId(1), status(1, 3)).unwrap();
        heard.on_status(UavId(2), status(2, 3)).unwrap();
        // Within a radio range of 100 m, UAV 2 (200 m away) is out of hearing.
        let own = footprint(0, 3, 0.0);
        let near = CoordinationSection { comm_range_m: Some(100.0), ..Default::default() };
        let ids = |f: Vec<PeerFootprint>| f.iter().map(|f| f.uav.0).collect::<Vec<_>>();
        assert_eq!(ids(heard.footprints(3, &own, &CoordinationSection::default())), vec![0, 1, 2]);
        assert_eq!(ids(heard.footprints(3, &own, &near)), vec![0, 1]);
        assert_eq!(heard.statuses(3, &own, &near).iter().map(|s| s.uav.0).collect::<Vec<_>>(), vec![1]);
        // The next step: step 3 is forgotten, step 4's early status is there.
        heard.open(4);
        assert!(heard.footprints(3, &own, &near).len() == 1, "only its own");
        heard.on_tick(&tick(4, &[0, 2])).unwrap();
        assert_eq!(heard.missing_statuses(4), Some(vec![]));
        // A restarted simulator counts from 0 again: everything is forgotten.
        heard.open(0);
        assert_eq!(heard.missing_statuses(4), None);
    }

    #[test]
    fn a_footprint_or_status_not_at_the_sims_camera_is_refused_and_does_not_take_the_real_ones_place() {
        use convcao_proto::Point3;
        use convcao_proto::messages::{CameraPose, Intrinsics};
        let camera = |uav: u32, x: f64| UavCamera {
            uav: UavId(uav),
            pose: CameraPose { position: Point3::new(x, 0.0, 20.0), yaw: 0.0, pitch: -0.7, roll: 0.0 },
            intrinsics: Intrinsics { width: 320, height: 240, fx: 160.0, fy: 160.0, cx: 160.0, cy: 120.0 },
        };
        let mut heard = Heard::new(UavId(0));
        heard.open(3);
        heard.on_cameras(&StepCameras { step: 3, cameras: vec![camera(0, 0.0), camera(1, 40.0)] }).unwrap();
        assert_eq!(heard.camera(3, UavId(1)), Some(&camera(1, 40.0)));
        let lie = Err(Unheard::Implausible(Implausible::PoseMismatch));
        assert_eq!(heard.on_footprint(UavId(1), footprint(1, 3, 10.0)), lie, "not where the sim put it");
        assert_eq!(heard.on_footprint(UavId(1), footprint(1, 3, 40.0)), Ok(()), "the real one still goes in");
        assert_eq!(heard.on_status(UavId(1), status(1, 3)), lie, "its status claims x = 0");
        let unknown = Err(Unheard::Implausible(Implausible::NoCamera));
        assert_eq!(heard.on_footprint(UavId(2), footprint(2, 3, 0.0)), unknown, "the sim has no UAV 2");
        assert_eq!(Unheard::Implausible(Implausible::PoseMismatch).reason(), "pose_mismatch");
        // An agent steps behind (cut off, back) keeps the newest cameras for when it gets to their step.
        let far = 3 + STEPS_AHEAD + 5;
        heard.on_cameras(&StepCameras { step: far, cameras: vec![camera(1, 7.0)] }).unwrap();
        assert_eq!(heard.camera(far, UavId(1)), None);
        heard.open(far);
        assert_eq!(heard.camera(far, UavId(1)), Some(&camera(1, 7.0)));
    }
}
