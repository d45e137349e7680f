//! The operational constraints C(x) ≤ 0 of the paper's eq. 2, as each agent can check them from what it
//! knows: its step limits, the operational area, the obstacles its own depth images have shown it, and the
//! other UAVs' last published poses.

use convcao_proto::{MonitorPose, OperationalArea, Point3};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Margins of the constraints.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConstraintConfig {
    /// Inward margin from the operational area's boundary, metres.
    pub area_margin_m: f64,
    /// Least 3-D distance from any obstacle seen, metres.
    pub obstacle_clearance_m: f64,
    /// Least horizontal distance to another UAV's last pose, metres.
    pub min_separation_m: f64,
}

impl Default for ConstraintConfig {
    fn default() -> Self {
        Self { area_margin_m: 1.0, obstacle_clearance_m: 3.0, min_separation_m: 3.0 }
    }
}

impl ConstraintConfig {
    /// The `[constraints]` section's checks; the error names the field.
    pub fn validate(&self) -> Result<(), convcao_process::config::ConfigError> {
        use convcao_process::config::check_range;
        check_range("constraints.area_margin_m", self.area_margin_m, 0.0, 1000.0)?;
        check_range("constraints.obstacle_clearance_m", self.obstacle_clearance_m, 0.0, 100.0)?;
        check_range("constraints.min_separation_m", self.min_separation_m, 0.0, 1000.0)
    }
}

/// The first constraint a candidate breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Violation {
    StepTooLong,
    YawStepTooLarge,
    OutsideArea,
    TooCloseToObstacle,
    TooCloseToUav,
}

/// Everything a candidate is checked against at one decision.
#[derive(Debug, Clone, Copy)]
pub struct Constraints<'a> {
    pub config: ConstraintConfig,
    pub area: &'a OperationalArea,
    pub obstacles: &'a ObstacleMap,
    /// The UAV's fixed altitude, metres.
    pub altitude_m: f64,
    /// The other UAVs' last known poses.
    pub others: &'a [MonitorPose],
}

impl Constraints<'_> {
    /// `Ok` when moving from `from` to `to` respects every constraint with steps of at most `max_step_m` and
    /// `max_yaw_step_rad`.
    pub fn check(
        &self,
        from: &MonitorPose,
        to: &MonitorPose,
        max_step_m: f64,
        max_yaw_step_rad: f64,
    ) -> Result<(), Violation> {
        // A hair of slack so that a candidate drawn exactly on the disc's rim is not refused by rounding.
        if from.planar_distance(to) > max_step_m * (1.0 + 1e-9) {
            return Err(Violation::StepTooLong);
        }
        if to.yaw_difference(from).abs() > max_yaw_step_rad * (1.0 + 1e-9) {
            return Err(Violation::YawStepTooLarge);
        }
        if !self.area.contains_with_margin(to.x, to.y, self.config.area_margin_m) {
            return Err(Violation::OutsideArea);
        }
        let here = Point3::new(to.x, to.y, self.altitude_m);
        if self.obstacles.within(&here, self.config.obstacle_clearance_m) {
            return Err(Violation::TooCloseToObstacle);
        }
        if self.others.iter().any(|o| o.planar_distance(to) < self.config.min_separation_m) {
            return Err(Violation::TooCloseToUav);
        }
        Ok(())
    }
}

/// What the UAV has learnt of the obstacles: for each 0.5 m ground cell, the highest surface point its depth
/// images have shown there. A cell is taken as solid from the ground up to that height (buildings, trees),
/// which is what matters to a UAV flying at a fixed altitude.
///
/// Cells are kept in tiles of 8 × 8: a clearance check of 3 m spans 15 × 15 cells but at most 3 × 3 tiles,
/// and the ground near a UAV is mostly empty, so 40 candidates a step cost a few hundred lookups, not 9 000
/// (the check was most of a decision's time).
#[derive(Debug, Clone, Default)]
pub struct ObstacleMap {
    tiles: HashMap<(i32, i32), Tile>,
    cells: usize,
}

/// 8 × 8 cells: which are known, and their tops.
#[derive(Debug, Clone)]
struct Tile {
    known: u64,
    top: [f32; TILE_CELLS * TILE_CELLS],
}

const CELL_M: f64 = 0.5;
const TILE_CELLS: usize = 8;
/// Bound on remembered cells (≈ 1 km² at 0.5 m), so a long run cannot grow the map without limit.
pub const MAX_CELLS: usize = 4_000_000;
/// The same ground in tiles; bounding the tiles bounds the memory (about 17 MB) however scattered the cells.
const MAX_TILES: usize = MAX_CELLS / (TILE_CELLS * TILE_CELLS);

impl ObstacleMap {
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of remembered cells.
    pub fn len(&self) -> usize {
        self.cells
    }

    pub fn is_empty(&self) -> bool {
        self.cells == 0
    }

    /// Remembers surface points (world frame). Points that are not finite are ignored; once the map holds
    /// [`MAX_CELLS`] cells' worth of tiles, only the tiles it has take new cells.
    pub fn insert(&mut self, points: impl IntoIterator<Item = Point3>) {
        for p in points {
            if !p.is_finite() || p.x.abs() > 1e6 || p.y.abs() > 1e6 {
                continue;
            }
            let (tile, bit) = tile_of(cell(p.x, p.y));
            let (mask, z) = (1u64 << bit, p.z as f32);
            let room = self.tiles.len() < MAX_TILES;
            match self.tiles.get_mut(&tile) {
                Some(t) if t.known & mask != 0 => t.top[bit] = t.top[bit].max(z),
                Some(t) => {
                    t.known |= mask;
                    t.top[bit] = z;
                    self.cells += 1;
                }
                None if room => {
                    let mut t = Tile { known: mask, top: [0.0; TILE_CELLS * TILE_CELLS] };
                    t.top[bit] = z;
                    self.tiles.insert(tile, t);
                    self.cells += 1;
                }
                None => {}
            }
        }
    }

    /// True when some remembered solid lies closer than `radius` to `p`.
    pub fn within(&self, p: &Point3, radius: f64) -> bool {
        if self.cells == 0 {
            return false;
        }
        let reach = (radius / CELL_M).ceil() as i32 + 1;
        let (cx, cy) = cell(p.x, p.y);
        let n = TILE_CELLS as i32;
        let (x_lo, x_hi, y_lo, y_hi) = (cx - reach, cx + reach, cy - reach, cy + reach);
        for tx in x_lo.div_euclid(n)..=x_hi.div_euclid(n) {
            for ty in y_lo.div_euclid(n)..=y_hi.div_euclid(n) {
                let Some(tile) = self.tiles.get(&(tx, ty)) else { continue };
                for x in x_lo.max(tx * n)..=x_hi.min(tx * n + n - 1) {
                    for y in y_lo.max(ty * n)..=y_hi.min(ty * n + n - 1) {
                        let bit = ((x - tx * n) * n + (y - ty * n)) as usize;
                        if tile.known & (1 << bit) == 0 {
                            continue;
                        }
                        // Nearest point of the cell's footprint, then of its column [0, top].
                        let (x0, y0) = (x as f64 * CELL_M, y as f64 * CELL_M);
                        let hx = (p.x.clamp(x0, x0 + CELL_M) - p.x).abs();
                        let hy = (p.y.clamp(y0, y0 + CELL_M) - p.y).abs();
                        let vz = (p.z - tile.top[bit] as f64).max(0.0);
                        if hx * hx + hy * hy + vz * vz < radius * radius {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

fn cell(x: f64, y: f64) -> (i32, i32) {
    ((x / CELL_M).floor() as i32, (y / CELL_M).floor() as i32)
}

/// The tile of a cell, and the cell's bit in it.
fn tile_of((x, y): (i32, i32)) -> ((i32, i32), usize) {
    let n = TILE_CELLS as i32;
    ((x.div_euclid(n), y.div_euclid(n)), (x.rem_euclid(n) * n + y.rem_euclid(n)) as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_14m<'a>(area: &'a OperationalArea, obstacles: &'a ObstacleMap, others: &'a [MonitorPose]) -> Constraints<'a> {
        Constraints { config: ConstraintConfig::default(), area, obstacles, altitude_m: 14.0, others }
    }

    fn setup() -> (OperationalArea, ObstacleMap) {
        let area = OperationalArea::Circle { center: [0.0, 0.0], radius: 50.0 };
        let mut obstacles = ObstacleMap::new();
        // A 20 m tall wall along x = 10, y ∈ [−5, 5], and low ground clutter near x = −10.
        obstacles.insert((0..=20).map(|i| Point3::new(10.0, -5.0 + i as f64 * 0.5, 20.0)));
        obstacles.insert((0..=20).map(|i| Point3::new(-10.0, -5.0 + i as f64 * 0.5, 1.0)));
        (area, obstacles)
    }

    #[test]
    fn each_constraint_refuses_what_it_should() {
        let (area, obstacles) = setup();
        let others = [MonitorPose::new(0.0, 10.0, 0.0)];
        let c = at_14m(&area, &obstacles, &others);
        let at = |x: f64, y: f64| MonitorPose::new(x, y, 0.0);
        let ok = |from: MonitorPose, to: MonitorPose| c.check(&from, &to, 3.5, 0.2);
        assert_eq!(ok(at(0.0, 0.0), at(2.0, 2.0)), Ok(()));
        assert_eq!(ok(at(0.0, 0.0), at(3.0, 2.0)), Err(Violation::StepTooLong));
        assert_eq!(c.check(&at(0.0, 0.0), &MonitorPose::new(1.0, 0.0, 0.3), 3.5, 0.2), Err(Violation::YawStepTooLarge));
        assert_eq!(ok(at(47.0, 0.0), at(49.5, 0.0)), Err(Violation::OutsideArea), "inside, but within the margin");
        assert_eq!(ok(at(5.0, 0.0), at(7.5, 0.0)), Err(Violation::TooCloseToObstacle), "2.5 m from a tall wall");
        assert_eq!(ok(at(4.0, 0.0), at(6.5, 0.0)), Ok(()), "3.5 m from the wall");
        assert_eq!(ok(at(-7.0, 0.0), at(-9.5, 0.0)), Ok(()), "over low clutter, 13 m below");
        assert_eq!(ok(at(0.0, 5.0), at(0.0, 8.0)), Err(Violation::TooCloseToUav));
    }

    #[test]
    fn yaw_limit_wraps_around() {
        let (area, obstacles) = setup();
        let c = at_14m(&area, &obstacles, &[]);
        let from = MonitorPose::new(0.0, 0.0, 175f64.to_radians());
        let to = MonitorPose::new(0.0, 0.0, -175f64.to_radians());
        assert_eq!(c.check(&from, &to, 3.5, 10f64.to_radians()), Ok(()), "10° across ±π is a 10° step");
    }

    #[test]
    fn polygon_area_with_margin() {
        let area = OperationalArea::Polygon { vertices: vec![[0.0, 0.0], [40.0, 0.0], [40.0, 20.0], [0.0, 20.0]] };
        let obstacles = ObstacleMap::new();
        let c = at_14m(&area, &obstacles, &[]);
        let from = MonitorPose::new(20.0, 2.5, 0.0);
        assert_eq!(c.check(&from, &MonitorPose::new(20.0, 1.5, 0.0), 3.5, 0.2), Ok(()));
        assert_eq!(c.check(&from, &MonitorPose::new(20.0, 0.5, 0.0), 3.5, 0.2), Err(Violation::OutsideArea));
    }

    /// The check by tiles against one over every cell of the reach, as the map was kept before.
    #[test]
    fn the_tiled_check_gives_the_per_cell_answer() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let points: Vec<Point3> = (0..3000)
            .map(|_| {
                Point3::new(rng.random_range(-30.0..30.0), rng.random_range(-30.0..30.0), rng.random_range(0.0..20.0))
            })
            .collect();
        let mut m = ObstacleMap::new();
        m.insert(points.iter().copied());
        let mut tops: HashMap<(i32, i32), f32> = HashMap::new();
        for p in &points {
            let t = tops.entry(cell(p.x, p.y)).or_insert(f32::MIN);
            *t = t.max(p.z as f32);
        }
        assert_eq!(m.len(), tops.len());
        let brute = |p: &Point3, radius: f64| {
            tops.iter().any(|(&(x, y), &top)| {
                let (x0, y0) = (x as f64 * CELL_M, y as f64 * CELL_M);
                let hx = (p.x.clamp(x0, x0 + CELL_M) - p.x).abs();
                let hy = (p.y.clamp(y0, y0 + CELL_M) - p.y).abs();
                let vz = (p.z - top as f64).max(0.0);
                hx * hx + hy * hy + vz * vz < radius * radius
            })
        };
        let (mut near, mut far) = (0, 0);
        for _ in 0..4000 {
            let q = Point3::new(
                rng.random_range(-36.0..36.0),
                rng.random_range(-36.0..36.0),
                14.0 + rng.random_range(0.0..8.0),
            );
            let radius = rng.random_range(0.3..4.0);
            let expected = brute(&q, radius);
            assert_eq!(m.within(&q, radius), expected, "{q:?} within {radius}");
            if expected { near += 1 } else { far += 1 }
        }
        assert!(near > 200 && far > 200, "both answers exercised: {near} near, {far} far");
    }

    #[test]
    fn the_map_stops_taking_new_ground_once_full() {
        // One point per tile, 4 m apart: MAX_TILES of them fill the map.
        let side = (MAX_TILES as f64).sqrt().ceil() as usize;
        let mut m = ObstacleMap::new();
        m.insert((0..MAX_TILES).map(|i| Point3::new((i % side) as f64 * 4.0, (i / side) as f64 * 4.0, 14.0)));
        assert_eq!(m.len(), MAX_TILES);
        let beyond = Point3::new(-100.0, -100.0, 14.0);
        m.insert([beyond]);
        assert!(!m.within(&beyond, 0.4), "no new tile once full");
        // A known tile still takes cells, and a known cell still rises.
        m.insert([Point3::new(1.0, 1.0, 15.0), Point3::new(0.2, 0.2, 16.0)]);
        assert_eq!(m.len(), MAX_TILES + 1);
        assert!(m.within(&Point3::new(0.2, 0.2, 16.0), 0.4));
    }

    #[test]
    fn obstacle_map_ignores_garbage_and_keeps_the_highest_point() {
        let mut m = ObstacleMap::new();
        m.insert([Point3::new(f64::NAN, 0.0, 5.0), Point3::new(1.0, 1.0, 2.0), Point3::new(1.1, 1.1, 15.0)]);
        assert_eq!(m.len(), 1);
        assert!(m.within(&Point3::new(1.2, 1.2, 14.0), 0.5));
    }
}
