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
    /// `obstacles` by map cell: the physics asks 20 times per simulated second per UAV whether it is blocked.
    obstacle_index: SolidIndex,
}

impl World {
    pub fn new(seed: u64, camera: CameraSpec) -> Self {
        let city = City::generate(seed);
        let traffic = Traffic::generate(&city, seed);
        let index = SolidIndex::new(&city.solids, 32.0);
        let obstacles: Vec<Solid> = city.solids.iter().filter(|s| s.top() > 12.0).copied().collect();
        let obstacle_index = SolidIndex::new(&obstacles, 16.0);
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
            obstacle_index,
        }
    }

    pub fn spawn(&mut self, id: UavId, slot: u32, pose: MonitorPose) {
        self.uavs.insert(id, Uav::new(pose, altitude_of_slot(slot)));
    }

    pub fn despawn(&mut self, id: UavId) -> bool {
        self.uavs.remove(&id).is_some()
    }

    /// A UAV at (x, y) and `altitude` would touch a building, or one of the UAVs `others`.
    fn blocked(&self, others: &[UavId], x: f64, y: f64, altitude: f64) -> bool {
        let r = self.limits.radius_m;
        // A point within r of a footprint lies within r·√2 (< 2r) of it along each axis, and the index files each
        // solid under every cell its bounding box meets: the cells of [x ± 2r, y ± 2r] hold every candidate.
        let building = self.obstacle_index.near([x - 2.0 * r, y - 2.0 * r], [x + 2.0 * r, y + 2.0 * r]).any(|i| {
            let s = &self.obstacles[i as usize];
            s.top() > altitude - r && s.footprint_contains(x, y, r)
        });
        building
            || others.iter().any(|id| {
                let u = &self.uavs[id];
                (u.pose.x - x).hypot(u.pose.y - y) < 2.0 * r
            })
    }

    /// The UAVs other than `uav` close enough in altitude to touch it (altitudes are fixed in flight): the
    /// others' checks would all fail on altitude, and with 64 UAVs checking each other at every substep they
    /// were about 0.4 ms of the step's serial tail.
    fn within_reach(&self, uav: UavId) -> Vec<UavId> {
        let (r, altitude) = (self.limits.radius_m, self.uavs[&uav].altitude);
        self.uavs
            .iter()
            .filter(|(id, u)| **id != uav && (u.altitude - altitude).abs() < 2.0 * r)
            .map(|(id, _)| *id)
            .collect()
    }

    /// Advances physics and traffic by one step.
    pub fn advance(&mut self) {
        for u in self.uavs.values_mut() {
            u.collided = false;
        }
        let ids: Vec<UavId> = self.uavs.keys().copied().collect();
        let reach: Vec<Vec<UavId>> = ids.iter().map(|id| self.within_reach(*id)).collect();
        let substeps = (STEP_S / PHYSICS_DT_S).round() as usize;
        for _ in 0..substeps {
            for (id, others) in ids.iter().zip(&reach) {
                let mut uav = self.uavs[id];
                let altitude = uav.altitude;
                uav.advance(PHYSICS_DT_S, &self.limits, |x, y| self.blocked(others, x, y, altitude));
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
    /// The camera UAV `uav` takes its frame with at `pose`, `altitude`.
    pub fn camera_at(&self, pose: MonitorPose, altitude: f64) -> Camera {
        Camera::new(self.camera, Point3::new(pose.x, pose.y, altitude), pose.yaw)
    }

    pub fn sensor_frame(
        &self,
        uav: UavId,
        pose: MonitorPose,
        altitude: f64,
        objects: &[Object],
    ) -> convcao_proto::messages::SensorFrame {
        let camera = self.camera_at(pose, altitude);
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
    fn uavs_on_neighbouring_slots_collide_and_those_far_apart_in_altitude_pass() {
        // Two UAVs flying head-on along the same line, with the buildings taken away.
        let meet = |slot_b: u32| {
            let mut world = World::new(3, CameraSpec::default());
            world.obstacles.clear();
            world.obstacle_index = SolidIndex::new(&[], 16.0);
            world.spawn(UavId(0), 0, MonitorPose::new(-3.0, 0.0, 0.0));
            world.spawn(UavId(1), slot_b, MonitorPose::new(3.0, 0.0, 0.0));
            world.uavs.get_mut(&UavId(0)).unwrap().target = MonitorPose::new(3.0, 0.0, 0.0);
            world.uavs.get_mut(&UavId(1)).unwrap().target = MonitorPose::new(-3.0, 0.0, 0.0);
            world.advance();
            world.advance();
            (world.uavs[&UavId(0)], world.uavs[&UavId(1)])
        };
        let (a, b) = meet(1); // 0.5 m above: within two radii
        assert!(a.collided || b.collided, "{a:?} {b:?}");
        assert!(a.pose.x < b.pose.x, "they did not pass through each other");
        let (a, b) = meet(4); // 2 m above
        assert!(!a.collided && !b.collided && a.pose.x > b.pose.x, "they passed: {a:?} {b:?}");
    }

    #[test]
    fn the_obstacle_index_answers_as_a_scan_of_every_obstacle() {
        let world = World::new(2, CameraSpec::default());
        let r = world.limits.radius_m;
        let scan = |x: f64, y: f64, altitude: f64| {
            world.obstacles.iter().any(|s| s.top() > altitude - r && s.footprint_contains(x, y, r))
        };
        let (mut blocked, mut free) = (0, 0);
        // Points around and inside every tenth obstacle's footprint, at two altitudes, and a coarse grid.
        let near = world.obstacles.iter().step_by(10).flat_map(|s| {
            let (hx, hy) = (s.half[0] + 2.0 * r, s.half[1] + 2.0 * r);
            (0..24).map(move |i| {
                let t = i as f64 * 0.2618;
                (s.center.x + hx * 1.1 * t.cos(), s.center.y + hy * 1.1 * t.sin())
            })
        });
        let grid = (-60..=60).flat_map(|i| (-60..=60).map(move |j| (i as f64 * 5.3, j as f64 * 5.3)));
        for (x, y) in near.chain(grid) {
            for altitude in [14.0, 30.0] {
                let expected = scan(x, y, altitude);
                assert_eq!(world.blocked(&[], x, y, altitude), expected, "({x}, {y}) at {altitude} m");
                if expected { blocked += 1 } else { free += 1 }
            }
        }
        assert!(blocked > 100 && free > 100, "both answers were checked: {blocked} blocked, {free} free");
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
