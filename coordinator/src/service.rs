//! The coordinator on Zenoh: the [`Lockstep`] state machine fed from a bounded inbox (ticks, detection
//! reports, agents' liveliness), each scored step appended to the run log before its Δ is published.
//! As the decentralised swarm's recorder (`record`) it publishes nothing: it also reads the agents' statuses,
//! and a [`Recorder`] writes each step with the Δ_i every UAV scored itself.

use crate::lockstep::{Lockstep, Scored};
use crate::recorder::Recorder;
use crate::runlog::{RunLog, RunLogError, RunLogSection, ScoredTimes, run_id_for};
use convcao_process::{Inbox, forward_liveliness, forward_samples, wall_clock_us};
use convcao_proto::keys::{Keys, Role, RunName};
use convcao_proto::messages::{DetectionReport, PeerStatus, StepCameras};
use convcao_proto::{Message, UavId, encode};
use convcao_score::ContributionConfig;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tracing::{info, warn};

#[derive(Debug, Clone)]
pub struct CoordinatorConfig {
    pub run: RunName,
    /// Score steps 0..steps, then stop.
    pub steps: u64,
    pub detections_timeout: Duration,
    pub log: PathBuf,
    /// `[run] id`; empty: the id of the log continued, or a fresh one.
    pub run_id: String,
    pub log_sync: RunLogSection,
    pub contribution: ContributionConfig,
    /// The decentralised mode's recorder: read-only, waiting this long after a step is scored for the statuses
    /// of its UAVs (`None`: the coordinator, which publishes Δ(k)).
    pub record: Option<Duration>,
}

#[derive(Debug, thiserror::Error)]
pub enum CoordinatorError {
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error(transparent)]
    Log(#[from] RunLogError),
}

enum Event {
    Tick(String, Vec<u8>),
    Cameras(String, Vec<u8>),
    Report(String, Vec<u8>),
    Alive(String, bool),
    Status(String, Vec<u8>),
}

/// Runs the coordinator until `steps` are scored or `stop` resolves.
pub async fn run(
    session: &zenoh::Session,
    config: CoordinatorConfig,
    stop: impl std::future::Future<Output = ()>,
) -> Result<(), CoordinatorError> {
    let keys = Keys::new(&config.run);
    let (log, old) = RunLog::open(&config.log)?;
    let mut log = log.with_sync_every(config.log_sync.sync_every_steps);
    let run_id = run_id_for(&config.log, &config.run_id, &old, || fresh_run_id(&config.run))?;
    info!(run_id, "logging the run");
    let mut lockstep = Lockstep::new(keys.clone(), config.steps, config.contribution, &old).with_run_id(run_id);
    if let Some(r) = old.last() {
        info!(step = r.step, path = %config.log.display(), "resuming after the last logged step");
    }
    if lockstep.done() {
        info!("the log already holds every step");
        return Ok(());
    }
    let z = |e: anyhow::Error| CoordinatorError::Zenoh(format!("{e:#}"));
    // Room for a few steps of every member's reports.
    let largest = DetectionReport::MAX_BYTES.max(StepCameras::MAX_BYTES);
    let mut inbox = Inbox::<Event>::new(4096, 64 * DetectionReport::MAX_BYTES, largest);
    let _ticks = forward_samples(session, keys.tick(), &inbox.sender(), Event::Tick).await.map_err(z)?;
    let _cameras = forward_samples(session, keys.cameras(), &inbox.sender(), Event::Cameras).await.map_err(z)?;
    let _reports = forward_samples(session, keys.detections_all(), &inbox.sender(), Event::Report).await.map_err(z)?;
    let _alive =
        forward_liveliness(session, keys.alive_all(Role::Agent), &inbox.sender(), Event::Alive).await.map_err(z)?;
    let mut recorder = config.record.map(Recorder::new);
    let (_statuses, _token) = match recorder {
        Some(_) => {
            info!("recording the decentralised swarm: no Δ is published");
            (
                Some(forward_samples(session, keys.statuses_all(), &inbox.sender(), Event::Status).await.map_err(z)?),
                None,
            )
        }
        None => {
            let token = session
                .liveliness()
                .declare_token(keys.alive(Role::Coordinator, 0))
                .await
                .map_err(|e| CoordinatorError::Zenoh(e.to_string()))?;
            (None, Some(token))
        }
    };
    tokio::pin!(stop);
    // When each stored report came, by (UAV, step): the step's timeline in the run log.
    let mut arrivals: BTreeMap<(UavId, u64), u64> = BTreeMap::new();

    loop {
        let recorded = recorder.as_ref().and_then(Recorder::deadline);
        let deadline = [lockstep.deadline(config.detections_timeout), recorded].into_iter().flatten().min();
        let timeout = async {
            match deadline {
                Some(d) => tokio::time::sleep_until(d.into()).await,
                None => std::future::pending().await,
            }
        };
        let scored = tokio::select! {
            _ = &mut stop => return Ok(()),
            _ = timeout => {
                if lockstep.deadline(config.detections_timeout).is_some_and(|d| d <= Instant::now()) {
                    warn!(step = lockstep.next_step(), missing = ?lockstep.waiting(), "detections timed out");
                    lockstep.score(Instant::now())
                } else {
                    Ok(None)
                }
            }
            event = inbox.recv() => {
                let Some(event) = event else { return Ok(()) };
                inbox.drain_drops(lockstep.refusals_mut());
                match event {
                    Event::Tick(key, bytes) => lockstep.on_tick(&key, &bytes, Instant::now()),
                    Event::Cameras(key, bytes) => {
                        for at in lockstep.on_cameras(&key, &bytes) {
                            arrivals.insert(at, wall_clock_us());
                        }
                        Ok(None)
                    }
                    Event::Report(key, bytes) => {
                        if let Some(at) = lockstep.on_report(&key, &bytes) {
                            arrivals.insert(at, wall_clock_us());
                        }
                        Ok(None)
                    }
                    Event::Alive(key, up) => { lockstep.on_liveliness(&key, up); Ok(None) }
                    Event::Status(key, bytes) => {
                        if let Some(r) = &mut recorder {
                            on_status(r, lockstep.refusals_mut(), &keys, &key, &bytes);
                        }
                        Ok(None)
                    }
                }
            }
        };
        let mut out =
            Outputs { arrivals: &mut arrivals, log: &mut log, session, keys: &keys, recorder: recorder.as_mut() };
        out.finish(scored).await?;
        for filled in lockstep.take_filled() {
            out.finish(Ok(Some(filled))).await?;
        }
        if lockstep.ready() {
            out.finish(lockstep.score(Instant::now())).await?;
        }
        out.flush_recorded().await?;
        if lockstep.done() && recorder.as_ref().is_none_or(|r| r.deadline().is_none()) {
            info!(steps = config.steps, "every step scored");
            return Ok(());
        }
    }
}

/// A run id for a coordinator started without one: the run's name, the time and the process.
pub fn fresh_run_id(run: &RunName) -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    format!("{}-{secs}-{:x}", run.as_str(), std::process::id())
}

/// A status for the recorder, decoded and checked against the key it came on, or refused and counted.
fn on_status(recorder: &mut Recorder, refusals: &mut convcao_proto::Refusals, keys: &Keys, key: &str, bytes: &[u8]) {
    let Some(status) = refusals.decode::<PeerStatus>("status", key, bytes) else { return };
    let outcome = match keys.uav_of(key) {
        Ok(sender) => recorder.on_status(sender, status),
        Err(_) => Err(crate::recorder::StatusRefused::UavMismatch),
    };
    if let Err(why) = outcome {
        refusals.refuse("status", key, why.reason());
    }
}

/// Where a scored step goes: the run log, then Δ(k) to the agents; or, recording, to the recorder first.
struct Outputs<'a> {
    arrivals: &'a mut BTreeMap<(UavId, u64), u64>,
    log: &'a mut RunLog,
    session: &'a zenoh::Session,
    keys: &'a Keys,
    recorder: Option<&'a mut Recorder>,
}

impl Outputs<'_> {
    /// The recorder's steps that are ready, written to the log.
    async fn flush_recorded(&mut self) -> Result<usize, CoordinatorError> {
        let Some(recorder) = self.recorder.as_mut() else { return Ok(0) };
        let ready = recorder.ready(Instant::now());
        for record in &ready {
            self.log.append(record)?;
        }
        Ok(ready.len())
    }

    /// Logs a scored step (with when its reports came, taken from `arrivals`), then publishes its Δ; recording,
    /// hands it to the recorder instead.
    async fn finish(
        &mut self,
        scored: Result<Option<Scored>, convcao_score::ScoreError>,
    ) -> Result<(), CoordinatorError> {
        let (arrivals, log, session, keys) = (&mut *self.arrivals, &mut *self.log, self.session, self.keys);
        let Scored { mut record, message } = match scored {
            Ok(Some(s)) => s,
            Ok(None) => return Ok(()),
            // The configuration and every report were validated: a failure here is a bug, not bad input.
            Err(e) => {
                warn!("scoring failed, the step is skipped: {e}");
                return Ok(());
            }
        };
        let reports_us =
            record.uavs.iter().filter_map(|u| Some((u.uav, arrivals.get(&(u.uav, record.step)).copied()?)));
        let message = encode(&message);
        let (reports_us, scored_us, delta_bytes) = (reports_us.collect(), wall_clock_us(), message.len());
        record.timeline = Some(ScoredTimes { reports_us, scored_us, delta_bytes });
        // What is kept is bounded like the reports themselves: only the next steps' (a restarted sim counts from 0).
        arrivals.retain(|&(_, step), _| step > record.step && step <= record.step + 1 + crate::lockstep::AHEAD_STEPS);
        if let Some(recorder) = self.recorder.as_mut() {
            recorder.scored(record, Instant::now());
            return Ok(());
        }
        log.append(&record)?;
        convcao_process::net::publish(session, keys.contributions(), message)
            .await
            .map_err(|e| CoordinatorError::Zenoh(e.to_string()))
    }
}
