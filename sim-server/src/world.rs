//! The whole simulated world: the static city, its traffic, the UAVs and the clock.

use crate::camera::{Camera, CameraSpec};
use crate::city::City;
use crate::dynamics::{AirframeLimits, Uav};
use crate::render::{self, Frame, SolidIndex, View};
use crate::solid::Solid;
use crate::traffic::{Object, Traffic};
use convcao_proto::{MonitorPose, Point3, UavId};
use std::collections::BTreeMap;

/// Simulated seconds per step: long enough to fly 3.5 m from rest to rest.
pub const STEP_S: f64 = 2.0;
const PHYSICS_DT_S: f64 = 0.05;
/// Flight altitude of slot k: 14 m + 0.5 m · k.
pub fn altitude_of_slot(slot: u32) -> f64 {
    14.0 + 0.5 * slot as f64
}

/// The simulated world.
pub struct World {
    pub city: City,
    pub traffic: Traffic,
    pub camera: CameraSpec,
    pub limits: AirframeLimits,
    pub uavs: BTreeMap<UavId, Uav>,
    pub step: u64,
    /// False freezes the traffic where it stands (a static scene, for experiments).
    pub traffic_moves: bool,
    index: SolidIndex,
    /// Solids taller than the lowest flight altitude minus clearance: what a UAV can hit.
    obstacles: Vec<Solid>,
}

impl World {
    pub fn new(seed: u64, camera: CameraSpec) -> Self {
        let city = City::generate(seed);
        let traffic = Traffic::generate(&city, seed);
        let index = SolidIndex::new(&city.solids, 32.0);
        let obstacles = city.solids.iter().filter(|s| s.top() > 12.0).copied().collect();
        Self {
            city,
            traffic,
            camera,
            limits: AirframeLimits::default(),
            uavs: BTreeMap::new(),
            step: 0,
            traffic_moves: true,
            index,
            obstacles,
        }
    }

    pub fn spawn(&mut self, id: UavId, slot: u32, pose: MonitorPose) {
        self.uavs.insert(id, Uav::new(pose, altitude_of_slot(slot)));
    }

    pub fn despawn(&mut self, id: UavId) -> bool {
        self.uavs.remove(&id).is_some()
    }

    /// A UAV at (x, y) and `altitude` would touch a building, or another UAV (`except` itself).
    fn blocked(&self, except: UavId, x: f64, y: f64, altitude: f64) -> bool {
        let r = self.limits.radius_m;
        let building = self.obstacles.iter().any(|s| s.top() > altitude - r && s.footprint_contains(x, y, r));
        let uav = self.uavs.iter().any(|(id, u)| {
            *id != except && (u.altitude - altitude).abs() < 2.0 * r && (u.pose.x - x).hypot(u.pose.y - y) < 2.0 * r
        });
        building || uav
    }

    /// Advances physics and traffic by one step.
    pub fn advance(&mut self) {
        for u in self.uavs.values_mut() {
            u.collided = false;
        }
        let ids: Vec<UavId> = self.uavs.keys().copied().collect();
        let substeps = (STEP_S / PHYSICS_DT_S).round() as usize;
        for _ in 0..substeps {
            for id in &ids {
                let mut uav = self.uavs[id];
                let altitude = uav.altitude;
                uav.advance(PHYSICS_DT_S, &self.limits, |x, y| self.blocked(*id, x, y, altitude));
                self.uavs.insert(*id, uav);
            }
        }
        if self.traffic_moves {
            self.traffic.advance(STEP_S);
        }
        self.step += 1;
    }

    pub fn camera_of(&self, uav: &Uav) -> Camera {
        Camera::new(self.camera, Point3::new(uav.pose.x, uav.pose.y, uav.altitude), uav.pose.yaw)
    }

    /// The sensor frame a UAV's camera takes from `pose` at `altitude` at the current step, with the step's
    /// `objects`. It depends on nothing else (no UAV is drawn), which is what lets a viewer render it again.
    pub fn sensor_frame(
        &self,
        uav: UavId,
        pose: MonitorPose,
        altitude: f64,
        objects: &[Object],
    ) -> convcao_proto::messages::SensorFrame {
        let camera = Camera::new(self.camera, Point3::new(pose.x, pose.y, altitude), pose.yaw);
        let frame = self.render(&camera, objects);
        convcao_proto::messages::SensorFrame {
            uav,
            step: self.step,
            camera: camera.pose(),
            intrinsics: camera.k,
            rgb: frame.rgb,
            depth: frame.depth,
        }
    }

    /// Renders what a camera sees, with the objects of interest given.
    pub fn render(&self, camera: &Camera, objects: &[Object]) -> Frame {
        let dynamic: Vec<Solid> = objects.iter().flat_map(|o| o.solids.iter().copied()).collect();
        let view = View { city: &self.city, statics: &self.city.solids, index: &self.index, dynamic: &dynamic };
        render::render(camera, &view)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_uav_commanded_into_a_building_stops_and_reports_it() {
        let mut world = World::new(3, CameraSpec::default());
        let tower = *world.city.solids.iter().find(|s| s.top() > 25.0).expect("a tall building");
        let start = MonitorPose::new(tower.center.x - tower.half[0] - 6.0, tower.center.y, 0.0);
        world.spawn(UavId(1), 0, start);
        for _ in 0..4 {
            let u = world.uavs.get_mut(&UavId(1)).unwrap();
            u.target = MonitorPose::new(tower.center.x, tower.center.y, 0.0);
            world.advance();
        }
        let u = world.uavs[&UavId(1)];
        assert!(u.collided, "{u:?}");
        assert!(!tower.footprint_contains(u.pose.x, u.pose.y, 0.0));
        assert!(u.pose.x > start.x + 2.0, "it flew until it touched");
    }

    #[test]
    fn frozen_traffic_stands_still_while_uavs_fly() {
        let mut world = World::new(5, CameraSpec::default());
        world.traffic_moves = false;
        world.spawn(UavId(0), 0, MonitorPose::new(0.0, 0.0, 0.0));
        world.uavs.get_mut(&UavId(0)).unwrap().target = MonitorPose::new(3.0, 0.0, 0.0);
        let before = world.traffic.objects();
        world.advance();
        assert_eq!(world.traffic.objects(), before);
        assert!(world.uavs[&UavId(0)].pose.x > 2.0, "physics still runs");
        world.traffic_moves = true;
        world.advance();
        assert_ne!(world.traffic.objects(), before, "and moving traffic does move");
    }

    #[test]
    fn same_seed_same_frames_and_traffic() {
        let frames = || {
            let mut w = World::new(9, CameraSpec::default());
            w.spawn(UavId(0), 0, MonitorPose::new(-20.0, -30.0, 0.9));
            let mut out = Vec::new();
            for _ in 0..3 {
                w.advance();
                let objects = w.traffic.objects();
                let cam = w.camera_of(&w.uavs[&UavId(0)]);
                out.push(w.render(&cam, &objects));
            }
            out
        };
        assert_eq!(frames(), frames());
    }
}
