//! The sim-server on Zenoh: serves sensor frames and UAV states, takes pose commands and spawn/despawn
//! requests, announces ticks and publishes ground truth on its own key space, in the lockstep of DESIGN.md:
//! the world advances only when every live UAV has a command for the step, or the step timeout passes.
//!
//! A UAV is live while its agent's liveliness token exists. A UAV whose agent died stays in the world,
//! hovering, out of the lockstep; an agent restarted with the same id gets it back by asking to spawn again.
//! Every message is decoded and validated; one that is refused is logged with its reason and counted.

use crate::camera::CameraSpec;
use crate::dataset::sample_pose;
use crate::truth;
use crate::world::World;
use convcao_proto::keys::{Keys, Role, RunName};
use convcao_proto::messages::{DespawnRequest, PoseCommand, SensorFrame, SpawnRequest, Tick, UavState};
use convcao_proto::{Message, MonitorPose, Refusals, UavId, encode};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use tracing::{info, warn};

/// How the server runs.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    pub run: RunName,
    pub seed: u64,
    /// Operational area (0, 1, 2 for #1, #2, #3) where UAVs spawn when they do not ask for a pose.
    pub area: usize,
    pub camera: CameraSpec,
    /// Longest wait for the live UAVs' commands before a step advances anyway.
    pub step_timeout: Duration,
    /// Wait for this many UAVs before the first step (bounded by `start_timeout`), so that a run starts the same
    /// way however the processes are scheduled.
    pub expect_uavs: usize,
    pub start_timeout: Duration,
    /// Stop after this many steps.
    pub max_steps: Option<u64>,
    pub publish_truth: bool,
    pub world: WorldSection,
}

/// The `[sim]` section of the run's file: how the world behaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldSection {
    /// Freeze the traffic where it stands after `warmup_steps`: a static scene, to tell the algorithm's
    /// behaviour apart from the noise moving traffic puts into Δ.
    pub frozen_traffic: bool,
    /// Steps of traffic simulated before step 0 (the queues and flows build up).
    pub warmup_steps: u32,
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
) -> Result<ServerSummary, zenoh::Error> {
    let keys = Keys::new(&config.run);
    let (tx, mut rx) = mpsc::unbounded_channel::<Event>();
    let subscribe = |key: String, make: fn(String, Vec<u8>) -> Event| {
        let tx = tx.clone();
        session.declare_subscriber(key).callback(move |sample| {
            let _ = tx.send(make(sample.key_expr().as_str().to_owned(), sample.payload().to_bytes().into_owned()));
        })
    };
    let _commands = subscribe(keys.commands_all(), Event::Command).await?;
    let _spawns = subscribe(keys.spawns_all(), Event::Spawn).await?;
    let _despawns = subscribe(keys.despawns_all(), Event::Despawn).await?;
    let alive_tx = tx.clone();
    let _alive = session
        .liveliness()
        .declare_subscriber(keys.alive_all(Role::Agent))
        .history(true)
        .callback(move |sample| {
            let up = sample.kind() == zenoh::sample::SampleKind::Put;
            let _ = alive_tx.send(Event::Alive(sample.key_expr().as_str().to_owned(), up));
        })
        .await?;
    let _token = session.liveliness().declare_token(keys.alive(Role::Sim, 0)).await?;

    let mut server = Server::new(config, keys);
    tokio::pin!(stop);
    // Before step 0: wait for the expected swarm, bounded.
    let start_deadline = Instant::now() + server.config.start_timeout;
    loop {
        server.apply_boundary();
        if server.world.uavs.len() >= server.config.expect_uavs.max(1)
            || Instant::now() >= start_deadline && !server.world.uavs.is_empty()
        {
            break;
        }
        tokio::select! {
            _ = &mut stop => return Ok(server.summary),
            event = tokio::time::timeout(Duration::from_millis(100), rx.recv()) => {
                if let Ok(Some(e)) = event {
                    server.handle(e);
                }
            }
        }
    }
    loop {
        server.apply_boundary();
        let live = server.live();
        server.publish_step(session, &live).await?;
        // Wait for every live UAV's command for this step, or the timeout.
        let deadline = tokio::time::Instant::now() + server.config.step_timeout;
        let mut waiting: BTreeSet<UavId> = live.iter().copied().collect();
        while !waiting.is_empty() {
            tokio::select! {
                _ = &mut stop => return Ok(server.summary),
                _ = tokio::time::sleep_until(deadline) => {
                    server.summary.timed_out_steps += 1;
                    warn!(step = server.world.step, missing = ?waiting, "step timed out waiting for commands");
                    break;
                }
                event = rx.recv() => match event {
                    Some(e) => {
                        if let Some(id) = server.handle(e) {
                            waiting.remove(&id);
                        }
                        waiting.retain(|id| server.alive.contains(id));
                    }
                    None => return Ok(server.summary),
                },
            }
        }
        server.world.advance();
        server.summary.steps = server.world.step;
        server.summary.collisions += server.world.uavs.values().filter(|u| u.collided).count() as u64;
        if server.config.max_steps.is_some_and(|m| server.world.step >= m) {
            // Publish the final state so agents see the last tick, then stop.
            let live = server.live();
            server.publish_step(session, &live).await?;
            info!(steps = server.world.step, "reached the last step");
            return Ok(server.summary);
        }
    }
}

struct Server {
    config: ServerConfig,
    keys: Keys,
    world: World,
    /// Agents whose liveliness token exists.
    alive: BTreeSet<UavId>,
    pending_spawns: BTreeMap<UavId, SpawnRequest>,
    pending_despawns: BTreeSet<UavId>,
    /// Commands received for the current step.
    commanded: BTreeSet<UavId>,
    summary: ServerSummary,
}

impl Server {
    fn new(config: ServerConfig, keys: Keys) -> Self {
        let mut world = World::new(config.seed, config.camera);
        for _ in 0..config.world.warmup_steps {
            world.traffic.advance(crate::world::STEP_S);
        }
        world.traffic_moves = !config.world.frozen_traffic;
        Self {
            config,
            keys,
            world,
            alive: BTreeSet::new(),
            pending_spawns: BTreeMap::new(),
            pending_despawns: BTreeSet::new(),
            commanded: BTreeSet::new(),
            summary: ServerSummary::default(),
        }
    }

    fn reject(&mut self, what: &str, key: &str, reason: &str) {
        self.summary.rejected.refuse(what, key, reason);
    }

    fn decoded<M: Message>(&mut self, what: &str, key: &str, bytes: &[u8]) -> Option<(UavId, M)> {
        let Ok(uav) = self.keys.uav_of(key) else {
            self.reject(what, key, "foreign_key");
            return None;
        };
        self.summary.rejected.decode(what, key, bytes).map(|m| (uav, m))
    }

    /// Handles one event; returns the UAV whose command for this step arrived.
    fn handle(&mut self, event: Event) -> Option<UavId> {
        match event {
            Event::Command(key, bytes) => {
                let (uav, cmd) = self.decoded::<PoseCommand>("command", &key, &bytes)?;
                if cmd.uav != uav {
                    self.reject("command", &key, "uav_mismatch");
                } else if !self.world.uavs.contains_key(&uav) {
                    self.reject("command", &key, "unknown_uav");
                } else if cmd.step != self.world.step {
                    self.reject("command", &key, "wrong_step");
                } else if cmd.target.x.abs() > WORLD_LIMIT_M || cmd.target.y.abs() > WORLD_LIMIT_M {
                    self.reject("command", &key, "out_of_world");
                } else {
                    self.world.uavs.get_mut(&uav).expect("checked").target = cmd.target;
                    self.commanded.insert(uav);
                    return Some(uav);
                }
                None
            }
            Event::Spawn(key, bytes) => {
                let (uav, req) = self.decoded::<SpawnRequest>("spawn", &key, &bytes)?;
                if req.uav != uav {
                    self.reject("spawn", &key, "uav_mismatch");
                } else if req.start.is_some_and(|p| p.x.abs() > WORLD_LIMIT_M || p.y.abs() > WORLD_LIMIT_M) {
                    self.reject("spawn", &key, "out_of_world");
                } else {
                    self.pending_despawns.remove(&uav);
                    self.pending_spawns.insert(uav, req);
                }
                None
            }
            Event::Despawn(key, bytes) => {
                let (uav, req) = self.decoded::<DespawnRequest>("despawn", &key, &bytes)?;
                if req.uav != uav {
                    self.reject("despawn", &key, "uav_mismatch");
                } else {
                    self.pending_spawns.remove(&uav);
                    self.pending_despawns.insert(uav);
                }
                None
            }
            Event::Alive(key, up) => {
                match self.keys.parse_alive(&key) {
                    Ok((Role::Agent, id)) => {
                        if up {
                            self.alive.insert(UavId(id));
                        } else {
                            info!(uav = id, "agent lost");
                            self.alive.remove(&UavId(id));
                        }
                    }
                    _ => self.reject("liveliness", &key, "foreign_key"),
                }
                None
            }
        }
    }

    /// Joins and leaves take effect here, between steps.
    fn apply_boundary(&mut self) {
        self.commanded.clear();
        for uav in std::mem::take(&mut self.pending_despawns) {
            if self.world.despawn(uav) {
                info!(%uav, "despawned");
            }
        }
        for (uav, req) in std::mem::take(&mut self.pending_spawns) {
            if self.world.uavs.contains_key(&uav) {
                continue; // an agent back after a restart: its UAV is still here
            }
            let slot = req.slot.unwrap_or(uav.0.min(255));
            let pose = req.start.unwrap_or_else(|| self.spawn_pose(uav, slot));
            self.world.spawn(uav, slot, pose);
            self.summary.spawned += 1;
            info!(%uav, slot, x = pose.x, y = pose.y, "spawned");
        }
    }

    /// A start pose drawn from the seed and the UAV id: inside the area, clear of buildings and other UAVs.
    fn spawn_pose(&self, uav: UavId, slot: u32) -> MonitorPose {
        let mut rng = ChaCha8Rng::seed_from_u64(self.config.seed ^ (0x5EED_u64 << 32) ^ uav.0 as u64);
        let area = &self.world.city.areas[self.config.area];
        let altitude = crate::world::altitude_of_slot(slot);
        for _ in 0..1000 {
            let p = sample_pose(&mut rng, area);
            let clear = self.world.city.height_at(p.x, p.y, 3.0) < altitude - 2.0;
            let apart = self.world.uavs.values().all(|u| u.pose.planar_distance(&p) > 4.0);
            if clear && apart {
                return p;
            }
        }
        sample_pose(&mut rng, area)
    }

    /// UAVs in the world whose agents are alive.
    fn live(&self) -> Vec<UavId> {
        self.world.uavs.keys().copied().filter(|id| self.alive.contains(id)).collect()
    }

    async fn publish_step(&mut self, session: &zenoh::Session, live: &[UavId]) -> Result<(), zenoh::Error> {
        let step = self.world.step;
        let objects = self.world.traffic.objects();
        let tick = Tick { step, sim_time_s: step as f64 * crate::world::STEP_S, live: live.to_vec() };
        for (&id, uav) in &self.world.uavs {
            let state = UavState {
                uav: id,
                step,
                pose: uav.pose,
                altitude: uav.altitude,
                velocity: uav.velocity,
                collided: uav.collided,
            };
            convcao_proto::net::publish(session, self.keys.state(id), encode(&state)).await?;
            if live.contains(&id) {
                let camera = self.world.camera_of(uav);
                let frame = self.world.render(&camera, &objects);
                let message = SensorFrame {
                    uav: id,
                    step,
                    camera: camera.pose(),
                    intrinsics: camera.k,
                    rgb: frame.rgb,
                    depth: frame.depth,
                };
                convcao_proto::net::publish(session, self.keys.frame(id), encode(&message)).await?;
            }
        }
        if self.config.publish_truth {
            let truth = truth::in_areas(step, &objects, &self.world.city.areas);
            convcao_proto::net::publish(session, self.keys.truth(), encode(&truth)).await?;
        }
        // The tick last: whoever sees it can fetch everything of the step.
        convcao_proto::net::publish(session, self.keys.tick(), encode(&tick)).await?;
        Ok(())
    }
}

/// Commands and spawns beyond this are out of the world, metres.
const WORLD_LIMIT_M: f64 = crate::city::HALF_EXTENT_M + 200.0;
