//! The sim-server's side of the lockstep as a state machine over plain data: no Zenoh, no async, no clock.
//! It takes pose commands and spawn/despawn requests (untrusted bytes from the key they came on) and the
//! agents' liveliness, applies joins and leaves at the step boundary, and hands out what one step publishes:
//! each UAV's state and, for the live ones, its sensor frame, the ground truth, and the tick (published last,
//! so that whoever sees it can fetch everything of the step).
//!
//! A UAV is live while its agent's liveliness token exists and it has not gone silent: one whose command was
//! missing [`Lockstep::silent_after`] steps in a row is no longer waited for (nor listed in the tick), but still
//! gets its frames, and is back from the step after its next command in time. A UAV whose agent died stays in
//! the world, hovering, out of the lockstep; an agent restarted with the same id gets it back by asking to spawn
//! again.

use crate::camera::CameraSpec;
use crate::dataset::sample_pose;
use crate::truth;
use crate::world::World;
use convcao_process::Membership;
use convcao_proto::keys::Keys;
use convcao_proto::messages::{
    DespawnRequest, GroundTruth, PoseCommand, SensorFrame, SpawnRequest, StepCameras, Tick, UavCamera, UavState,
};
use convcao_proto::{Message, MonitorPose, OperationalArea, Refusals, UavId};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeMap, BTreeSet};
use tracing::{info, warn};

/// The `[sim]` section of the run's file: how the world behaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldSection {
    /// Freeze the traffic where it stands after `warmup_steps`: a static scene, to tell the algorithm's
    /// behaviour apart from the noise moving traffic puts into Δ.
    pub frozen_traffic: bool,
    /// Steps of traffic simulated before step 0 (the queues and flows build up).
    pub warmup_steps: u32,
    /// Shortest wall-clock time of one step, milliseconds (0: as fast as the swarm goes). A step is 2 s of
    /// simulated flight; pacing it keeps a run in step with the real world (a bridge, a demonstration, a
    /// partition test).
    pub step_period_ms: u64,
}

impl WorldSection {
    /// The `[sim]` section's checks.
    pub fn validate(&self) -> Result<(), convcao_process::config::ConfigError> {
        if self.step_period_ms > 60_000 {
            return Err(convcao_process::config::field_error(
                "sim.step_period_ms",
                format!("{} is outside 0..=60000", self.step_period_ms),
            ));
        }
        if self.warmup_steps > 100_000 {
            return Err(convcao_process::config::field_error(
                "sim.warmup_steps",
                format!("{} is outside 0..=100000", self.warmup_steps),
            ));
        }
        Ok(())
    }
}

/// The world a run's simulator serves.
#[derive(Debug, Clone)]
pub struct WorldConfig {
    pub seed: u64,
    /// Operational area (0, 1, 2 for #1, #2, #3) where UAVs spawn when they do not ask for a pose.
    pub area: usize,
    /// Its geometry when the run's file gives one (`[area]`), instead of the city's area `area`.
    pub shape: Option<OperationalArea>,
    pub camera: CameraSpec,
    pub world: WorldSection,
}

/// Most UAVs in the world, spawned and pending together (a run has at most 256).
pub const MAX_UAVS: usize = 256;

/// Commands and spawns beyond this are out of the world, metres.
const WORLD_LIMIT_M: f64 = crate::city::HALF_EXTENT_M + 200.0;
/// A start pose is farther than this from every UAV (planar, metres), asked for or drawn.
const START_APART_M: f64 = 4.0;

pub struct Lockstep {
    config: WorldConfig,
    keys: Keys,
    pub world: World,
    membership: Membership,
    pending_spawns: BTreeMap<UavId, SpawnRequest>,
    pending_despawns: BTreeSet<UavId>,
    pub refusals: Refusals,
    /// UAVs spawned since the start.
    pub spawned: u64,
    /// Missed commands in a row after which a live UAV leaves the lockstep.
    pub silent_after: u32,
    /// Consecutive steps each UAV's command was missing.
    missed: BTreeMap<UavId, u32>,
    /// UAVs out of the lockstep for missing their commands.
    silent: BTreeSet<UavId>,
    /// Times a UAV went silent since the start.
    pub silenced: u64,
}

impl Lockstep {
    pub fn new(config: WorldConfig, keys: Keys) -> Self {
        let mut world = World::new(config.seed, config.camera);
        for _ in 0..config.world.warmup_steps {
            world.traffic.advance(crate::world::STEP_S);
        }
        world.traffic_moves = !config.world.frozen_traffic;
        Self {
            config,
            membership: Membership::new(keys.clone()),
            keys,
            world,
            pending_spawns: BTreeMap::new(),
            pending_despawns: BTreeSet::new(),
            refusals: Refusals::default(),
            spawned: 0,
            silent_after: 3,
            missed: BTreeMap::new(),
            silent: BTreeSet::new(),
            silenced: 0,
        }
    }

    fn decoded<M: Message>(&mut self, what: &str, key: &str, bytes: &[u8]) -> Option<(UavId, M)> {
        let Ok(uav) = self.keys.uav_of(key) else {
            self.refusals.refuse(what, key, "foreign_key");
            return None;
        };
        self.refusals.decode(what, key, bytes).map(|m| (uav, m))
    }

    /// A pose command; returns the UAV whose command for the current step it is.
    pub fn on_command(&mut self, key: &str, bytes: &[u8]) -> Option<UavId> {
        let (uav, cmd) = self.decoded::<PoseCommand>("command", key, bytes)?;
        self.command(uav, cmd, key)
    }

    /// A decoded command that came from UAV `uav`'s key (`key`, for the refusal's log line).
    pub fn command(&mut self, uav: UavId, cmd: PoseCommand, key: &str) -> Option<UavId> {
        let reason = if cmd.uav != uav {
            "uav_mismatch"
        } else if !self.world.uavs.contains_key(&uav) {
            "unknown_uav"
        } else if cmd.step != self.world.step {
            "wrong_step"
        } else if cmd.target.x.abs() > WORLD_LIMIT_M || cmd.target.y.abs() > WORLD_LIMIT_M {
            "out_of_world"
        } else {
            self.world.uavs.get_mut(&uav).expect("checked").target = cmd.target;
            self.missed.remove(&uav);
            if self.silent.remove(&uav) {
                info!(%uav, "commanded in time again: back in the lockstep from the next step");
            }
            return Some(uav);
        };
        self.refusals.refuse("command", key, reason);
        None
    }

    /// A spawn request, applied at the next boundary.
    pub fn on_spawn(&mut self, key: &str, bytes: &[u8]) {
        let Some((uav, req)) = self.decoded::<SpawnRequest>("spawn", key, bytes) else { return };
        self.spawn(uav, req, key);
    }

    /// A decoded spawn request that came from UAV `uav`'s key.
    pub fn spawn(&mut self, uav: UavId, req: SpawnRequest, key: &str) {
        if req.uav != uav {
            self.refusals.refuse("spawn", key, "uav_mismatch");
        } else if req.start.is_some_and(|p| p.x.abs() > WORLD_LIMIT_M || p.y.abs() > WORLD_LIMIT_M) {
            self.refusals.refuse("spawn", key, "out_of_world");
        } else if !self.world.uavs.contains_key(&uav)
            && !self.pending_spawns.contains_key(&uav)
            && self.world.uavs.len() + self.pending_spawns.len() >= MAX_UAVS
        {
            self.refusals.refuse("spawn", key, "spawn_limit");
        } else {
            self.pending_despawns.remove(&uav);
            self.pending_spawns.insert(uav, req);
        }
    }

    /// A despawn request, applied at the next boundary.
    pub fn on_despawn(&mut self, key: &str, bytes: &[u8]) {
        let Some((uav, req)) = self.decoded::<DespawnRequest>("despawn", key, bytes) else { return };
        if req.uav != uav {
            self.refusals.refuse("despawn", key, "uav_mismatch");
        } else {
            self.pending_spawns.remove(&uav);
            self.pending_despawns.insert(uav);
        }
    }

    /// A liveliness sample of an agent's token. An agent that comes or goes starts with a clean record.
    pub fn on_liveliness(&mut self, key: &str, up: bool) {
        self.membership.on_sample(key, up, &mut self.refusals);
        if let Ok((convcao_proto::keys::Role::Agent, id)) = self.keys.parse_alive(key) {
            self.missed.remove(&UavId(id));
            self.silent.remove(&UavId(id));
        }
    }

    /// The step advanced without these live UAVs' commands: each one that has now missed
    /// [`Lockstep::silent_after`] in a row leaves the lockstep.
    pub fn missed_commands(&mut self, missing: &BTreeSet<UavId>) {
        for &uav in missing {
            let n = self.missed.entry(uav).or_default();
            *n += 1;
            if *n >= self.silent_after && self.silent.insert(uav) {
                self.silenced += 1;
                warn!(%uav, missed = *n, "no command for several steps: out of the lockstep until it commands in time");
            }
        }
    }

    /// Whether the agent of `uav` is alive.
    pub fn is_alive(&self, uav: &UavId) -> bool {
        self.membership.contains(uav)
    }

    /// Joins and leaves take effect here, between steps.
    pub fn apply_boundary(&mut self) {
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
            let altitude = crate::world::altitude_of_slot(slot);
            let refused = if self.world.uavs.values().any(|u| u.altitude == altitude) {
                Some("slot_taken")
            } else {
                req.start.and_then(|p| self.refused_start(&p, altitude))
            };
            if let Some(reason) = refused {
                self.refusals.refuse("spawn", &self.keys.spawn(uav), reason);
                continue;
            }
            let pose = req.start.unwrap_or_else(|| self.spawn_pose(uav, slot));
            self.world.spawn(uav, slot, pose);
            self.spawned += 1;
            info!(%uav, slot, x = pose.x, y = pose.y, "spawned");
        }
    }

    /// Why a requested start pose breaks the rules the sim's own start poses keep ([`Lockstep::spawn_pose`]):
    /// inside the operational area, clear of the buildings at its altitude, more than [`START_APART_M`] from
    /// every UAV.
    fn refused_start(&self, p: &MonitorPose, altitude: f64) -> Option<&'static str> {
        let area = self.config.shape.as_ref().unwrap_or(&self.world.city.areas[self.config.area]);
        if !area.contains_with_margin(p.x, p.y, 0.0) {
            Some("start_outside_area")
        } else if self.world.city.height_at(p.x, p.y, 3.0) >= altitude - 2.0 {
            Some("start_in_building")
        } else if self.world.uavs.values().any(|u| u.pose.planar_distance(p) <= START_APART_M) {
            Some("start_too_close")
        } else {
            None
        }
    }

    /// A start pose drawn from the seed and the UAV id: inside the area, clear of buildings and other UAVs.
    fn spawn_pose(&self, uav: UavId, slot: u32) -> MonitorPose {
        let mut rng = ChaCha8Rng::seed_from_u64(self.config.seed ^ (0x5EED_u64 << 32) ^ uav.0 as u64);
        let area = self.config.shape.as_ref().unwrap_or(&self.world.city.areas[self.config.area]);
        let altitude = crate::world::altitude_of_slot(slot);
        for _ in 0..1000 {
            let p = sample_pose(&mut rng, area);
            let clear = self.world.city.height_at(p.x, p.y, 3.0) < altitude - 2.0;
            let apart = self.world.uavs.values().all(|u| u.pose.planar_distance(&p) > START_APART_M);
            if clear && apart {
                return p;
            }
        }
        sample_pose(&mut rng, area)
    }

    /// UAVs in the lockstep: in the world, their agents alive, and not silent.
    pub fn live(&self) -> Vec<UavId> {
        self.alive().into_iter().filter(|id| !self.silent.contains(id)).collect()
    }

    /// UAVs in the world whose agents are alive, silent ones included: they all get their frames.
    pub fn alive(&self) -> Vec<UavId> {
        self.world.uavs.keys().copied().filter(|id| self.membership.contains(id)).collect()
    }

    /// The state of UAV `uav` at the current step.
    pub fn state_of(&self, uav: UavId) -> Option<UavState> {
        let u = self.world.uavs.get(&uav)?;
        Some(UavState {
            uav,
            step: self.world.step,
            pose: u.pose,
            altitude: u.altitude,
            velocity: u.velocity,
            collided: u.collided,
        })
    }

    /// The sensor frame of UAV `uav` at the current step, rendered with the step's `objects`.
    pub fn frame_of(&self, uav: UavId, objects: &[crate::traffic::Object]) -> Option<SensorFrame> {
        let pose = self.world.uavs.get(&uav)?.pose;
        self.frame_at(uav, pose, objects)
    }

    /// The frame UAV `uav`'s camera would take at `pose` (its own altitude) at the current step, without
    /// moving it: what a centralised search looks at, and, at the UAV's own pose, its sensor frame.
    pub fn frame_at(&self, uav: UavId, pose: MonitorPose, objects: &[crate::traffic::Object]) -> Option<SensorFrame> {
        let altitude = self.world.uavs.get(&uav)?.altitude;
        Some(self.world.sensor_frame(uav, pose, altitude, objects))
    }

    /// Every object of interest at the current step, with the areas it lies in.
    pub fn truth(&self, objects: &[crate::traffic::Object]) -> GroundTruth {
        truth::in_areas(self.world.step, objects, &self.world.city.areas)
    }

    /// The cameras of the current step of the UAVs whose agents are alive: what their frames are taken with.
    pub fn cameras(&self) -> StepCameras {
        let cameras = self
            .alive()
            .into_iter()
            .filter_map(|uav| {
                let u = self.world.uavs.get(&uav)?;
                let camera = self.world.camera_at(u.pose, u.altitude);
                Some(UavCamera { uav, pose: camera.pose(), intrinsics: camera.k })
            })
            .collect();
        StepCameras { step: self.world.step, cameras }
    }

    /// The tick of the current step for the `live` UAVs.
    pub fn tick(&self, live: &[UavId]) -> Tick {
        let step = self.world.step;
        Tick { step, sim_time_s: step as f64 * crate::world::STEP_S, live: live.to_vec() }
    }

    /// Advances the world one step; returns the UAVs that collided.
    pub fn advance(&mut self) -> u64 {
        self.world.advance();
        self.world.uavs.values().filter(|u| u.collided).count() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::encode;
    use convcao_proto::keys::{Role, RunName};

    fn sim() -> (Lockstep, Keys) {
        let keys = Keys::new(&RunName::new("t").unwrap());
        let config = WorldConfig {
            seed: 1,
            area: 0,
            shape: None,
            camera: CameraSpec::default(),
            world: WorldSection::default(),
        };
        (Lockstep::new(config, keys.clone()), keys)
    }

    fn join(sim: &mut Lockstep, keys: &Keys, id: u32) {
        let uav = UavId(id);
        sim.on_liveliness(&keys.alive(Role::Agent, id), true);
        sim.on_spawn(&keys.spawn(uav), &encode(&SpawnRequest { uav, slot: None, start: None }));
    }

    fn command(sim: &mut Lockstep, keys: &Keys, id: u32) -> Option<UavId> {
        let uav = UavId(id);
        let target = sim.world.uavs[&uav].pose;
        sim.on_command(&keys.command(uav), &encode(&PoseCommand { uav, step: sim.world.step, target }))
    }

    #[test]
    fn spawns_stop_at_the_limit_and_a_known_uav_may_always_ask_again() {
        let (mut sim, keys) = sim();
        for id in 0..MAX_UAVS as u32 + 10 {
            join(&mut sim, &keys, id);
        }
        sim.apply_boundary();
        assert_eq!(sim.world.uavs.len(), MAX_UAVS);
        assert_eq!(sim.refusals.counts.get("spawn:spawn_limit"), Some(&10));
        join(&mut sim, &keys, 3); // an agent back after a restart
        assert_eq!(sim.refusals.counts.get("spawn:spawn_limit"), Some(&10));
    }

    #[test]
    fn a_spawn_on_top_of_another_uav_outside_the_area_or_in_its_slot_is_refused() {
        let (mut sim, keys) = sim();
        join(&mut sim, &keys, 0);
        sim.apply_boundary();
        let first = sim.world.uavs[&UavId(0)].pose;
        let ask = |sim: &mut Lockstep, id: u32, slot: Option<u32>, start: Option<MonitorPose>| {
            let uav = UavId(id);
            sim.on_liveliness(&keys.alive(Role::Agent, id), true);
            sim.on_spawn(&keys.spawn(uav), &encode(&SpawnRequest { uav, slot, start }));
            sim.apply_boundary();
            sim.world.uavs.contains_key(&uav)
        };
        let on_top = MonitorPose::new(first.x + 1.0, first.y, 0.0);
        assert!(!ask(&mut sim, 1, None, Some(on_top)), "1 m from UAV 0");
        assert!(!ask(&mut sim, 2, Some(0), None), "UAV 0's slot, so its altitude");
        assert!(!ask(&mut sim, 3, None, Some(MonitorPose::new(400.0, 400.0, 0.0))), "outside the area");
        for reason in ["start_too_close", "slot_taken", "start_outside_area"] {
            assert_eq!(sim.refusals.counts.get(&format!("spawn:{reason}")), Some(&1), "{reason}");
        }
        // The sim's own draw for the same UAVs: placed, apart from UAV 0.
        assert!(ask(&mut sim, 1, None, None));
        assert!(sim.world.uavs[&UavId(1)].pose.planar_distance(&first) > START_APART_M);
    }

    #[test]
    fn a_silent_uav_leaves_the_lockstep_keeps_its_frames_and_comes_back() {
        let (mut sim, keys) = sim();
        sim.silent_after = 2;
        join(&mut sim, &keys, 0);
        join(&mut sim, &keys, 1);
        sim.apply_boundary();
        let quiet = BTreeSet::from([UavId(1)]);
        for _ in 0..2 {
            assert_eq!(sim.live(), vec![UavId(0), UavId(1)], "still waited for");
            assert_eq!(command(&mut sim, &keys, 0), Some(UavId(0)));
            sim.missed_commands(&quiet);
            sim.advance();
        }
        assert_eq!(sim.live(), vec![UavId(0)], "out of the lockstep after two missed steps");
        assert_eq!(sim.alive(), vec![UavId(0), UavId(1)], "but it still gets its frames");
        assert_eq!(sim.silenced, 1);
        assert_eq!(command(&mut sim, &keys, 1), Some(UavId(1)));
        assert_eq!(sim.live(), vec![UavId(0), UavId(1)], "one command in time brings it back");
        // An agent that restarts starts with a clean record.
        sim.missed_commands(&quiet);
        sim.on_liveliness(&keys.alive(Role::Agent, 1), false);
        sim.on_liveliness(&keys.alive(Role::Agent, 1), true);
        sim.missed_commands(&quiet);
        assert_eq!(sim.live(), vec![UavId(0), UavId(1)]);
    }
}
