//! Traffic: vehicles driving the lanes, queuing at traffic lights and yielding at the roundabout;
//! pedestrians walking the sidewalks and over the zebra crossings; vehicles parked in lots, driveways and
//! kerbside bays, and people standing at bus stops, shop fronts and in courtyards.
//! Seeded and deterministic.
//!
//! Every road carries two lanes each way (right-hand traffic). Each lane has its own seeded demand, so some
//! streets are busy and some are quiet; lights at every crossroads alternate north–south and east–west with
//! seeded offsets, so queues build and dissolve over time. The lanes through the centre go round the
//! roundabout counter-clockwise instead of across its island; entering traffic yields to traffic on the ring,
//! which keeps its distance whatever lane it came from. A vehicle leaving the city re-enters at the far end of
//! its lane, so the density stays what the seed made it.

use crate::city::{BLOCK_PITCH_M, City, HALF_EXTENT_M, LANE_WIDTH_M, ROAD_HALF_WIDTH_M, ROADS_PER_SIDE, SIDEWALK_M};
use crate::objects::{VehicleKind, pedestrian_solids, random_paint, vehicle_solids};
use crate::solid::Solid;
use convcao_proto::ClassId;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};

/// Length of one light phase, seconds.
const PHASE_S: f64 = 24.0;
/// Lanes run over s ∈ [−LANE_END, LANE_END].
const LANE_END: f64 = HALF_EXTENT_M + 10.0;
/// Radius of the roundabout's carriageway centre for the inner and outer lane.
const RING_RADII: [f64; 2] = [13.0, 16.5];

/// One lane: along a road of the grid, in one direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lane {
    /// True for roads running north–south (x = const).
    pub north_south: bool,
    /// The road's centreline coordinate.
    pub road: f64,
    /// +1 or −1: the direction of travel along the road axis.
    pub dir: f64,
    /// 0: inner lane (next to the centre line), 1: outer lane.
    pub index: usize,
}

impl Lane {
    /// Lateral offset from the road centreline, right-hand traffic.
    fn offset(&self) -> f64 {
        let magnitude = LANE_WIDTH_M * (self.index as f64 + 0.5);
        if self.north_south { self.dir * magnitude } else { -self.dir * magnitude }
    }

    /// Heading of travel.
    fn heading(&self) -> f64 {
        match (self.north_south, self.dir > 0.0) {
            (true, true) => FRAC_PI_2,
            (true, false) => -FRAC_PI_2,
            (false, true) => 0.0,
            (false, false) => PI,
        }
    }

    /// World pose (x, y, yaw) at road coordinate `s` (x for east–west roads, y for north–south ones).
    pub fn pose(&self, s: f64) -> (f64, f64, f64) {
        let heading = self.heading();
        let progress = s * self.dir;
        let ring = RING_RADII[self.index] + 1.5;
        if self.road == 0.0 && progress.abs() < ring {
            // Half a turn counter-clockwise round the island: in from the side opposite the heading, out at it.
            let angle = heading + PI + PI * (progress + ring) / (2.0 * ring);
            let r = RING_RADII[self.index];
            return (r * angle.cos(), r * angle.sin(), angle + FRAC_PI_2);
        }
        if self.north_south { (self.road + self.offset(), s, heading) } else { (s, self.road + self.offset(), heading) }
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Vehicle {
    lane: usize,
    /// Travel coordinate: increases in the direction of travel (the lane's s = dir · progress).
    progress: f64,
    speed: f64,
    desired: f64,
    kind: VehicleKind,
    paint: [u8; 3],
    object: u32,
}

#[derive(Debug, Clone, PartialEq)]
struct Pedestrian {
    /// Which sidewalk line: road index and side.
    north_south: bool,
    line: f64,
    s: f64,
    speed: f64,
    shirt: [u8; 3],
    object: u32,
}

/// An object of interest as the simulator knows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    pub id: u32,
    pub class: ClassId,
    pub solids: Vec<Solid>,
}

/// All traffic of the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Traffic {
    pub lanes: Vec<Lane>,
    vehicles: Vec<Vehicle>,
    pedestrians: Vec<Pedestrian>,
    /// Objects that never move: parked vehicles and people standing still.
    parked: Vec<Object>,
    light_offsets: Vec<f64>,
    rng: ChaCha8Rng,
    pub time_s: f64,
}

fn light_index(a: f64, b: f64) -> usize {
    let k = |v: f64| ((v / BLOCK_PITCH_M).round() as i32 + ROADS_PER_SIDE) as usize;
    k(a) * (2 * ROADS_PER_SIDE as usize + 1) + k(b)
}

impl Traffic {
    pub fn generate(city: &City, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7AFF1C);
        let mut next_id = 1u32;
        let mut take_id = || {
            let id = next_id;
            next_id += 1;
            id
        };
        let mut lanes = Vec::new();
        for k in -ROADS_PER_SIDE..=ROADS_PER_SIDE {
            for north_south in [true, false] {
                for dir in [1.0, -1.0] {
                    for index in 0..2 {
                        lanes.push(Lane { north_south, road: k as f64 * BLOCK_PITCH_M, dir, index });
                    }
                }
            }
        }
        let mut vehicles = Vec::new();
        for (li, _) in lanes.iter().enumerate() {
            // Demand per lane: most streets moderate, some busy, some nearly empty.
            let demand: f64 = match rng.random::<f64>() {
                r if r < 0.2 => 0.004,
                r if r < 0.75 => 0.012,
                _ => 0.03,
            };
            let count = (demand * 2.0 * LANE_END) as usize;
            let mut spots: Vec<f64> = (0..count).map(|_| rng.random_range(-LANE_END..LANE_END)).collect();
            spots.sort_by(f64::total_cmp);
            spots.dedup_by(|a, b| (*a - *b).abs() < 14.0);
            for progress in spots {
                let kind = VehicleKind::random(&mut rng, 0.12);
                let desired = rng.random_range(7.0..12.5);
                vehicles.push(Vehicle {
                    lane: li,
                    progress,
                    speed: desired,
                    desired,
                    kind,
                    paint: random_paint(&mut rng),
                    object: take_id(),
                });
            }
        }
        let mut pedestrians = Vec::new();
        let side = ROAD_HALF_WIDTH_M + SIDEWALK_M / 2.0;
        for k in -ROADS_PER_SIDE..=ROADS_PER_SIDE {
            for north_south in [true, false] {
                for sign in [1.0, -1.0] {
                    let line = k as f64 * BLOCK_PITCH_M + sign * side;
                    let crowd = if k.abs() <= 1 { 0.05 } else { 0.015 };
                    for _ in 0..(crowd * 2.0 * LANE_END) as usize {
                        let s = rng.random_range(-LANE_END..LANE_END);
                        let speed = if rng.random::<f64>() < 0.25 { 0.0 } else { rng.random_range(-1.6..1.6) };
                        let shirt = [rng.random_range(20..250), rng.random_range(20..250), rng.random_range(20..250)];
                        pedestrians.push(Pedestrian { north_south, line, s, speed, shirt, object: take_id() });
                    }
                }
            }
        }
        let mut parked = Vec::new();
        for spot in &city.parking_spots {
            if rng.random::<f64>() < 0.7 {
                let kind = if rng.random::<f64>() < 0.1 { VehicleKind::Van } else { VehicleKind::Car };
                let id = take_id();
                let solids = vehicle_solids(kind, spot.x, spot.y, spot.yaw, random_paint(&mut rng), id);
                parked.push(Object { id, class: kind.class(), solids });
            }
        }
        let light_offsets =
            (0..(2 * ROADS_PER_SIDE as usize + 1).pow(2)).map(|_| rng.random_range(0.0..2.0 * PHASE_S)).collect();
        // People standing still: at bus stops, shop fronts and in courtyards.
        for spot in &city.standing_spots {
            let id = take_id();
            let shirt = [rng.random_range(20..250), rng.random_range(20..250), rng.random_range(20..250)];
            let solids = pedestrian_solids(spot.x, spot.y, spot.yaw, shirt, id);
            parked.push(Object { id, class: ClassId::PERSON, solids });
        }
        Self { lanes, vehicles, pedestrians, parked, light_offsets, rng, time_s: 0.0 }
    }

    /// True when the light at the crossroads (a, b) shows green to traffic moving north–south.
    fn green_north_south(&self, a: f64, b: f64, t: f64) -> bool {
        ((t + self.light_offsets[light_index(a, b)]) / PHASE_S).floor() as i64 % 2 == 0
    }

    /// Advances the traffic by `dt` seconds (sub-stepped at 0.25 s).
    pub fn advance(&mut self, dt: f64) {
        let steps = (dt / 0.25).ceil().max(1.0) as usize;
        let h = dt / steps as f64;
        for _ in 0..steps {
            self.advance_once(h);
        }
    }

    fn advance_once(&mut self, h: f64) {
        let t = self.time_s;
        // Leaders per lane: sort by lane then progress.
        let mut order: Vec<usize> = (0..self.vehicles.len()).collect();
        order.sort_by(|&a, &b| {
            let (va, vb) = (&self.vehicles[a], &self.vehicles[b]);
            va.lane.cmp(&vb.lane).then(va.progress.total_cmp(&vb.progress))
        });
        // Where the vehicles on the roundabout are: (ring index, angle, lane), for yielding and spacing across lanes.
        let ring: Vec<(usize, f64, usize)> = self
            .vehicles
            .iter()
            .filter_map(|v| {
                let lane = self.lanes[v.lane];
                let reach = RING_RADII[lane.index] + 1.5;
                (lane.road == 0.0 && v.progress.abs() < reach).then(|| {
                    let (x, y, _) = lane.pose(v.progress * lane.dir);
                    (lane.index, y.atan2(x), v.lane)
                })
            })
            .collect();
        let mut new_speed = vec![0.0; self.vehicles.len()];
        for (pos, &i) in order.iter().enumerate() {
            let v = &self.vehicles[i];
            let lane = self.lanes[v.lane];
            let mut limit = v.desired;
            // Gap to the leader in the same lane (the last one follows nobody: the lane wraps).
            if let Some(&j) = order.get(pos + 1).filter(|&&j| self.vehicles[j].lane == v.lane) {
                let leader = &self.vehicles[j];
                let gap = leader.progress - v.progress - (leader.kind.size()[0] + v.kind.size()[0]) / 2.0 - 2.0;
                limit = limit.min((gap / 1.2).max(0.0));
            }
            // Red light ahead: stop before the intersection box.
            let ahead = v.progress + v.kind.size()[0] / 2.0;
            let next_cross = ((ahead + ROAD_HALF_WIDTH_M + 1.0) / BLOCK_PITCH_M).ceil() * BLOCK_PITCH_M;
            let to_stop = next_cross - ROAD_HALF_WIDTH_M - 1.0 - ahead;
            let at = next_cross * lane.dir;
            let centre = lane.road == 0.0 && at == 0.0;
            let (a, b) = if lane.north_south { (lane.road, at) } else { (at, lane.road) };
            let in_city = at.abs() <= HALF_EXTENT_M;
            if in_city && !centre && lane.north_south != self.green_north_south(a, b, t) && to_stop < 25.0 {
                limit = limit.min((to_stop / 1.5).max(0.0));
            }
            // Slow through the roundabout; on it, keep the distance to whoever is ahead on the ring (from any
            // lane); before it, yield to traffic already circulating towards the entry.
            if lane.road == 0.0 && v.progress.abs() < 30.0 {
                limit = limit.min(5.5);
                let r = RING_RADII[lane.index];
                let reach = r + 1.5;
                let ccw = |from: f64, to: f64| (to - from).rem_euclid(2.0 * PI);
                let others = ring.iter().filter(|(k, _, l)| *k == lane.index && *l != v.lane);
                if v.progress.abs() < reach {
                    let (x, y, _) = lane.pose(v.progress * lane.dir);
                    let me = y.atan2(x);
                    if let Some(ahead) = others.map(|(_, a, _)| ccw(me, *a)).filter(|d| *d > 1e-9).reduce(f64::min) {
                        let gap = r * ahead - v.kind.size()[0] - 1.5;
                        limit = limit.min((gap / 1.2).max(0.0));
                    }
                } else if v.progress < -reach && v.progress > -reach - 20.0 {
                    let entry = lane.heading() + PI;
                    let busy = others.clone().any(|(_, a, _)| ccw(*a, entry) < 1.0 || ccw(entry, *a) < 0.45);
                    if busy {
                        let to_entry = -reach - v.progress - v.kind.size()[0] / 2.0;
                        limit = limit.min((to_entry / 1.5).max(0.0));
                    }
                }
            }
            // Bounded acceleration and braking.
            new_speed[i] =
                if limit > v.speed { (v.speed + 2.5 * h).min(limit) } else { (v.speed - 7.0 * h).max(limit).max(0.0) };
        }
        for (v, speed) in self.vehicles.iter_mut().zip(new_speed) {
            v.speed = speed;
            v.progress += speed * h;
            if v.progress > LANE_END {
                v.progress -= 2.0 * LANE_END;
            }
        }
        for p in &mut self.pedestrians {
            p.s += p.speed * h;
            if p.s.abs() > LANE_END {
                p.speed = -p.speed;
                p.s = p.s.clamp(-LANE_END, LANE_END);
            }
            // Now and then someone stops, turns or starts walking.
            let r: f64 = self.rng.random();
            if r < 0.002 * h {
                p.speed = -p.speed;
            } else if r < 0.004 * h {
                p.speed = if p.speed == 0.0 { self.rng.random_range(-1.6..1.6) } else { 0.0 };
            }
        }
        self.time_s += h;
    }

    /// Every object of interest now.
    /// How many objects never move (parked vehicles, people standing still); they come first in
    /// [`Traffic::objects`].
    pub fn static_count(&self) -> usize {
        self.parked.len()
    }

    pub fn objects(&self) -> Vec<Object> {
        let mut out = self.parked.clone();
        for v in &self.vehicles {
            let lane = self.lanes[v.lane];
            let (x, y, yaw) = lane.pose(v.progress * lane.dir);
            out.push(Object {
                id: v.object,
                class: v.kind.class(),
                solids: vehicle_solids(v.kind, x, y, yaw, v.paint, v.object),
            });
        }
        for p in &self.pedestrians {
            let (x, y) = if p.north_south { (p.line, p.s) } else { (p.s, p.line) };
            let yaw = if p.north_south { FRAC_PI_2 } else { 0.0 } + if p.speed < 0.0 { PI } else { 0.0 };
            out.push(Object {
                id: p.object,
                class: ClassId::PERSON,
                solids: pedestrian_solids(x, y, yaw, p.shirt, p.object),
            });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn traffic_is_deterministic_and_moves() {
        let city = City::generate(5);
        let (mut a, mut b) = (Traffic::generate(&city, 5), Traffic::generate(&city, 5));
        let start = a.objects();
        for _ in 0..10 {
            a.advance(2.0);
            b.advance(2.0);
        }
        assert_eq!(a, b);
        let now = a.objects();
        let moved =
            start.iter().zip(&now).filter(|(s, n)| s.solids[0].center.distance(&n.solids[0].center) > 1.0).count();
        assert!(moved > start.len() / 4, "{moved} of {} objects moved", start.len());
        let classes = |c| now.iter().filter(|o| o.class == c).count();
        assert!(classes(ClassId::CAR) > 200 && classes(ClassId::TRUCK) > 10 && classes(ClassId::PERSON) > 200);
    }

    /// Vehicles on the roundabout come from four directions onto the same ring: they must yield on entry and
    /// keep their distance on it, so no two of them ever overlap there.
    #[test]
    fn vehicles_yield_on_the_roundabout() {
        let city = City::generate(4);
        let mut t = Traffic::generate(&city, 4);
        let mut closest = f64::INFINITY;
        let mut seen = 0;
        let mut through = 0;
        for _ in 0..150 {
            let before: Vec<f64> = t.vehicles.iter().map(|v| v.progress).collect();
            t.advance(2.0);
            through += t
                .vehicles
                .iter()
                .zip(&before)
                .filter(|(v, b)| t.lanes[v.lane].road == 0.0 && **b < 0.0 && v.progress >= 0.0)
                .count();
            let on_ring: Vec<(usize, f64, f64)> = t
                .vehicles
                .iter()
                .filter_map(|v| {
                    let lane = t.lanes[v.lane];
                    let (x, y, _) = lane.pose(v.progress * lane.dir);
                    (lane.road == 0.0 && x.hypot(y) < RING_RADII[1] + 1.0).then_some((lane.index, x, y))
                })
                .collect();
            seen += on_ring.len();
            for (i, a) in on_ring.iter().enumerate() {
                for b in &on_ring[i + 1..] {
                    if a.0 == b.0 {
                        closest = closest.min((a.1 - b.1).hypot(a.2 - b.2));
                    }
                }
            }
        }
        assert!(seen > 100, "only {seen} sightings of vehicles on the ring");
        assert!(through > 20, "only {through} vehicles went round the roundabout: it jams");
        assert!(closest > 4.0, "two vehicles {closest:.2} m apart on the ring");
    }

    #[test]
    fn vehicles_keep_to_the_road_and_round_the_island() {
        let city = City::generate(2);
        let mut t = Traffic::generate(&city, 2);
        for _ in 0..30 {
            t.advance(2.0);
            for o in t.objects().iter().filter(|o| o.class != ClassId::PERSON) {
                let c = o.solids[0].center;
                let r = c.x.hypot(c.y);
                assert!(r > crate::city::ROUNDABOUT_ISLAND_M, "a vehicle on the island at ({:.1},{:.1})", c.x, c.y);
            }
        }
    }
}
