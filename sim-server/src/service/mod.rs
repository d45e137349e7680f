//! The sim-server on Zenoh: the [`Lockstep`] fed from a bounded inbox (commands, spawn and despawn requests,
//! agents' liveliness), each step's states, frames, ground truth and tick published in that order
//! ([`publish`]). The world advances only when every live UAV has a command for the step, or the step timeout
//! passes. What the run measured is in [`timeline`].

mod publish;
pub mod timeline;

use crate::lockstep::{Lockstep, WorldConfig};
use convcao_process::{Inbox, forward_liveliness, forward_samples, wall_clock_us};
use convcao_proto::keys::{Keys, Role, RunName};
use convcao_proto::messages::{PoseCommand, SpawnRequest};
use convcao_proto::{Message, UavId};
use publish::publish_step;
use std::collections::BTreeSet;
use std::future::Future;
use std::pin::Pin;
use std::time::{Duration, Instant};
use timeline::{RenderTimes, StepTimes};
use tracing::{info, warn};

pub use timeline::{FrameTimes, ServerSummary};

/// How the server runs.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    pub run: RunName,
    pub world: WorldConfig,
    /// Longest wait for the live UAVs' commands before a step advances anyway.
    pub step_timeout: Duration,
    /// Wait for this many UAVs before the first step (bounded by `start_timeout`), so that a run starts the same
    /// way however the processes are scheduled.
    pub expect_uavs: usize,
    pub start_timeout: Duration,
    /// Stop after this many steps.
    pub max_steps: Option<u64>,
    /// Missed commands in a row after which a UAV leaves the lockstep until it commands in time again.
    pub silent_steps: u32,
    /// With no live UAV, wait this long for one, then fail.
    pub empty_timeout: Duration,
    pub publish_truth: bool,
    /// Append each step's timeline here ([`StepTimes`], one JSON line per step).
    pub timeline: Option<std::path::PathBuf>,
    /// Threads that render a step's frames ([`crate::frames::default_threads`]: every core).
    pub render_threads: usize,
}

/// Why the server stopped before its last step.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(
        "no live agent for {waited_s:.0} s at step {step} (every agent died or was cut off): the run stops here \
         rather than count steps nobody flew"
    )]
    Empty { step: u64, waited_s: f64 },
}

enum Event {
    Command(String, Vec<u8>),
    Spawn(String, Vec<u8>),
    Despawn(String, Vec<u8>),
    Alive(String, bool),
}

/// Whether a wait ended as it should, or on the stop signal (or a closed inbox): then the server stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Flow {
    Go,
    Stop,
}

/// Runs the server until `max_steps` or until `stop` resolves.
pub async fn serve(
    session: &zenoh::Session,
    config: ServerConfig,
    stop: impl Future<Output = ()>,
) -> anyhow::Result<ServerSummary> {
    let mut shell = Shell::open(session, config).await?;
    tokio::pin!(stop);
    shell.run(stop).await?;
    Ok(shell.finish())
}

/// The lockstep with its inbox, its Zenoh session and what it measures.
struct Shell<'a> {
    session: &'a zenoh::Session,
    config: ServerConfig,
    keys: Keys,
    inbox: Inbox<Event>,
    sim: Lockstep,
    summary: ServerSummary,
    timeline: Option<std::fs::File>,
    // Kept for their lifetime: dropping one undeclares it.
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl<'a> Shell<'a> {
    async fn open(session: &'a zenoh::Session, config: ServerConfig) -> anyhow::Result<Self> {
        let keys = Keys::new(&config.run);
        // Payloads up to 64 KiB reach the decoder, which names what is wrong with them; larger ones cannot be
        // any message of this link and are dropped unread.
        let max = (64 << 10).max(SpawnRequest::MAX_BYTES).max(PoseCommand::MAX_BYTES);
        let inbox = Inbox::<Event>::new(4096, 256 * max, max);
        let subscribers = vec![
            forward_samples(session, keys.commands_all(), &inbox.sender(), Event::Command).await?,
            forward_samples(session, keys.spawns_all(), &inbox.sender(), Event::Spawn).await?,
            forward_samples(session, keys.despawns_all(), &inbox.sender(), Event::Despawn).await?,
            forward_liveliness(session, keys.alive_all(Role::Agent), &inbox.sender(), Event::Alive).await?,
        ];
        let token = session
            .liveliness()
            .declare_token(keys.alive(Role::Sim, 0))
            .await
            .map_err(|e| anyhow::anyhow!("cannot declare the liveliness token: {e}"))?;
        let timeline = match &config.timeline {
            Some(path) => Some(
                std::fs::File::create(path).map_err(|e| anyhow::anyhow!("cannot create {}: {e}", path.display()))?,
            ),
            None => None,
        };
        let mut sim = Lockstep::new(config.world.clone(), keys.clone());
        sim.silent_after = config.silent_steps;
        Ok(Self {
            session,
            config,
            keys,
            inbox,
            sim,
            summary: ServerSummary::default(),
            timeline,
            _subscribers: subscribers,
            _token: token,
        })
    }

    /// The steps, from waiting for the swarm to the last one.
    async fn run(&mut self, mut stop: Pin<&mut impl Future<Output = ()>>) -> anyhow::Result<()> {
        if self.await_swarm(&mut stop).await == Flow::Stop {
            return Ok(());
        }
        loop {
            self.sim.apply_boundary();
            if self.await_live_agent(&mut stop).await? == Flow::Stop {
                return Ok(());
            }
            let live = self.sim.live();
            let paced = tokio::time::Instant::now() + Duration::from_millis(self.config.world.world.step_period_ms);
            let mut times = self.publish(&live).await?;
            self.summary.render_samples.extend(times.frames.iter().map(|f| f.render_ms));
            self.summary.render_cpu_samples.extend(times.frames.iter().map(|f| f.render_cpu_ms));
            if self.collect_commands(&live, &mut times, &mut stop).await == Flow::Stop {
                return Ok(());
            }
            tokio::select! {
                _ = stop.as_mut() => return Ok(()),
                _ = tokio::time::sleep_until(paced) => {}
            }
            times.advanced_us = wall_clock_us();
            self.summary.collisions += self.sim.advance();
            self.summary.steps = self.sim.world.step;
            self.append_timeline(&times);
            if self.config.max_steps.is_some_and(|m| self.sim.world.step >= m) {
                // Publish the final state so agents see the last tick, then stop.
                self.publish(&self.sim.live()).await?;
                info!(steps = self.sim.world.step, "reached the last step");
                // The last frames tell the agents the run is over; closing the session at once can drop them on
                // their way (seen on TLS links), and an agent would then wait for a step that never comes.
                tokio::time::sleep(Duration::from_millis(500)).await;
                return Ok(());
            }
        }
    }

    /// Before step 0: waits for the expected swarm, bounded by the start timeout.
    async fn await_swarm(&mut self, stop: &mut Pin<&mut impl Future<Output = ()>>) -> Flow {
        let start_deadline = Instant::now() + self.config.start_timeout;
        loop {
            self.sim.apply_boundary();
            let n = self.sim.world.uavs.len();
            // Past the deadline with nobody at all, the empty-swarm wait decides.
            if n >= self.config.expect_uavs.max(1) || Instant::now() >= start_deadline {
                return Flow::Go;
            }
            tokio::select! {
                _ = stop.as_mut() => return Flow::Stop,
                event = tokio::time::timeout(Duration::from_millis(100), self.inbox.recv()) => {
                    if let Ok(Some(e)) = event {
                        self.handle(e);
                    }
                }
            }
        }
    }

    /// With no live agent, nobody to fly for: waits for one (a restarted agent, a healed link), bounded by the
    /// empty timeout, after which the run fails.
    async fn await_live_agent(&mut self, stop: &mut Pin<&mut impl Future<Output = ()>>) -> anyhow::Result<Flow> {
        if !self.sim.alive().is_empty() {
            return Ok(Flow::Go);
        }
        let wait = self.config.empty_timeout;
        warn!(
            step = self.sim.world.step,
            wait_s = wait.as_secs_f64(),
            "no live agent: waiting for one before the step goes on"
        );
        let deadline = tokio::time::Instant::now() + wait;
        while self.sim.alive().is_empty() {
            tokio::select! {
                _ = stop.as_mut() => return Ok(Flow::Stop),
                _ = tokio::time::sleep_until(deadline) => {
                    return Err(ServeError::Empty { step: self.sim.world.step, waited_s: wait.as_secs_f64() }.into());
                }
                event = self.inbox.recv() => match event {
                    Some(e) => { self.handle(e); }
                    None => return Ok(Flow::Stop),
                },
            }
            self.sim.apply_boundary();
        }
        info!(step = self.sim.world.step, live = ?self.sim.alive(), "an agent is back: the run goes on");
        Ok(Flow::Go)
    }

    /// Waits for every live UAV's command for this step, or the step timeout; notes when each came.
    async fn collect_commands(
        &mut self,
        live: &[UavId],
        times: &mut StepTimes,
        stop: &mut Pin<&mut impl Future<Output = ()>>,
    ) -> Flow {
        let deadline = tokio::time::Instant::now() + self.config.step_timeout;
        let mut waiting: BTreeSet<UavId> = live.iter().copied().collect();
        while !waiting.is_empty() {
            tokio::select! {
                _ = stop.as_mut() => return Flow::Stop,
                _ = tokio::time::sleep_until(deadline) => {
                    self.summary.timed_out_steps += 1;
                    warn!(step = self.sim.world.step, missing = ?waiting, "step timed out waiting for commands");
                    self.sim.missed_commands(&waiting);
                    return Flow::Go;
                }
                event = self.inbox.recv() => match event {
                    Some(e) => {
                        if let Some(id) = self.handle(e) {
                            times.commands.push((id, wall_clock_us()));
                            waiting.remove(&id);
                        }
                        waiting.retain(|id| self.sim.is_alive(id));
                    }
                    None => return Flow::Stop,
                },
            }
        }
        Flow::Go
    }

    /// One event into the lockstep; the UAV whose command for this step it was.
    fn handle(&mut self, event: Event) -> Option<UavId> {
        self.inbox.drain_drops(&mut self.sim.refusals);
        match event {
            Event::Command(k, b) => return self.sim.on_command(&k, &b),
            Event::Spawn(k, b) => self.sim.on_spawn(&k, &b),
            Event::Despawn(k, b) => self.sim.on_despawn(&k, &b),
            Event::Alive(k, up) => self.sim.on_liveliness(&k, up),
        }
        None
    }

    async fn publish(&self, live: &[UavId]) -> anyhow::Result<StepTimes> {
        let (session, keys, sim, config) = (self.session, &self.keys, &self.sim, &self.config);
        publish_step(session, keys, sim, (&sim.alive(), live), config.render_threads, config.publish_truth).await
    }

    fn append_timeline(&mut self, times: &StepTimes) {
        let Some(file) = &mut self.timeline else { return };
        let line = serde_json::to_string(times).expect("step times serialise") + "\n";
        if let Err(e) = std::io::Write::write_all(file, line.as_bytes()) {
            warn!("step timeline: {e}");
        }
    }

    fn finish(self) -> ServerSummary {
        let mut summary = self.summary;
        summary.rejected = self.sim.refusals.clone();
        summary.spawned = self.sim.spawned;
        summary.silenced = self.sim.silenced;
        summary.render_ms = RenderTimes::of(&summary.render_samples);
        summary.render_cpu_ms = RenderTimes::of(&summary.render_cpu_samples);
        summary
    }
}
