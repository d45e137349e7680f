//! The procedural city: a road grid around a central roundabout, an office complex, a semi-urban district and
//! mixed blocks in between, with buildings of varied heights (some above the 14–17 m flight altitudes), trees,
//! parking lots and the three operational areas of the paper. Seeded: the same seed gives the same city.
//!
//! Frame: x east, y north, z up, metres. Road centrelines run along x = k·80 m and y = k·80 m, |k| ≤ 4;
//! the roundabout sits at the origin.

mod ground;
pub mod street;

pub use ground::Surface;
pub(crate) use ground::noise;
use street::Kerbs;
pub use street::StandingSpot;

/// Colour of the ground at (x, y).
pub fn ground_color(city: &City, x: f64, y: f64) -> [u8; 3] {
    ground::color(city, x, y)
}

use crate::solid::{Material, Solid};
use convcao_proto::{OperationalArea, Point3};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Distance between parallel road centrelines.
pub const BLOCK_PITCH_M: f64 = 80.0;
/// Road centrelines at k·pitch for |k| ≤ this.
pub const ROADS_PER_SIDE: i32 = 4;
/// Half the carriageway: two 3.5 m lanes each way.
pub const ROAD_HALF_WIDTH_M: f64 = 7.0;
pub const LANE_WIDTH_M: f64 = 3.5;
/// Sidewalk width beyond the carriageway.
pub const SIDEWALK_M: f64 = 3.0;
pub const ROUNDABOUT_OUTER_M: f64 = 20.0;
pub const ROUNDABOUT_ISLAND_M: f64 = 10.0;
/// Half the extent of the city, metres.
pub const HALF_EXTENT_M: f64 = BLOCK_PITCH_M * ROADS_PER_SIDE as f64;

/// What fills a block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum District {
    Office,
    SemiUrban,
    Mixed,
    Park,
}

/// One block between four roads.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// Block index: the block spans x ∈ [bx·pitch, (bx+1)·pitch] between road centrelines.
    pub index: (i32, i32),
    pub district: District,
    /// Parking lots in the block (min, max corners).
    pub parking: Vec<([f64; 2], [f64; 2])>,
    /// Kerbside bays along the block's sides (min, max corners), see [`street`].
    pub bays: Vec<([f64; 2], [f64; 2])>,
}

impl Block {
    /// Interior (inside the sidewalks): min and max corners.
    pub fn interior(&self) -> ([f64; 2], [f64; 2]) {
        let inset = ROAD_HALF_WIDTH_M + SIDEWALK_M;
        let (x0, y0) = (self.index.0 as f64 * BLOCK_PITCH_M, self.index.1 as f64 * BLOCK_PITCH_M);
        ([x0 + inset, y0 + inset], [x0 + BLOCK_PITCH_M - inset, y0 + BLOCK_PITCH_M - inset])
    }
}

/// A parking place: where a parked vehicle stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParkingSpot {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

/// The static city.
#[derive(Debug, Clone)]
pub struct City {
    pub seed: u64,
    pub blocks: Vec<Block>,
    /// Buildings, tree parts and other static solids.
    pub solids: Vec<Solid>,
    pub parking_spots: Vec<ParkingSpot>,
    /// Where people stand still (bus stops, shop fronts, courtyards).
    pub standing_spots: Vec<StandingSpot>,
    /// The paper's operational areas #1, #2, #3.
    pub areas: [OperationalArea; 3],
}

impl City {
    pub fn generate(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xC17E);
        let mut blocks = Vec::new();
        let mut solids = Vec::new();
        let mut parking_spots = Vec::new();
        let mut standing_spots = Vec::new();
        // Street life from a stream of its own: the buildings of a seed stay where they were.
        let mut street_rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0005_7EE7_11FE);
        for bx in -ROADS_PER_SIDE..ROADS_PER_SIDE {
            for by in -ROADS_PER_SIDE..ROADS_PER_SIDE {
                let district = district_of(bx, by, &mut rng);
                let mut block = Block { index: (bx, by), district, parking: Vec::new(), bays: Vec::new() };
                match district {
                    District::Office => office(&mut block, &mut rng, &mut solids, &mut parking_spots),
                    District::SemiUrban => {
                        let (houses, plot) = semi_urban(&block, &mut rng, &mut solids, &mut parking_spots);
                        street::kerbside_bays(&mut block, Kerbs::NorthSouth, &mut street_rng, &mut parking_spots);
                        street::residents(&block, &houses, plot, &mut street_rng, &mut standing_spots);
                    }
                    District::Mixed => {
                        mixed(&block, &mut rng, &mut solids);
                        street::kerbside_bays(&mut block, Kerbs::All, &mut street_rng, &mut parking_spots);
                        street::standing_people(&block, &mut street_rng, &mut standing_spots);
                    }
                    District::Park => park(&block, &mut rng, &mut solids),
                }
                blocks.push(block);
            }
        }
        street_trees(&mut rng, &mut solids);
        tree(&mut solids, 0.0, 0.0, 1.4); // the roundabout's island
        Self { seed, blocks, solids, parking_spots, standing_spots, areas: convcao_proto::paper_areas() }
    }

    /// The block containing (x, y), if any.
    pub fn block_at(&self, x: f64, y: f64) -> Option<&Block> {
        let (bx, by) = ((x / BLOCK_PITCH_M).floor() as i32, (y / BLOCK_PITCH_M).floor() as i32);
        if !(-ROADS_PER_SIDE..ROADS_PER_SIDE).contains(&bx) || !(-ROADS_PER_SIDE..ROADS_PER_SIDE).contains(&by) {
            return None;
        }
        let i = ((bx + ROADS_PER_SIDE) * 2 * ROADS_PER_SIDE + (by + ROADS_PER_SIDE)) as usize;
        self.blocks.get(i)
    }

    /// Highest solid top at (x, y) within `margin`, 0 on open ground.
    pub fn height_at(&self, x: f64, y: f64, margin: f64) -> f64 {
        self.solids.iter().filter(|s| s.footprint_contains(x, y, margin)).map(Solid::top).fold(0.0, f64::max)
    }
}

fn district_of(bx: i32, by: i32, rng: &mut impl Rng) -> District {
    let park_roll: f64 = rng.random();
    if (1..=2).contains(&bx) && (1..=2).contains(&by) {
        District::Office
    } else if (-4..=-2).contains(&bx) && (-4..=-2).contains(&by) {
        District::SemiUrban
    } else if park_roll < 0.08 && !(-1..=0).contains(&bx) {
        District::Park
    } else {
        District::Mixed
    }
}

fn gray(rng: &mut impl Rng, lo: u8, hi: u8) -> [u8; 3] {
    let v = rng.random_range(lo..=hi);
    let tint = rng.random_range(0..=12u8);
    [v.saturating_add(tint), v, v.saturating_sub(tint / 2)]
}

/// Tall towers on part of the block, parking lots on the rest.
fn office(block: &mut Block, rng: &mut impl Rng, solids: &mut Vec<Solid>, spots: &mut Vec<ParkingSpot>) {
    let (lo, hi) = block.interior();
    let towers = rng.random_range(1..=2);
    let split = lo[1] + (hi[1] - lo[1]) * if towers == 1 { 0.5 } else { 0.6 };
    for t in 0..towers {
        let w = (hi[0] - lo[0]) / towers as f64;
        let (x0, x1) = (lo[0] + t as f64 * w + 3.0, lo[0] + (t + 1) as f64 * w - 3.0);
        let height = rng.random_range(24.0..60.0);
        solids.push(Solid::building([x0, split + 2.0], [x1, hi[1] - 1.0], height, gray(rng, 120, 200)));
    }
    let lot = ([lo[0] + 1.0, lo[1] + 1.0], [hi[0] - 1.0, split - 1.0]);
    block.parking.push(lot);
    // Stalls 2.6 m wide, 5.5 m deep, in rows facing an aisle.
    let mut y = lot.0[1] + 3.0;
    while y + 3.0 <= lot.1[1] {
        let mut x = lot.0[0] + 1.5;
        while x + 1.3 <= lot.1[0] {
            spots.push(ParkingSpot { x, y, yaw: std::f64::consts::FRAC_PI_2 });
            x += 2.6;
        }
        y += 12.0;
    }
}

/// Rows of low houses with gardens and trees; cars parked in driveways. Returns the centres of the houses'
/// plots and the plots' size, for the residents in their gardens.
fn semi_urban(
    block: &Block,
    rng: &mut impl Rng,
    solids: &mut Vec<Solid>,
    spots: &mut Vec<ParkingSpot>,
) -> (Vec<[f64; 2]>, [f64; 2]) {
    let (lo, hi) = block.interior();
    let (cols, rows) = (4, 3);
    let (cw, rh) = ((hi[0] - lo[0]) / cols as f64, (hi[1] - lo[1]) / rows as f64);
    let mut houses = Vec::with_capacity(cols * rows);
    for i in 0..cols {
        for j in 0..rows {
            let (cx, cy) = (lo[0] + (i as f64 + 0.5) * cw, lo[1] + (j as f64 + 0.5) * rh);
            houses.push([cx, cy]);
            let (w, d) = (rng.random_range(7.0..10.0), rng.random_range(7.0..11.0));
            let h = rng.random_range(4.0..8.5);
            let color = [rng.random_range(170..240), rng.random_range(140..210), rng.random_range(110..180)];
            solids.push(Solid::building([cx - w / 2.0, cy - d / 2.0], [cx + w / 2.0, cy + d / 2.0], h, color));
            if rng.random::<f64>() < 0.7 {
                tree(solids, cx + cw * 0.38, cy + rh * 0.3, rng.random_range(0.8..1.3));
            }
            if rng.random::<f64>() < 0.6 {
                spots.push(ParkingSpot { x: cx - cw * 0.4, y: cy - rh * 0.2, yaw: std::f64::consts::FRAC_PI_2 });
            }
        }
    }
    (houses, [cw, rh])
}

/// Buildings along the block's edge around a courtyard, heights from 6 to 35 m.
fn mixed(block: &Block, rng: &mut impl Rng, solids: &mut Vec<Solid>) {
    // The buildings stand back behind the kerbside bays and the shop frontage.
    let (lo, hi) = block.interior();
    let back = street::setback_m();
    let (lo, hi) = ([lo[0] + back, lo[1] + back], [hi[0] - back, hi[1] - back]);
    let near_centre = block.index.0.abs().max(block.index.1.abs()) <= 1;
    let per_side = rng.random_range(2..=3);
    let depth = rng.random_range(12.0..18.0);
    let span = hi[0] - lo[0];
    let seg = span / per_side as f64;
    for i in 0..per_side {
        let (a, b) = (lo[0] + i as f64 * seg + 1.0, lo[0] + (i + 1) as f64 * seg - 1.0);
        for (y0, y1) in [(lo[1], lo[1] + depth), (hi[1] - depth, hi[1])] {
            if rng.random::<f64>() < 0.85 {
                let h = if near_centre { rng.random_range(8.0..32.0) } else { rng.random_range(6.0..35.0) };
                solids.push(Solid::building([a, y0], [b, y1], h, gray(rng, 90, 220)));
            }
        }
    }
    // A side wing and a courtyard tree.
    if rng.random::<f64>() < 0.6 {
        let h = rng.random_range(6.0..20.0);
        solids.push(Solid::building(
            [lo[0], lo[1] + depth + 2.0],
            [lo[0] + depth, hi[1] - depth - 2.0],
            h,
            gray(rng, 100, 210),
        ));
    }
    tree(solids, (lo[0] + hi[0]) / 2.0 + 6.0, (lo[1] + hi[1]) / 2.0, 1.0);
}

fn park(block: &Block, rng: &mut impl Rng, solids: &mut Vec<Solid>) {
    let (lo, hi) = block.interior();
    for _ in 0..rng.random_range(10..18) {
        tree(
            solids,
            rng.random_range(lo[0] + 3.0..hi[0] - 3.0),
            rng.random_range(lo[1] + 3.0..hi[1] - 3.0),
            rng.random_range(0.8..1.5),
        );
    }
}

/// Trees along the sidewalks, every ~20 m with gaps.
fn street_trees(rng: &mut impl Rng, solids: &mut Vec<Solid>) {
    let offset = ROAD_HALF_WIDTH_M + SIDEWALK_M - 0.8;
    for k in -ROADS_PER_SIDE..=ROADS_PER_SIDE {
        let c = k as f64 * BLOCK_PITCH_M;
        let mut s = -HALF_EXTENT_M + 20.0;
        while s < HALF_EXTENT_M - 20.0 {
            let near_crossing = (s / BLOCK_PITCH_M - (s / BLOCK_PITCH_M).round()).abs() * BLOCK_PITCH_M < 16.0;
            if !near_crossing && rng.random::<f64>() < 0.45 {
                let side = if rng.random::<bool>() { offset } else { -offset };
                let scale = rng.random_range(0.7..1.1);
                if rng.random::<bool>() { tree(solids, c + side, s, scale) } else { tree(solids, s, c + side, scale) }
            }
            s += 20.0;
        }
    }
}

/// A tree: a trunk and a rounded canopy (two boxes at 45° to each other).
fn tree(solids: &mut Vec<Solid>, x: f64, y: f64, scale: f64) {
    let trunk = 2.5 * scale;
    let (r, h) = (2.0 * scale, 3.2 * scale);
    solids.push(Solid {
        center: Point3::new(x, y, trunk / 2.0),
        half: [0.2 * scale, 0.2 * scale, trunk / 2.0],
        yaw: 0.0,
        color: [96, 70, 45],
        material: Material::Bark,
        object: 0,
    });
    for yaw in [0.0, std::f64::consts::FRAC_PI_4] {
        solids.push(Solid {
            center: Point3::new(x, y, trunk + h / 2.0),
            half: [r * 0.82, r * 0.82, h / 2.0],
            yaw,
            color: [58, 112 + (x.abs() as u8 % 30), 52],
            material: Material::Foliage,
            object: 0,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn city_is_reproducible_and_has_real_obstacles() {
        let (a, b) = (City::generate(7), City::generate(7));
        assert_eq!(a.solids, b.solids);
        assert_ne!(City::generate(8).solids, a.solids);
        let tall = a.solids.iter().filter(|s| s.material == Material::Facade && s.top() > 17.0).count();
        let low = a.solids.iter().filter(|s| s.material == Material::Facade && s.top() < 14.0).count();
        assert!(tall > 20 && low > 50, "tall {tall}, low {low}");
        assert!(a.parking_spots.len() > 100);
        let inside = |area: &OperationalArea| {
            a.solids.iter().filter(|s| area.contains_with_margin(s.center.x, s.center.y, 0.0)).count()
        };
        for area in &a.areas {
            assert!(inside(area) > 5, "every area holds buildings and trees");
        }
    }

    #[test]
    fn no_building_stands_on_a_road() {
        let city = City::generate(3);
        for s in city.solids.iter().filter(|s| s.material == Material::Facade) {
            for (x, y) in [(s.center.x, s.center.y), (s.center.x + s.half[0], s.center.y + s.half[1])] {
                assert_ne!(ground::surface(&city, x, y), Surface::Road, "building at ({x:.1},{y:.1})");
            }
        }
    }
}
