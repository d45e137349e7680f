//! The agent's shell: the agent node ([`crate::node`]) on Zenoh (`agent run`). It forwards the UAV's frames
//! and the coordinator's Δ into a bounded inbox, publishes what the node returns, keeps the clock (Δ timeout,
//! re-asking for its UAV while the sim-server is away) and appends the node's log lines to the agent's log.
//! In the decentralised mode ([`decentralised`]) the agent scores its own Δ_i from its neighbours' reports
//! instead of waiting for a coordinator's.

mod decentralised;

use crate::detect::OnnxDetector;
use crate::peers::CoordinationMode;
use crate::{AgentFile, AgentNode, AgentTimes, FrameOutcome, StepLine};
use anyhow::Context;
use convcao_process::net::publish;
use convcao_process::{Inbox, forward_samples, open_session, runtime, thread_cpu_ms, wall_clock_us};
use convcao_proto::keys::{Keys, Role, RunName};
use convcao_proto::messages::{MAX_UAVS, SensorFrame, SpawnRequest, StepContributions};
use convcao_proto::{Message, UavId, encode};
use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};
use tracing::{info, warn};

enum Event {
    Frame(String, Vec<u8>),
    Contributions(String, Vec<u8>),
    /// The decentralised mode's: the sim's tick and cameras, the agents' footprints and statuses, their liveliness.
    Tick(String, Vec<u8>),
    Cameras(String, Vec<u8>),
    Footprint(String, Vec<u8>),
    Status(String, Vec<u8>),
    Alive(String, bool),
}

impl Event {
    /// Its payload's size, for what the agent receives besides its frames (0 for a frame).
    fn coordination_bytes(&self) -> u64 {
        match self {
            Event::Frame(..) | Event::Alive(..) => 0,
            Event::Contributions(_, b)
            | Event::Tick(_, b)
            | Event::Cameras(_, b)
            | Event::Footprint(_, b)
            | Event::Status(_, b) => b.len() as u64,
        }
    }
}

/// What the agent listens to: dropping it undeclares them.
struct Listening {
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    /// The decentralised mode's answers to the neighbours' queries for its reports.
    _queryable: Option<zenoh::query::Queryable<()>>,
}

/// How a step's wait for Δ(k) ended.
enum Waited {
    /// Δ(k) came after this many milliseconds (the decentralised mode: the agent's own, scored), with the
    /// members it did without.
    Delta(f64, Vec<UavId>),
    /// Δ(k) did not come in time, and these members were not heard.
    TimedOut(Vec<UavId>),
    /// The next frame came first: the sim moved on without this agent.
    Overtaken(SensorFrame),
    Stop,
}

/// Re-asking is harmless (the sim-server keeps an existing UAV), so a restarted server gets its swarm back
/// within about two seconds.
const RESPAWN_AFTER: Duration = Duration::from_secs(2);

/// Flies UAV `uav` of the run described by `file` until its last step (or Ctrl-C/SIGTERM), appending its
/// per-step log lines (JSON) to `log`.
pub fn run(uav: UavId, file: &AgentFile, log: Option<&Path>) -> anyhow::Result<()> {
    let detector = OnnxDetector::load(&file.detector).context("cannot load the detector")?;
    let node = AgentNode::new(uav, file, detector)?;
    let log = match log {
        Some(p) => Some(
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .with_context(|| format!("cannot open the agent log {}", p.display()))?,
        ),
        None => None,
    };
    let keys = Keys::new(&RunName::new(&file.common.run.name)?);
    let delta_timeout = Duration::from_millis(file.common.timeouts.delta_ms);
    runtime(1)?.block_on(async {
        let lost = Duration::from_millis(file.common.timeouts.router_lost_ms);
        let identity = convcao_process::security::Identity::Agent(uav.0);
        let session = open_session(&file.common.zenoh, identity, lost).await?;
        let decentralised = (file.coordination.mode == CoordinationMode::Decentralised)
            .then(|| decentralised::Decentralised::new(uav, file));
        let shell = Shell { node, keys, delta_timeout, log, decentralised, received: 0 };
        let result = convcao_process::while_linked(&session, &file.common.zenoh, lost, shell.fly(&session)).await;
        let _ = session.close().await;
        result
    })
}

/// A second agent with this id would fly the same UAV: refused while the id's liveliness token exists. A token
/// left by an agent that just died goes with its link lease, so the check is repeated for a few seconds first.
async fn refuse_duplicate(session: &zenoh::Session, token: &str) -> anyhow::Result<()> {
    let deadline = Instant::now() + Duration::from_secs(4);
    loop {
        let replies = session
            .liveliness()
            .get(token)
            .timeout(Duration::from_millis(500))
            .await
            .map_err(|e| anyhow::anyhow!("cannot query the liveliness of {token}: {e}"))?;
        let mut taken = false;
        while let Ok(reply) = replies.recv_async().await {
            taken |= reply.result().is_ok();
        }
        if !taken {
            return Ok(());
        }
        if Instant::now() >= deadline {
            anyhow::bail!("another agent with this id is running in this run (its liveliness token {token} exists)");
        }
        warn!(token, "another agent holds this id's token; waiting for it to go");
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}

struct Shell {
    node: AgentNode<OnnxDetector>,
    keys: Keys,
    delta_timeout: Duration,
    log: Option<std::fs::File>,
    /// The decentralised mode's own scoring; `None` in the central mode.
    decentralised: Option<decentralised::Decentralised>,
    /// Payload bytes received besides the frames since the last step's line ([`AgentTimes::received_bytes`]).
    received: u64,
}

impl Shell {
    async fn fly(mut self, session: &zenoh::Session) -> anyhow::Result<()> {
        let uav = self.node.uav();
        // A few frames of slack: the lockstep sends one frame and one Δ per step (the decentralised mode: a
        // tick, and a footprint and a status of every member, for this step and the next).
        let mut inbox = Inbox::<Event>::new(64 + 6 * MAX_UAVS, 8 * SensorFrame::MAX_BYTES, SensorFrame::MAX_BYTES);
        let _frames = forward_samples(session, self.keys.frame(uav), &inbox.sender(), Event::Frame).await?;
        let _listening = match &mut self.decentralised {
            Some(d) => d.listen(session, &self.keys, &inbox.sender()).await?,
            None => Listening {
                _subscribers: vec![
                    forward_samples(session, self.keys.contributions(), &inbox.sender(), Event::Contributions).await?,
                ],
                _queryable: None,
            },
        };
        refuse_duplicate(session, &self.keys.alive(Role::Agent, uav.0)).await?;
        let _token = session
            .liveliness()
            .declare_token(self.keys.alive(Role::Agent, uav.0))
            .await
            .map_err(|e| anyhow::anyhow!("cannot declare the liveliness token: {e}"))?;
        let spawn = encode(&SpawnRequest { uav, slot: None, start: None });
        let z = |e: zenoh::Error| anyhow::anyhow!("cannot publish: {e}");
        publish(session, self.keys.spawn(uav), spawn.clone()).await.map_err(z)?;
        info!(%uav, "asked for its UAV");
        let stop = convcao_process::net::shutdown_signal();
        tokio::pin!(stop);
        let mut last_frame = Instant::now();
        let mut pending: Option<SensorFrame> = None;
        loop {
            let frame = match pending.take() {
                Some(f) => f,
                None => tokio::select! {
                    _ = &mut stop => return Ok(()),
                    _ = tokio::time::sleep(Duration::from_secs(1)) => {
                        if self.node.last_step().is_none() || last_frame.elapsed() > RESPAWN_AFTER {
                            // No sim-server yet, or it went away: ask again (a restarted server needs it).
                            publish(session, self.keys.spawn(uav), spawn.clone()).await.map_err(z)?;
                        }
                        continue;
                    }
                    event = inbox.recv() => match event.inspect(|e| self.received += e.coordination_bytes()) {
                        None => return Ok(()),
                        Some(Event::Contributions(..)) => continue, // for a step this agent is not in
                        Some(Event::Frame(key, bytes)) => match self.decode::<SensorFrame>(&inbox, &key, &bytes) {
                            Some(f) => f,
                            None => continue,
                        },
                        Some(other) => {
                            // The decentralised mode's messages of a step this agent has not reached yet.
                            if let Some(d) = &mut self.decentralised {
                                d.on_event(other, self.node.refusals_mut(), &inbox, &self.keys);
                            }
                            continue;
                        }
                    },
                },
            };
            last_frame = Instant::now();
            let frame_us = wall_clock_us();
            let (started, cpu) = (Instant::now(), thread_cpu_ms());
            let report = match self.node.on_frame(&frame) {
                FrameOutcome::Refused => continue,
                FrameOutcome::RunOver => {
                    info!(%uav, step = frame.step, "the run is over");
                    return Ok(());
                }
                FrameOutcome::Report(r) => r,
            };
            let (detect_ms, detect_cpu_ms) = (started.elapsed().as_secs_f64() * 1e3, thread_cpu_ms() - cpu);
            let encoded = encode(&report);
            let report_bytes = encoded.len();
            if let Some(d) = &mut self.decentralised {
                d.keep_report(&report, &encoded, frame.step);
            }
            publish(session, self.keys.detections(uav), encoded).await.map_err(z)?;
            let published = Instant::now();
            let report_us = wall_clock_us();
            let mut times = AgentTimes {
                frame_us,
                report_us,
                delta_us: None,
                command_us: None,
                report_bytes,
                command_bytes: 0,
                received_bytes: 0,
            };
            let deadline = tokio::time::Instant::now() + self.delta_timeout;
            let waited = match self.decentralised.take() {
                Some(mut d) => {
                    let waited = d.exchange(&mut self, session, &mut inbox, &mut stop, &report, deadline).await;
                    self.decentralised = Some(d);
                    waited?
                }
                None => self.wait_for_delta(&mut inbox, &mut stop, deadline, published).await,
            };
            let (latency_ms, unheard) = match waited {
                Waited::Stop => return Ok(()),
                Waited::Overtaken(f) => {
                    // Too late to command step k.
                    pending = Some(f);
                    times.received_bytes = std::mem::take(&mut self.received);
                    if let Some(line) = self.node.abandon() {
                        self.write_log(StepLine { detect_ms, detect_cpu_ms, timeline: Some(times), ..line });
                    }
                    continue;
                }
                Waited::Delta(ms, unheard) => {
                    times.delta_us = Some(wall_clock_us());
                    (Some(ms), unheard)
                }
                Waited::TimedOut(unheard) => (None, unheard),
            };
            if !unheard.is_empty() {
                warn!(%uav, step = frame.step, ?unheard, "members not heard in time: scored and steered without them");
            }
            let Some((command, line)) = self.node.decide() else { continue };
            let command = encode(&command);
            times.command_bytes = command.len();
            publish(session, self.keys.command(uav), command).await.map_err(z)?;
            times.command_us = Some(wall_clock_us());
            times.received_bytes = std::mem::take(&mut self.received);
            self.write_log(StepLine {
                detect_ms,
                detect_cpu_ms,
                delta_latency_ms: latency_ms,
                unheard,
                timeline: Some(times),
                ..line
            });
            // Done with the last command: waiting for the final frame would leave an agent that missed it (a
            // link lost at the end) running after the run.
            if self.node.is_last_step(frame.step) {
                info!(%uav, step = frame.step, "the run is over: its last step is commanded");
                return Ok(());
            }
        }
    }

    /// The central mode: waits for the coordinator's Δ(k) until `deadline`; a newer frame means the sim moved on.
    async fn wait_for_delta(
        &mut self,
        inbox: &mut Inbox<Event>,
        stop: &mut (impl std::future::Future<Output = ()> + Unpin),
        deadline: tokio::time::Instant,
        published: Instant,
    ) -> Waited {
        loop {
            tokio::select! {
                _ = &mut *stop => return Waited::Stop,
                _ = tokio::time::sleep_until(deadline) => return Waited::TimedOut(Vec::new()),
                event = inbox.recv() => match event.inspect(|e| self.received += e.coordination_bytes()) {
                    None => return Waited::Stop,
                    Some(Event::Frame(key, bytes)) => {
                        if let Some(f) = self.decode::<SensorFrame>(inbox, &key, &bytes)
                            && self.node.accepts(&f)
                        {
                            return Waited::Overtaken(f);
                        }
                    }
                    Some(Event::Contributions(key, bytes)) => {
                        if let Some(c) = self.decode::<StepContributions>(inbox, &key, &bytes)
                            && self.node.on_contributions(&c)
                        {
                            return Waited::Delta(published.elapsed().as_secs_f64() * 1e3, Vec::new());
                        }
                    }
                    Some(_) => {}
                },
            }
        }
    }

    /// An untrusted payload decoded, or refused and counted (with whatever the inbox had to drop).
    fn decode<M: Message>(&mut self, inbox: &Inbox<Event>, key: &str, bytes: &[u8]) -> Option<M> {
        let refusals = self.node.refusals_mut();
        inbox.drain_drops(refusals);
        let what = key.rsplit('/').next().unwrap_or("message");
        refusals.decode(what, key, bytes)
    }

    fn write_log(&mut self, line: StepLine) {
        let Some(file) = &mut self.log else { return };
        let text = serde_json::to_string(&line).expect("log lines serialise") + "\n";
        if let Err(e) = file.write_all(text.as_bytes()) {
            warn!("agent log: {e}");
        }
    }
}
