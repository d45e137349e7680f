//! The agent's shell: the agent node ([`crate::node`]) on Zenoh (`agent run`). It forwards the UAV's frames
//! and the coordinator's Δ into a bounded inbox, publishes what the node returns, keeps the clock (Δ timeout,
//! re-asking for its UAV while the sim-server is away) and appends the node's log lines to the agent's log.

use crate::detect::OnnxDetector;
use crate::{AgentFile, AgentNode, AgentTimes, FrameOutcome, StepLine};
use anyhow::Context;
use convcao_process::net::publish;
use convcao_process::{Inbox, forward_samples, open_session, runtime, thread_cpu_ms, wall_clock_us};
use convcao_proto::keys::{Keys, Role, RunName};
use convcao_proto::messages::{SensorFrame, SpawnRequest, StepContributions};
use convcao_proto::{Message, UavId, encode};
use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};
use tracing::{info, warn};

enum Event {
    Frame(String, Vec<u8>),
    Contributions(String, Vec<u8>),
}

/// Re-asking is harmless (the sim-server keeps an existing UAV), so a restarted server gets its swarm back
/// within about two seconds.
const RESPAWN_AFTER: Duration = Duration::from_secs(2);

/// Flies UAV `uav` of the run described by `file` until its last step (or Ctrl-C/SIGTERM), appending its
/// per-step log lines (JSON) to `log`.
pub fn run(uav: UavId, file: &AgentFile, log: Option<&Path>) -> anyhow::Result<()> {
    if file.coordination.mode == crate::peers::CoordinationMode::Decentralised {
        anyhow::bail!(
            "[coordination] mode = \"decentralised\": this agent process flies the central mode only (the \
             decentralised swarm is flown in-process, swarm experiment --policy convcao-decentralised)"
        );
    }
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
        let session = open_session(&file.common.zenoh, convcao_process::security::Identity::Agent(uav.0)).await?;
        let shell = Shell { node, keys, delta_timeout, log };
        let result = shell.fly(&session).await;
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
}

impl Shell {
    async fn fly(mut self, session: &zenoh::Session) -> anyhow::Result<()> {
        let uav = self.node.uav();
        // A few frames of slack: the lockstep sends one frame and one Δ per step.
        let mut inbox = Inbox::<Event>::new(64, 8 * SensorFrame::MAX_BYTES, SensorFrame::MAX_BYTES);
        let _frames = forward_samples(session, self.keys.frame(uav), &inbox.sender(), Event::Frame).await?;
        let _deltas =
            forward_samples(session, self.keys.contributions(), &inbox.sender(), Event::Contributions).await?;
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
                    event = inbox.recv() => match event {
                        None => return Ok(()),
                        Some(Event::Contributions(..)) => continue, // for a step this agent is not in
                        Some(Event::Frame(key, bytes)) => match self.decode::<SensorFrame>(&inbox, &key, &bytes) {
                            Some(f) => f,
                            None => continue,
                        },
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
            let report = encode(&report);
            let report_bytes = report.len();
            publish(session, self.keys.detections(uav), report).await.map_err(z)?;
            let published = Instant::now();
            let report_us = wall_clock_us();
            let mut times =
                AgentTimes { frame_us, report_us, delta_us: None, command_us: None, report_bytes, command_bytes: 0 };
            // Wait for Δ(k); a newer frame means the sim moved on without us.
            let deadline = tokio::time::Instant::now() + self.delta_timeout;
            let mut latency_ms = None;
            while latency_ms.is_none() {
                tokio::select! {
                    _ = &mut stop => return Ok(()),
                    _ = tokio::time::sleep_until(deadline) => break,
                    event = inbox.recv() => match event {
                        None => return Ok(()),
                        Some(Event::Frame(key, bytes)) => {
                            if let Some(f) = self.decode::<SensorFrame>(&inbox, &key, &bytes)
                                && self.node.accepts(&f)
                            {
                                pending = Some(f);
                                break;
                            }
                        }
                        Some(Event::Contributions(key, bytes)) => {
                            if let Some(c) = self.decode::<StepContributions>(&inbox, &key, &bytes)
                                && self.node.on_contributions(&c)
                            {
                                latency_ms = Some(published.elapsed().as_secs_f64() * 1e3);
                                times.delta_us = Some(wall_clock_us());
                            }
                        }
                    },
                }
            }
            if pending.is_some() {
                // Too late to command step k.
                if let Some(line) = self.node.abandon() {
                    self.write_log(StepLine { detect_ms, detect_cpu_ms, timeline: Some(times), ..line });
                }
                continue;
            }
            let Some((command, line)) = self.node.decide() else { continue };
            let command = encode(&command);
            times.command_bytes = command.len();
            publish(session, self.keys.command(uav), command).await.map_err(z)?;
            times.command_us = Some(wall_clock_us());
            self.write_log(StepLine {
                detect_ms,
                detect_cpu_ms,
                delta_latency_ms: latency_ms,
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

    /// An untrusted payload decoded, or refused and counted (with whatever the inbox had to drop).
    fn decode<M: Message>(&mut self, inbox: &Inbox<Event>, key: &str, bytes: &[u8]) -> Option<M> {
        let refusals = self.node.refusals_mut();
        inbox.drain_drops(refusals);
        let what = if key.ends_with("/frame") { "frame" } else { "contributions" };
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
