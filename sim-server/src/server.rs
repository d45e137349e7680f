//! The sim-server on Zenoh: the [`Lockstep`] fed from a bounded inbox (commands, spawn and despawn requests,
//! agents' liveliness), each step's states, frames, ground truth and tick published in that order. The world
//! advances only when every live UAV has a command for the step, or the step timeout passes.

use crate::frames::{Rendered, render_frames};
use crate::lockstep::{Lockstep, WorldConfig};
use convcao_proto::keys::{Keys, Role, RunName};
use convcao_proto::messages::{PoseCommand, SpawnRequest};
use convcao_proto::net::publish;
use convcao_proto::process::{Inbox, forward_liveliness, forward_samples, wall_clock_us};
use convcao_proto::{Message, Refusals, UavId, encode};
use std::collections::BTreeSet;
use std::time::{Duration, Instant};
use tracing::{info, warn};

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

/// What a run of the server did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct ServerSummary {
    pub steps: u64,
    /// Steps that advanced on the timeout rather than on every command.
    pub timed_out_steps: u64,
    /// Refused messages by reason.
    pub rejected: Refusals,
    pub spawned: u64,
    pub collisions: u64,
    /// Times a UAV left the lockstep for missing its commands.
    pub silenced: u64,
    /// Rendering one UAV's frame (RGB and depth), milliseconds of this process's time.
    pub render_ms: RenderTimes,
    /// The same, in CPU time of the rendering thread.
    pub render_cpu_ms: RenderTimes,
    #[serde(skip)]
    render_samples: Vec<f64>,
    #[serde(skip)]
    render_cpu_samples: Vec<f64>,
}

/// The median and 90th percentile of the frames' render times.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RenderTimes {
    pub median: f64,
    pub p90: f64,
    pub frames: usize,
}

impl RenderTimes {
    fn of(samples: &[f64]) -> Self {
        let mut v: Vec<f64> = samples.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Self::default();
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Self { median: at(0.5), p90: at(0.9), frames: v.len() }
    }
}

/// The sim-server's moments of one step (wall clock, µs since the Unix epoch): with the agents' and the
/// coordinator's, the step's timeline (`swarm bench-scale` turns them into the time per phase).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepTimes {
    pub step: u64,
    /// The step's publishing began (states, then frames).
    pub started_us: u64,
    /// The frames, in the order they were published.
    pub frames: Vec<FrameTimes>,
    /// `(uav, when its command came)`, in the order they came.
    pub commands: Vec<(UavId, u64)>,
    /// The world advanced to the next step.
    pub advanced_us: u64,
    /// Bytes published besides the frames: every UAV's state, and the tick.
    pub state_bytes: usize,
    pub tick_bytes: usize,
}

/// One frame of a step's timeline.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrameTimes {
    pub uav: UavId,
    /// Rendering it, milliseconds: wall time and its thread's CPU time.
    pub render_ms: f64,
    pub render_cpu_ms: f64,
    /// Wall clock, µs: its render began, it was encoded (both on its render thread), it reached the thread that
    /// publishes it, and publishing it ended. The first three are 0 in timelines written before they were kept.
    #[serde(default)]
    pub started_us: u64,
    #[serde(default)]
    pub encoded_us: u64,
    #[serde(default)]
    pub handed_over_us: u64,
    pub published_us: u64,
    /// Its size on the wire.
    pub bytes: usize,
}

impl FrameTimes {
    /// A rendered frame's times, not yet published.
    fn of(frame: &Rendered) -> Self {
        Self {
            uav: frame.uav,
            render_ms: frame.render_ms,
            render_cpu_ms: frame.render_cpu_ms,
            started_us: frame.started_us,
            encoded_us: frame.encoded_us,
            handed_over_us: wall_clock_us(),
            published_us: 0,
            bytes: frame.bytes.len(),
        }
    }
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

/// Runs the server until `max_steps` or until `stop` resolves.
pub async fn serve(
    session: &zenoh::Session,
    config: ServerConfig,
    stop: impl std::future::Future<Output = ()>,
) -> anyhow::Result<ServerSummary> {
    let keys = Keys::new(&config.run);
    // Payloads up to 64 KiB reach the decoder, which names what is wrong with them; larger ones cannot be
    // any message of this link and are dropped unread.
    let max = (64 << 10).max(SpawnRequest::MAX_BYTES).max(PoseCommand::MAX_BYTES);
    let mut inbox = Inbox::<Event>::new(4096, 256 * max, max);
    let _commands = forward_samples(session, keys.commands_all(), &inbox.sender(), Event::Command).await?;
    let _spawns = forward_samples(session, keys.spawns_all(), &inbox.sender(), Event::Spawn).await?;
    let _despawns = forward_samples(session, keys.despawns_all(), &inbox.sender(), Event::Despawn).await?;
    let _alive = forward_liveliness(session, keys.alive_all(Role::Agent), &inbox.sender(), Event::Alive).await?;
    let _token = session
        .liveliness()
        .declare_token(keys.alive(Role::Sim, 0))
        .await
        .map_err(|e| anyhow::anyhow!("cannot declare the liveliness token: {e}"))?;

    let mut timeline = match &config.timeline {
        Some(path) => {
            Some(std::fs::File::create(path).map_err(|e| anyhow::anyhow!("cannot create {}: {e}", path.display()))?)
        }
        None => None,
    };
    let mut sim = Lockstep::new(config.world.clone(), keys.clone());
    sim.silent_after = config.silent_steps;
    let mut summary = ServerSummary::default();
    let finish = |sim: &Lockstep, mut summary: ServerSummary| {
        summary.rejected = sim.refusals.clone();
        summary.spawned = sim.spawned;
        summary.silenced = sim.silenced;
        summary.render_ms = RenderTimes::of(&summary.render_samples);
        summary.render_cpu_ms = RenderTimes::of(&summary.render_cpu_samples);
        summary
    };
    // One event into the lockstep; the UAV whose command for this step it was.
    let handle = |sim: &mut Lockstep, inbox: &Inbox<Event>, event: Event| {
        inbox.drain_drops(&mut sim.refusals);
        match event {
            Event::Command(k, b) => return sim.on_command(&k, &b),
            Event::Spawn(k, b) => sim.on_spawn(&k, &b),
            Event::Despawn(k, b) => sim.on_despawn(&k, &b),
            Event::Alive(k, up) => sim.on_liveliness(&k, up),
        }
        None
    };
    tokio::pin!(stop);
    // Before step 0: wait for the expected swarm, bounded.
    let start_deadline = Instant::now() + config.start_timeout;
    loop {
        sim.apply_boundary();
        let n = sim.world.uavs.len();
        // Past the deadline with nobody at all, the empty-swarm wait below decides.
        if n >= config.expect_uavs.max(1) || Instant::now() >= start_deadline {
            break;
        }
        tokio::select! {
            _ = &mut stop => return Ok(finish(&sim, summary)),
            event = tokio::time::timeout(Duration::from_millis(100), inbox.recv()) => {
                if let Ok(Some(e)) = event {
                    handle(&mut sim, &inbox, e);
                }
            }
        }
    }
    loop {
        sim.apply_boundary();
        if sim.alive().is_empty() {
            // Nobody to fly for: wait for an agent (a restarted one, a healed link), bounded.
            warn!(
                step = sim.world.step,
                wait_s = config.empty_timeout.as_secs_f64(),
                "no live agent: waiting for one before the step goes on"
            );
            let deadline = tokio::time::Instant::now() + config.empty_timeout;
            while sim.alive().is_empty() {
                tokio::select! {
                    _ = &mut stop => return Ok(finish(&sim, summary)),
                    _ = tokio::time::sleep_until(deadline) => {
                        let waited_s = config.empty_timeout.as_secs_f64();
                        return Err(ServeError::Empty { step: sim.world.step, waited_s }.into());
                    }
                    event = inbox.recv() => match event {
                        Some(e) => { handle(&mut sim, &inbox, e); }
                        None => return Ok(finish(&sim, summary)),
                    },
                }
                sim.apply_boundary();
            }
            info!(step = sim.world.step, live = ?sim.alive(), "an agent is back: the run goes on");
        }
        let live = sim.live();
        let paced = tokio::time::Instant::now() + Duration::from_millis(config.world.world.step_period_ms);
        let mut times =
            publish_step(session, &keys, &sim, (&sim.alive(), &live), config.render_threads, config.publish_truth)
                .await?;
        summary.render_samples.extend(times.frames.iter().map(|f| f.render_ms));
        summary.render_cpu_samples.extend(times.frames.iter().map(|f| f.render_cpu_ms));
        // Wait for every live UAV's command for this step, or the timeout.
        let deadline = tokio::time::Instant::now() + config.step_timeout;
        let mut waiting: BTreeSet<UavId> = live.iter().copied().collect();
        while !waiting.is_empty() {
            tokio::select! {
                _ = &mut stop => return Ok(finish(&sim, summary)),
                _ = tokio::time::sleep_until(deadline) => {
                    summary.timed_out_steps += 1;
                    warn!(step = sim.world.step, missing = ?waiting, "step timed out waiting for commands");
                    sim.missed_commands(&waiting);
                    break;
                }
                event = inbox.recv() => match event {
                    Some(e) => {
                        if let Some(id) = handle(&mut sim, &inbox, e) {
                            times.commands.push((id, wall_clock_us()));
                            waiting.remove(&id);
                        }
                        waiting.retain(|id| sim.is_alive(id));
                    }
                    None => return Ok(finish(&sim, summary)),
                },
            }
        }
        tokio::select! {
            _ = &mut stop => return Ok(finish(&sim, summary)),
            _ = tokio::time::sleep_until(paced) => {}
        }
        times.advanced_us = wall_clock_us();
        summary.collisions += sim.advance();
        summary.steps = sim.world.step;
        if let Some(file) = &mut timeline {
            let line = serde_json::to_string(&times).expect("step times serialise") + "\n";
            if let Err(e) = std::io::Write::write_all(file, line.as_bytes()) {
                warn!("step timeline: {e}");
            }
        }
        if config.max_steps.is_some_and(|m| sim.world.step >= m) {
            // Publish the final state so agents see the last tick, then stop.
            let live = sim.live();
            publish_step(session, &keys, &sim, (&sim.alive(), &live), config.render_threads, config.publish_truth)
                .await?;
            info!(steps = sim.world.step, "reached the last step");
            // The last frames tell the agents the run is over; closing the session at once can drop them on
            // their way (seen on TLS links), and an agent would then wait for a step that never comes.
            tokio::time::sleep(Duration::from_millis(500)).await;
            return Ok(finish(&sim, summary));
        }
    }
}

/// Every UAV's state, the frames of the UAVs whose agents are alive (rendered on `render_threads` threads, each
/// published as soon as it is ready, so the first agents detect while the others' frames render), the ground
/// truth, then the tick for the `live` UAVs of the lockstep. Returns the step's timeline so far (its frames and
/// what was published).
async fn publish_step(
    session: &zenoh::Session,
    keys: &Keys,
    sim: &Lockstep,
    (alive, live): (&[UavId], &[UavId]),
    render_threads: usize,
    with_truth: bool,
) -> anyhow::Result<StepTimes> {
    let z = |e: zenoh::Error| anyhow::anyhow!("cannot publish: {e}");
    let started_us = wall_clock_us();
    let objects = sim.world.traffic.objects();
    let mut state_bytes = 0;
    for &id in sim.world.uavs.keys() {
        if let Some(state) = sim.state_of(id) {
            let bytes = encode(&state);
            state_bytes += bytes.len();
            publish(session, keys.state(id), bytes).await.map_err(z)?;
        }
    }
    let framed: Vec<UavId> = sim.world.uavs.keys().copied().filter(|id| alive.contains(id)).collect();
    let mut rendered = Vec::with_capacity(framed.len());
    let multi_thread = tokio::runtime::Handle::current().runtime_flavor() == tokio::runtime::RuntimeFlavor::MultiThread;
    if multi_thread && render_threads > 1 {
        // The render threads are plain threads borrowing the world: this worker blocks on them and publishes
        // each frame through the runtime as it comes.
        let handle = tokio::runtime::Handle::current();
        let mut failed = None;
        tokio::task::block_in_place(|| {
            render_frames(sim, &framed, &objects, render_threads, |frame| {
                let mut times = FrameTimes::of(&frame);
                if failed.is_none() {
                    failed = handle.block_on(publish(session, keys.frame(frame.uav), frame.bytes)).err();
                }
                times.published_us = wall_clock_us();
                rendered.push(times);
            })
        });
        if let Some(e) = failed {
            return Err(z(e));
        }
    } else {
        for &id in &framed {
            let mut one = None;
            render_frames(sim, &[id], &objects, 1, |frame| one = Some(frame));
            if let Some(frame) = one {
                let mut times = FrameTimes::of(&frame);
                publish(session, keys.frame(id), frame.bytes).await.map_err(z)?;
                times.published_us = wall_clock_us();
                rendered.push(times);
            }
        }
    }
    if with_truth {
        publish(session, keys.truth(), encode(&sim.truth(&objects))).await.map_err(z)?;
    }
    let tick = encode(&sim.tick(live));
    let tick_bytes = tick.len();
    publish(session, keys.tick(), tick).await.map_err(z)?;
    let step = sim.world.step;
    Ok(StepTimes { step, started_us, frames: rendered, commands: Vec::new(), advanced_us: 0, state_bytes, tick_bytes })
}
