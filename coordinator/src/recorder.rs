//! The decentralised swarm's run log, as a state machine over plain data: no coordinator steers, so the
//! recorder — a read-only observer — scores each step's reports as the coordinator would (for J(k), the
//! summary and `swarm replay`) and writes beside each UAV's the Δ_i and m_i the UAV itself scored and
//! published in its status. A step is written once every member's status came, or `wait` after it was scored;
//! the swarm never waits for the recorder.

use crate::runlog::StepRecord;
use convcao_proto::UavId;
use convcao_proto::messages::{MAX_UAVS, PeerStatus};
use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

/// Steps whose statuses are kept beyond the oldest one waiting: statuses may come before the recorder has
/// every report of their step.
const STEPS_KEPT: u64 = 4;

#[derive(Debug, Clone)]
pub struct Recorder {
    wait: Duration,
    /// Scored steps waiting for their statuses, oldest first, each with when it is written regardless.
    pending: VecDeque<(StepRecord, Instant)>,
    statuses: BTreeMap<(u64, UavId), PeerStatus>,
    /// The last step written: statuses of steps up to it are refused as late.
    written: Option<u64>,
}

/// Why a status was not kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatusRefused {
    /// The payload's UAV is not the one whose key it came on.
    UavMismatch,
    /// Its step is written already, or too far ahead.
    OutOfStep,
    Duplicate,
}

impl StatusRefused {
    pub fn reason(self) -> &'static str {
        match self {
            StatusRefused::UavMismatch => "uav_mismatch",
            StatusRefused::OutOfStep => "out_of_step",
            StatusRefused::Duplicate => "duplicate",
        }
    }
}

impl Recorder {
    pub fn new(wait: Duration) -> Self {
        Self { wait, pending: VecDeque::new(), statuses: BTreeMap::new(), written: None }
    }

    /// A status that came on the key of UAV `sender`.
    pub fn on_status(&mut self, sender: UavId, status: PeerStatus) -> Result<(), StatusRefused> {
        if status.uav != sender {
            return Err(StatusRefused::UavMismatch);
        }
        let base = self.pending.front().map(|(r, _)| r.step).or(self.written.map(|w| w + 1)).unwrap_or(0);
        let late = self.written.is_some_and(|w| status.step <= w);
        // A restarted simulator counts from 0 again: a status far behind is a new world's, not a late one.
        let restarted = self.written.is_some_and(|w| status.step + STEPS_KEPT < w);
        if (late && !restarted) || status.step > base + STEPS_KEPT {
            return Err(StatusRefused::OutOfStep);
        }
        if self.statuses.len() >= MAX_UAVS * (STEPS_KEPT as usize + 1) {
            return Err(StatusRefused::OutOfStep);
        }
        match self.statuses.entry((status.step, status.uav)) {
            std::collections::btree_map::Entry::Occupied(_) => Err(StatusRefused::Duplicate),
            std::collections::btree_map::Entry::Vacant(v) => {
                v.insert(status);
                Ok(())
            }
        }
    }

    /// A step the recorder scored from every report it got.
    pub fn scored(&mut self, record: StepRecord, now: Instant) {
        if self.written.is_some_and(|w| record.step <= w) {
            // The sim restarted: its steps count from 0 again.
            self.written = None;
            self.statuses.retain(|&(s, _), _| s >= record.step);
        }
        self.pending.push_back((record, now + self.wait));
    }

    /// When the oldest waiting step is written without the statuses still missing.
    pub fn deadline(&self) -> Option<Instant> {
        self.pending.front().map(|(_, d)| *d)
    }

    /// The steps to write now, in order: each whose every UAV's status came, or whose wait is over.
    pub fn ready(&mut self, now: Instant) -> Vec<StepRecord> {
        let mut out = Vec::new();
        while let Some((record, deadline)) = self.pending.front() {
            let complete = record.uavs.iter().all(|u| self.statuses.contains_key(&(record.step, u.uav)));
            if !complete && now < *deadline {
                break;
            }
            let (mut record, _) = self.pending.pop_front().expect("a front");
            let step = record.step;
            let statuses: Vec<PeerStatus> =
                self.statuses.range((step, UavId(0))..=(step, UavId(u32::MAX))).map(|(_, s)| s.clone()).collect();
            record.take_statuses(&statuses);
            self.statuses.retain(|&(s, _), _| s > step);
            self.written = Some(step);
            out.push(record);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runlog::UavRecord;
    use convcao_proto::MonitorPose;

    fn record(step: u64, uavs: &[u32]) -> StepRecord {
        StepRecord {
            run_id: String::new(),
            step,
            j: 1.0,
            unique_objects: 1,
            detections: 1,
            members: uavs.iter().map(|&u| UavId(u)).collect(),
            joined: vec![],
            left: vec![],
            missing: vec![],
            uavs: uavs
                .iter()
                .map(|&u| UavRecord {
                    uav: UavId(u),
                    pose: MonitorPose::new(0.0, 0.0, 0.0),
                    detections: 0,
                    delta: Some(0.5),
                    own_score: 0.0,
                    marginal: 0.25,
                    found: vec![],
                    heard: None,
                    central_delta: None,
                })
                .collect(),
            wait_ms: 0.0,
            compute_ms: 0.0,
            rejected: BTreeMap::new(),
            flagged: Vec::new(),
            resumed: false,
            sim_restarted: false,
            timeline: None,
        }
    }

    fn status(uav: u32, step: u64, delta: f64) -> PeerStatus {
        PeerStatus {
            uav: UavId(uav),
            step,
            pose: MonitorPose::new(0.0, 0.0, 0.0),
            marginal: 0.125,
            own_score: 0.0,
            delta: Some(delta),
            heard_score: 1.0,
            heard: vec![UavId(uav)],
        }
    }

    #[test]
    fn a_step_is_written_with_each_uavs_own_delta_once_every_status_came_or_its_wait_is_over() {
        let t0 = Instant::now();
        let mut rec = Recorder::new(Duration::from_secs(1));
        // A status may come before its step is scored.
        rec.on_status(UavId(0), status(0, 0, 0.75)).unwrap();
        assert_eq!(rec.on_status(UavId(0), status(1, 0, 9.0)), Err(StatusRefused::UavMismatch));
        assert_eq!(rec.on_status(UavId(0), status(0, 0, 9.0)), Err(StatusRefused::Duplicate));
        assert_eq!(rec.on_status(UavId(0), status(0, 99, 9.0)), Err(StatusRefused::OutOfStep));
        rec.scored(record(0, &[0, 1]), t0);
        assert!(rec.ready(t0).is_empty(), "UAV 1's status is missing");
        rec.on_status(UavId(1), status(1, 0, 0.5)).unwrap();
        let written = rec.ready(t0);
        assert_eq!(written.len(), 1);
        let u = &written[0].uavs;
        assert_eq!((u[0].delta, u[0].central_delta, u[0].marginal), (Some(0.75), Some(0.5), 0.125));
        assert_eq!(u[0].heard, Some(vec![UavId(0)]));
        assert_eq!(rec.on_status(UavId(1), status(1, 0, 0.5)), Err(StatusRefused::OutOfStep), "written already");
        // A UAV that never tells: the step is written after the wait, with the recorder's own scoring for it.
        rec.scored(record(1, &[0, 1]), t0);
        rec.on_status(UavId(0), status(0, 1, 0.75)).unwrap();
        assert!(rec.ready(t0 + Duration::from_millis(999)).is_empty());
        let late = rec.ready(t0 + Duration::from_secs(1));
        assert_eq!((late[0].uavs[1].delta, late[0].uavs[1].heard.as_ref()), (Some(0.5), None));
        assert_eq!(rec.deadline(), None);
    }
}
