//! The coordinator on Zenoh: the [`Lockstep`] state machine fed from a bounded inbox (ticks, detection
//! reports, agents' liveliness), each scored step appended to the run log before its Δ is published.

use crate::lockstep::{Lockstep, Scored};
use crate::runlog::{RunLog, RunLogError, RunLogSection, ScoredTimes, run_id_for};
use convcao_process::{Inbox, forward_liveliness, forward_samples, wall_clock_us};
use convcao_proto::keys::{Keys, Role, RunName};
use convcao_proto::messages::DetectionReport;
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
    Report(String, Vec<u8>),
    Alive(String, bool),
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
    let mut inbox = Inbox::<Event>::new(4096, 64 * DetectionReport::MAX_BYTES, DetectionReport::MAX_BYTES);
    let _ticks = forward_samples(session, keys.tick(), &inbox.sender(), Event::Tick).await.map_err(z)?;
    let _reports = forward_samples(session, keys.detections_all(), &inbox.sender(), Event::Report).await.map_err(z)?;
    let _alive =
        forward_liveliness(session, keys.alive_all(Role::Agent), &inbox.sender(), Event::Alive).await.map_err(z)?;
    let _token = session
        .liveliness()
        .declare_token(keys.alive(Role::Coordinator, 0))
        .await
        .map_err(|e| CoordinatorError::Zenoh(e.to_string()))?;
    tokio::pin!(stop);
    // When each stored report came, by (UAV, step): the step's timeline in the run log.
    let mut arrivals: BTreeMap<(UavId, u64), u64> = BTreeMap::new();

    loop {
        let deadline = lockstep.deadline(config.detections_timeout);
        let timeout = async {
            match deadline {
                Some(d) => tokio::time::sleep_until(d.into()).await,
                None => std::future::pending().await,
            }
        };
        let scored = tokio::select! {
            _ = &mut stop => return Ok(()),
            _ = timeout => {
                warn!(step = lockstep.next_step(), missing = ?lockstep.waiting(), "detections timed out");
                lockstep.score(Instant::now())
            }
            event = inbox.recv() => {
                let Some(event) = event else { return Ok(()) };
                inbox.drain_drops(lockstep.refusals_mut());
                match event {
                    Event::Tick(key, bytes) => lockstep.on_tick(&key, &bytes, Instant::now()),
                    Event::Report(key, bytes) => {
                        if let Some(at) = lockstep.on_report(&key, &bytes) {
                            arrivals.insert(at, wall_clock_us());
                        }
                        Ok(None)
                    }
                    Event::Alive(key, up) => { lockstep.on_liveliness(&key, up); Ok(None) }
                }
            }
        };
        finish(scored, &mut arrivals, &mut log, session, &keys).await?;
        if lockstep.ready() {
            finish(lockstep.score(Instant::now()), &mut arrivals, &mut log, session, &keys).await?;
        }
        if lockstep.done() {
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

/// Logs a scored step (with when its reports came, taken from `arrivals`), then publishes its Δ.
async fn finish(
    scored: Result<Option<Scored>, convcao_score::ScoreError>,
    arrivals: &mut BTreeMap<(UavId, u64), u64>,
    log: &mut RunLog,
    session: &zenoh::Session,
    keys: &Keys,
) -> Result<(), CoordinatorError> {
    let Scored { mut record, message } = match scored {
        Ok(Some(s)) => s,
        Ok(None) => return Ok(()),
        // The configuration and every report were validated: a failure here is a bug, not bad input.
        Err(e) => {
            warn!("scoring failed, the step is skipped: {e}");
            return Ok(());
        }
    };
    let reports_us = record.uavs.iter().filter_map(|u| Some((u.uav, arrivals.get(&(u.uav, record.step)).copied()?)));
    let message = encode(&message);
    let (reports_us, scored_us, delta_bytes) = (reports_us.collect(), wall_clock_us(), message.len());
    record.timeline = Some(ScoredTimes { reports_us, scored_us, delta_bytes });
    // What is kept is bounded like the reports themselves: only the next steps' (a restarted sim counts from 0).
    arrivals.retain(|&(_, step), _| step > record.step && step <= record.step + 1 + crate::lockstep::AHEAD_STEPS);
    log.append(&record)?;
    convcao_process::net::publish(session, keys.contributions(), message)
        .await
        .map_err(|e| CoordinatorError::Zenoh(e.to_string()))
}
