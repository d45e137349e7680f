//! The viewer's own copy of the simulated world. The traffic is a seeded function of the step that no UAV
//! influences, and a frame is a pure function of the world at step k and the camera's pose, so a world of the
//! run's seed without UAVs, stepped to k, renders the very frame UAV i's agent detected on, from the pose and
//! altitude its report gives — and has the ground truth the run never publishes. The swarm sends the viewer no
//! frame at all: a viewer costs the run two small subscriptions.

use crate::scene;
use anyhow::Context;
use convcao_agent::detect::{Detector, OnnxDetector};
use convcao_proto::messages::SensorFrame;
use convcao_proto::{MonitorPose, UavId};
use convcao_run_file::SwarmFile;
use convcao_sim_server::traffic::Object;
use convcao_sim_server::world::{STEP_S, World};
use tracing::warn;

pub struct SimWorld {
    world: World,
}

impl SimWorld {
    pub fn new(file: &SwarmFile) -> Self {
        let mut world = World::new(file.run.seed, file.camera);
        for _ in 0..file.sim.warmup_steps {
            world.traffic.advance(STEP_S);
        }
        world.traffic_moves = !file.sim.frozen_traffic;
        Self { world }
    }

    /// Steps forward to `step`; false for a step already passed (a restarted sim-server counts from 0 again).
    pub fn seek(&mut self, step: u64) -> bool {
        if step < self.world.step {
            return false;
        }
        while self.world.step < step {
            self.world.advance();
        }
        true
    }

    /// The objects of interest at the current step.
    pub fn objects(&self) -> Vec<Object> {
        self.world.traffic.objects()
    }

    /// The frame UAV `uav` took at the current step from `pose` at `altitude`, with `objects` (the step's).
    pub fn frame(&self, uav: UavId, pose: MonitorPose, altitude: f64, objects: &[Object]) -> SensorFrame {
        self.world.sensor_frame(uav, pose, altitude, objects)
    }
}

/// What the viewer draws from its copy of the world, for `live` and `replay` alike.
#[derive(clap::Args, Debug, Clone)]
pub struct ViewArgs {
    /// Also log the simulator's ground truth (`truth/objects`), from a world of the run's seed
    #[arg(long)]
    pub truth: bool,
    /// Show each UAV's view (RGB, depth, the detector's boxes) every this many steps and at the last; 0 for none
    #[arg(long, default_value_t = 20)]
    pub frames_every: u64,
}

/// The views the viewer renders itself, every few steps, and the ground truth, from its copy of the world.
pub struct Views {
    world: Option<SimWorld>,
    detector: Option<OnnxDetector>,
    every: u64,
    truth: bool,
}

impl Views {
    pub fn new(file: &SwarmFile, args: &ViewArgs) -> anyhow::Result<Self> {
        let (every, truth) = (args.frames_every, args.truth);
        let world = (every > 0 || truth).then(|| SimWorld::new(file));
        let detector =
            if every > 0 { Some(OnnxDetector::load(&file.detector).context("the views' detector")?) } else { None };
        Ok(Self { world, detector, every, truth })
    }

    /// At `step`: the truth (when asked), and every UAV's view from its pose and altitude (on the steps shown,
    /// and on any step when `always`).
    pub fn log(
        &mut self,
        rec: &rerun::RecordingStream,
        step: u64,
        always: bool,
        uavs: impl Iterator<Item = (UavId, MonitorPose, f64)>,
    ) -> anyhow::Result<()> {
        let Some(world) = self.world.as_mut() else { return Ok(()) };
        if !world.seek(step) {
            return Ok(());
        }
        let shown = self.every > 0 && (always || step.is_multiple_of(self.every));
        if !shown && !self.truth {
            return Ok(());
        }
        let objects = world.objects();
        if self.truth {
            scene::log_truth(rec, &objects)?;
        }
        let (true, Some(detector)) = (shown, self.detector.as_mut()) else { return Ok(()) };
        for (uav, pose, altitude) in uavs {
            let frame = world.frame(uav, pose, altitude, &objects);
            let boxes =
                detector.detect(&frame.rgb, frame.intrinsics.width, frame.intrinsics.height).unwrap_or_else(|e| {
                    warn!(%uav, "the view's detection failed: {e}");
                    Vec::new()
                });
            scene::log_frame(rec, &frame, &boxes)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_proto::keys::{Keys, Role, RunName};
    use convcao_proto::messages::{PoseCommand, SpawnRequest};
    use convcao_proto::{MonitorPose, encode};
    use convcao_sim_server::lockstep::{Lockstep, WorldConfig};

    #[test]
    fn the_viewers_world_renders_the_frames_the_sim_server_sent() {
        let file = SwarmFile::default();
        let keys = Keys::new(&RunName::new("view").unwrap());
        let config = WorldConfig { seed: file.run.seed, area: 0, shape: None, camera: file.camera, world: file.sim };
        let mut sim = Lockstep::new(config, keys.clone());
        for id in 0..2u32 {
            let uav = UavId(id);
            sim.on_liveliness(&keys.alive(Role::Agent, id), true);
            sim.on_spawn(&keys.spawn(uav), &encode(&SpawnRequest { uav, slot: None, start: None }));
        }
        sim.apply_boundary();
        let mut viewer = SimWorld::new(&file);
        for step in 0..6u64 {
            let objects = sim.world.traffic.objects();
            assert!(viewer.seek(step));
            let seen = viewer.objects();
            for (&uav, u) in &sim.world.uavs {
                let sent = sim.frame_of(uav, &objects).unwrap();
                let drawn = viewer.frame(uav, u.pose, u.altitude, &seen);
                assert_eq!(drawn, sent, "UAV {uav}'s frame at step {step}");
            }
            // Every UAV moves a little, as the agents would command.
            for (&uav, u) in &sim.world.uavs.clone() {
                let target = MonitorPose::new(u.pose.x + 1.5, u.pose.y - 1.0, u.pose.yaw + 0.1);
                sim.on_command(&keys.command(uav), &encode(&PoseCommand { uav, step, target }));
            }
            sim.advance();
            sim.apply_boundary();
        }
        assert!(!viewer.seek(2), "a step already passed");
    }
}
