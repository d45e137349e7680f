//! The coordinator on Zenoh. Per step k, opened by the sim-server's tick k:
//!
//! 1. the members are the agents whose liveliness token exists and whose UAV is in the tick (joins and losses
//!    take effect here, at the boundary);
//! 2. it waits for every member's detections of step k, until the detections timeout (a member that dies
//!    meanwhile is no longer waited for);
//! 3. it computes J(k) and every Δ_i(k) (Algorithm 1), appends the step to the run log, then publishes Δ(k).
//!
//! A message that does not decode, is out of range, comes from a key that is not its UAV's, or is for a past
//! step is dropped, logged and counted in the run log. A restarted coordinator continues after the last step
//! of its log; for its first step it has no previous detections, so every Δ is empty then (agents treat that
//! as a step without a measurement). A restarted sim-server (its ticks count from 0 again, in a new world)
//! starts the scoring afresh; the first step after it is marked in the log.

use crate::counterfactual::{ContributionConfig, UavStep, contributions};
use crate::runlog::{RunLog, RunLogError, StepRecord, UavRecord};
use convcao_proto::keys::{Keys, Role, RunName};
use convcao_proto::messages::{Contribution, DetectionReport, StepContributions, Tick};
use convcao_proto::{Message, Refusals, UavId, encode};
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use tracing::{info, warn};

#[derive(Debug, Clone)]
pub struct CoordinatorConfig {
    pub run: RunName,
    /// Score steps 0..steps, then stop.
    pub steps: u64,
    pub detections_timeout: Duration,
    pub log: PathBuf,
    pub contribution: ContributionConfig,
}

#[derive(Debug, thiserror::Error)]
pub enum CoordinatorError {
    #[error("zenoh: {0}")]
    Zenoh(#[from] zenoh::Error),
    #[error(transparent)]
    Log(#[from] RunLogError),
}

enum Event {
    Tick(String, Vec<u8>),
    Report(String, Vec<u8>),
    Alive(String, bool),
}

/// What the coordinator keeps between events.
struct State {
    keys: Keys,
    live: BTreeSet<UavId>,
    members: BTreeSet<UavId>,
    rejected: Refusals,
    /// Reports by step, for the current step and any that arrive early.
    reports: BTreeMap<u64, BTreeMap<UavId, DetectionReport>>,
    /// The step being collected, and when its tick came.
    current: Option<(u64, Instant, BTreeSet<UavId>)>,
    /// The last scored step's reports, for Δ.
    previous: Vec<DetectionReport>,
    next_step: u64,
    resumed: bool,
    sim_restarted: bool,
}

impl State {
    fn reject(&mut self, what: &str, key: &str, reason: &str) {
        self.rejected.refuse(what, key, reason);
    }

    fn decode<M: Message>(&mut self, what: &str, key: &str, bytes: &[u8]) -> Option<M> {
        self.rejected.decode(what, key, bytes)
    }

    fn on_report(&mut self, key: &str, bytes: &[u8]) {
        let Ok(uav) = self.keys.uav_of(key) else { return self.reject("detections", key, "foreign_key") };
        let Some(report) = self.decode::<DetectionReport>("detections", key, bytes) else { return };
        if report.uav != uav {
            return self.reject("detections", key, "uav_mismatch");
        }
        if report.step < self.next_step {
            return self.reject("detections", key, "stale_step");
        }
        if report.step > self.next_step + 1000 {
            return self.reject("detections", key, "future_step");
        }
        self.reports.entry(report.step).or_default().insert(uav, report);
    }

    /// Opens the tick's step, unless it is one already scored (after a restart) or already open.
    fn open(&mut self, tick: &Tick) -> Option<u64> {
        if tick.step < self.next_step || self.current.as_ref().is_some_and(|(s, _, _)| *s >= tick.step) {
            return None;
        }
        let in_world: BTreeSet<UavId> = tick.live.iter().copied().collect();
        let members: BTreeSet<UavId> = self.live.intersection(&in_world).copied().collect();
        self.current = Some((tick.step, Instant::now(), members));
        Some(tick.step)
    }

    /// Members of the current step still waited for.
    fn waiting(&self) -> BTreeSet<UavId> {
        let Some((step, _, members)) = &self.current else { return BTreeSet::new() };
        let got = self.reports.get(step);
        members.iter().filter(|m| self.live.contains(m) && !got.is_some_and(|g| g.contains_key(m))).copied().collect()
    }
}

/// Runs the coordinator until `steps` are scored or `stop` resolves.
pub async fn run(
    session: &zenoh::Session,
    config: CoordinatorConfig,
    stop: impl std::future::Future<Output = ()>,
) -> Result<(), CoordinatorError> {
    let keys = Keys::new(&config.run);
    let (mut log, old) = RunLog::open(&config.log)?;
    let last = old.last();
    let mut state = State {
        keys: keys.clone(),
        live: BTreeSet::new(),
        members: last.map(|r| r.members.iter().copied().collect()).unwrap_or_default(),
        rejected: Refusals { counts: last.map(|r| r.rejected.clone()).unwrap_or_default() },
        reports: BTreeMap::new(),
        current: None,
        previous: Vec::new(),
        next_step: last.map_or(0, |r| r.step + 1),
        resumed: last.is_some(),
        sim_restarted: false,
    };
    if let Some(r) = last {
        info!(step = r.step, path = %config.log.display(), "resuming after the last logged step");
    }
    if state.next_step >= config.steps {
        info!("the log already holds every step");
        return Ok(());
    }

    let (tx, mut rx) = mpsc::unbounded_channel::<Event>();
    let forward = |make: fn(String, Vec<u8>) -> Event| {
        let tx = tx.clone();
        move |sample: zenoh::sample::Sample| {
            let _ = tx.send(make(sample.key_expr().as_str().to_owned(), sample.payload().to_bytes().into_owned()));
        }
    };
    let _ticks = session.declare_subscriber(keys.tick()).callback(forward(Event::Tick)).await?;
    let _reports = session.declare_subscriber(keys.detections_all()).callback(forward(Event::Report)).await?;
    let alive_tx = tx.clone();
    let _alive = session
        .liveliness()
        .declare_subscriber(keys.alive_all(Role::Agent))
        .history(true)
        .callback(move |s| {
            let up = s.kind() == zenoh::sample::SampleKind::Put;
            let _ = alive_tx.send(Event::Alive(s.key_expr().as_str().to_owned(), up));
        })
        .await?;
    let _token = session.liveliness().declare_token(keys.alive(Role::Coordinator, 0)).await?;
    tokio::pin!(stop);

    loop {
        let deadline = state.current.as_ref().map(|(_, t, _)| *t + config.detections_timeout);
        let timeout = async {
            match deadline {
                Some(d) => tokio::time::sleep_until(d.into()).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            _ = &mut stop => return Ok(()),
            _ = timeout => {
                let missing = state.waiting();
                warn!(step = state.current.as_ref().map(|c| c.0), ?missing, "detections timed out");
                score_step(&mut state, &mut log, session, &config, missing).await?;
            }
            event = rx.recv() => {
                let Some(event) = event else { return Ok(()) };
                match event {
                    Event::Tick(key, bytes) => {
                        let Some(tick) = state.decode::<Tick>("tick", &key, &bytes) else { continue };
                        // Ticks only go forward; one far behind is a restarted sim-server with a new world.
                        if tick.step + 1 < state.next_step {
                            warn!(step = tick.step, expected = state.next_step, "the sim-server restarted: scoring afresh");
                            state.next_step = tick.step;
                            state.current = None;
                            state.previous.clear();
                            state.reports.clear();
                            state.sim_restarted = true;
                        }
                        // The sim moved on without this step's Δ: score it with what came.
                        if state.current.as_ref().is_some_and(|(s, _, _)| *s < tick.step) {
                            let missing = state.waiting();
                            score_step(&mut state, &mut log, session, &config, missing).await?;
                        }
                        if let Some(step) = state.open(&tick) {
                            if step > state.next_step {
                                warn!(expected = state.next_step, step, "steps were skipped");
                            }
                            state.next_step = step;
                        }
                    }
                    Event::Report(key, bytes) => state.on_report(&key, &bytes),
                    Event::Alive(key, up) => match keys.parse_alive(&key) {
                        Ok((Role::Agent, id)) if up => { state.live.insert(UavId(id)); }
                        Ok((Role::Agent, id)) => {
                            info!(uav = id, "agent lost");
                            state.live.remove(&UavId(id));
                        }
                        _ => state.reject("liveliness", &key, "foreign_key"),
                    },
                }
                if state.current.is_some() && state.waiting().is_empty() {
                    score_step(&mut state, &mut log, session, &config, BTreeSet::new()).await?;
                }
            }
        }
        if state.next_step >= config.steps {
            info!(steps = config.steps, "every step scored");
            return Ok(());
        }
    }
}

/// Scores the current step, logs it, publishes Δ(k).
async fn score_step(
    state: &mut State,
    log: &mut RunLog,
    session: &zenoh::Session,
    config: &CoordinatorConfig,
    missing: BTreeSet<UavId>,
) -> Result<(), CoordinatorError> {
    let Some((step, opened, members)) = state.current.take() else { return Ok(()) };
    let wait_ms = opened.elapsed().as_secs_f64() * 1e3;
    let reports: Vec<DetectionReport> =
        state.reports.remove(&step).unwrap_or_default().into_values().filter(|r| members.contains(&r.uav)).collect();
    state.reports.retain(|s, _| *s > step);
    let started = Instant::now();
    let (now_steps, before_steps) = (uav_steps(&reports), uav_steps(&state.previous));
    let scored = match contributions(&now_steps, &before_steps, &config.contribution) {
        Ok(s) => s,
        Err(e) => {
            // Reports were validated on arrival; a failure here is a bug, not bad input: log it, skip the step.
            warn!(step, "scoring failed: {e}");
            state.next_step = step + 1;
            return Ok(());
        }
    };
    let compute_ms = started.elapsed().as_secs_f64() * 1e3;
    let joined: Vec<UavId> = members.difference(&state.members).copied().collect();
    let left: Vec<UavId> = state.members.difference(&members).copied().collect();
    let uavs: Vec<UavRecord> = reports
        .iter()
        .zip(&scored.contributions)
        .map(|(r, c)| UavRecord {
            uav: r.uav,
            pose: r.pose,
            detections: r.detections.len(),
            delta: c.delta,
            own_score: scored.report.own_scores.iter().find(|(u, _)| *u == r.uav).map_or(0.0, |(_, s)| *s),
        })
        .collect();
    if !joined.is_empty() || !left.is_empty() {
        info!(step, ?joined, ?left, "members changed");
    }
    let record = StepRecord {
        step,
        j: scored.report.j,
        unique_objects: scored.report.unique_objects,
        detections: scored.report.detections,
        members: members.iter().copied().collect(),
        joined,
        left,
        missing: missing.into_iter().collect(),
        uavs,
        wait_ms,
        compute_ms,
        rejected: state.rejected.counts.clone(),
        resumed: std::mem::take(&mut state.resumed),
        sim_restarted: std::mem::take(&mut state.sim_restarted),
    };
    log.append(&record)?;
    let message = StepContributions {
        step,
        score: scored.report.j,
        contributions: record.uavs.iter().map(|u| Contribution { uav: u.uav, pose: u.pose, delta: u.delta }).collect(),
    };
    convcao_proto::net::publish(session, state.keys.contributions(), encode(&message)).await?;
    state.members = members;
    state.previous = reports;
    state.next_step = step + 1;
    Ok(())
}

fn uav_steps(reports: &[DetectionReport]) -> Vec<UavStep<'_>> {
    reports.iter().map(|r| UavStep { uav: r.uav, pose: r.pose, detections: &r.detections }).collect()
}
