//! Street life that stays put: cars parked along the kerbs of the mixed blocks and the residential streets of
//! the semi-urban district, people waiting at bus stops, standing in front of the shops, gathered in the
//! courtyards and out in their front gardens. This is what the paper's CityEnv has and a
//! city of moving traffic alone lacks: objects that are still there when a UAV comes back, so that where to
//! look can be learned.
//!
//! Kerbside bays run along the inside of the sidewalk on every side of a mixed block (the buildings stand back
//! behind them), one parallel-parking place every [`BAY_PITCH_M`]; there is no bay within [`CORNER_CLEAR_M`]
//! of a block corner (the junction and its zebra crossings) nor near the roundabout, and some places are
//! driveways. Drawn from a stream of its own, so the buildings of a seed do not change with it.

use super::{Block, ParkingSpot, ROAD_HALF_WIDTH_M, SIDEWALK_M};
use rand::{Rng, RngExt};
use std::f64::consts::PI;

/// Depth of a kerbside bay, metres (a car is 1.8 m wide).
pub const BAY_DEPTH_M: f64 = 2.6;
/// Length of one parallel-parking place, metres.
pub const BAY_PITCH_M: f64 = 6.0;
/// No bay this close to a block corner, metres.
pub const CORNER_CLEAR_M: f64 = 8.0;
/// Frontage between the bays and the buildings, where people stand at the shop fronts, metres.
pub const FRONTAGE_M: f64 = 1.6;
/// No bay or bus stop this close to the centre of the roundabout, metres.
const ROUNDABOUT_CLEAR_M: f64 = 26.0;
/// Share of the places that are driveways instead.
const DRIVEWAY_SHARE: f64 = 0.15;

/// Where a person stands still: position and the way they face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandingSpot {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

/// How far the mixed block's buildings stand back from its interior edge.
pub fn setback_m() -> f64 {
    BAY_DEPTH_M + FRONTAGE_M
}

/// One side of a block's interior: start corner, unit direction along the side, inward normal, length.
type Side = ([f64; 2], [f64; 2], [f64; 2], f64);

/// The four sides of a block's interior.
fn sides(block: &Block) -> [Side; 4] {
    let (lo, hi) = block.interior();
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    [
        ([lo[0], lo[1]], [1.0, 0.0], [0.0, 1.0], w),  // south side, along x
        ([lo[0], hi[1]], [1.0, 0.0], [0.0, -1.0], w), // north
        ([lo[0], lo[1]], [0.0, 1.0], [1.0, 0.0], h),  // west, along y
        ([hi[0], lo[1]], [0.0, 1.0], [-1.0, 0.0], h), // east
    ]
}

/// Which sides of a block have kerbside bays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kerbs {
    /// All four (mixed blocks: the buildings stand back behind the bays).
    All,
    /// The north and south sides only (semi-urban blocks: the houses' gardens leave room there, while the
    /// first and last columns of houses come within a bay's depth of the west and east sides).
    NorthSouth,
}

/// Kerbside bays of a block: the bay rectangles (for the ground) and the parking places in them.
pub fn kerbside_bays(block: &mut Block, kerbs: Kerbs, rng: &mut impl Rng, spots: &mut Vec<ParkingSpot>) {
    let count = match kerbs {
        Kerbs::All => 4,
        Kerbs::NorthSouth => 2,
    };
    for (start, along, inward, length) in sides(block).into_iter().take(count) {
        let mid = BAY_DEPTH_M / 2.0;
        let (a, b) = (CORNER_CLEAR_M, length - CORNER_CLEAR_M);
        let p = |s: f64, d: f64| [start[0] + along[0] * s + inward[0] * d, start[1] + along[1] * s + inward[1] * d];
        let (c0, c1) = (p(a, 0.0), p(b, BAY_DEPTH_M));
        let rect = ([c0[0].min(c1[0]), c0[1].min(c1[1])], [c0[0].max(c1[0]), c0[1].max(c1[1])]);
        block.bays.push(rect);
        let yaw = along[1].atan2(along[0]) + if rng.random::<bool>() { 0.0 } else { PI };
        let mut s = a + BAY_PITCH_M / 2.0;
        while s + BAY_PITCH_M / 2.0 <= b + 1e-9 {
            let [x, y] = p(s, mid);
            if x.hypot(y) > ROUNDABOUT_CLEAR_M && rng.random::<f64>() >= DRIVEWAY_SHARE {
                spots.push(ParkingSpot { x, y, yaw });
            }
            s += BAY_PITCH_M;
        }
    }
}

/// The heading of someone facing the street from a side with this inward normal.
fn facing_street(inward: [f64; 2]) -> f64 {
    (-inward[1]).atan2(-inward[0])
}

/// People who stand still around a mixed block: a bus stop on one of its sidewalks (some blocks), a few at
/// the shop fronts, and a group in the courtyard.
pub fn standing_people(block: &Block, rng: &mut impl Rng, out: &mut Vec<StandingSpot>) {
    let (lo, hi) = block.interior();
    let face = facing_street;
    let sides = sides(block);
    bus_stop(block, rng, out);
    // Shop fronts: people on the frontage between the bays and the buildings.
    for (start, along, inward, length) in sides {
        for _ in 0..rng.random_range(0..=2) {
            let u = rng.random_range(CORNER_CLEAR_M..length - CORNER_CLEAR_M);
            let d = BAY_DEPTH_M + FRONTAGE_M * 0.5;
            let (x, y) = (start[0] + along[0] * u + inward[0] * d, start[1] + along[1] * u + inward[1] * d);
            out.push(StandingSpot { x, y, yaw: face(inward) + PI + rng.random_range(-1.0..1.0) });
        }
    }
    // A group in the courtyard, around its middle: clear of the side wing (up to 18 m deep from the west
    // frontage, 7.6 m west of the middle) and of the courtyard tree (6 m east of it).
    let (cx, cy) = ((lo[0] + hi[0]) / 2.0 - 3.5, (lo[1] + hi[1]) / 2.0);
    for _ in 0..rng.random_range(2..=7) {
        let (x, y) = (cx + rng.random_range(-3.0..3.0), cy + rng.random_range(-5.0..5.0));
        out.push(StandingSpot { x, y, yaw: rng.random_range(-PI..PI) });
    }
}

/// People who stand still in a semi-urban block: a bus stop on some blocks, and residents out in the front
/// garden of some houses (the open lawn south of each house, clear of its driveway and its tree).
/// `houses` are the centres of the houses' plots and the plots' size.
pub fn residents(block: &Block, houses: &[[f64; 2]], plot: [f64; 2], rng: &mut impl Rng, out: &mut Vec<StandingSpot>) {
    bus_stop(block, rng, out);
    for &[cx, cy] in houses {
        if rng.random::<f64>() < GARDEN_SHARE {
            for _ in 0..rng.random_range(1..=2) {
                let x = cx + rng.random_range(-0.05..0.25) * plot[0];
                let y = cy - rng.random_range(0.31..0.35) * plot[1];
                out.push(StandingSpot { x, y, yaw: rng.random_range(-PI..PI) });
            }
        }
    }
}

/// Share of the semi-urban houses with someone out in the front garden.
const GARDEN_SHARE: f64 = 0.25;

/// A bus stop on some blocks: a small crowd on the sidewalk, mid-side.
fn bus_stop(block: &Block, rng: &mut impl Rng, out: &mut Vec<StandingSpot>) {
    let face = facing_street;
    let sides = sides(block);
    if rng.random::<f64>() < 0.5 {
        let (start, along, inward, length) = sides[rng.random_range(0..4)];
        let s = length / 2.0 + rng.random_range(-8.0..8.0);
        let back = SIDEWALK_M * 0.3; // on the sidewalk, nearer the block than the walkers' line
        for _ in 0..rng.random_range(2..=6) {
            let (u, d) = (s + rng.random_range(-2.5..2.5), -back + rng.random_range(-0.3..0.3));
            let (x, y) = (start[0] + along[0] * u + inward[0] * d, start[1] + along[1] * u + inward[1] * d);
            if x.hypot(y) > ROUNDABOUT_CLEAR_M {
                out.push(StandingSpot { x, y, yaw: face(inward) + rng.random_range(-0.5..0.5) });
            }
        }
    }
}

/// Whether (x, y) lies on a kerbside bay of `block`, and on one of its stall lines.
pub fn bay_at(block: &Block, x: f64, y: f64) -> Option<bool> {
    let (lo, hi) = block.bays.iter().find(|(lo, hi)| (lo[0]..hi[0]).contains(&x) && (lo[1]..hi[1]).contains(&y))?;
    let along_x = hi[0] - lo[0] > hi[1] - lo[1];
    let s = if along_x { x - lo[0] } else { y - lo[1] };
    Some(s.rem_euclid(BAY_PITCH_M) < 0.12)
}

/// The distance from the road centreline to the inside of the sidewalk, where the bays begin, metres.
pub const KERB_TO_BAY_M: f64 = ROAD_HALF_WIDTH_M + SIDEWALK_M;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::city::{BLOCK_PITCH_M, City, District};

    #[test]
    fn semi_urban_streets_have_parking_and_residents_stand_clear_of_the_houses() {
        for seed in 0..6 {
            let city = City::generate(seed);
            let semi = |x: f64, y: f64| city.block_at(x, y).is_some_and(|b| b.district == District::SemiUrban);
            let on_bay = |x: f64, y: f64| city.block_at(x, y).is_some_and(|b| bay_at(b, x, y).is_some());
            let blocks = city.blocks.iter().filter(|b| b.district == District::SemiUrban).count();
            let kerbside = city.parking_spots.iter().filter(|s| semi(s.x, s.y) && on_bay(s.x, s.y)).count();
            assert!(kerbside > 8 * blocks, "{kerbside} kerbside places on {blocks} semi-urban blocks");
            let residents = city.standing_spots.iter().filter(|s| semi(s.x, s.y)).count();
            assert!(residents > blocks, "{residents} people standing in {blocks} semi-urban blocks");
            let facades: Vec<_> = city.solids.iter().filter(|s| s.material == crate::solid::Material::Facade).collect();
            let inside = |x: f64, y: f64, margin: f64| facades.iter().any(|b| b.footprint_contains(x, y, margin));
            for spot in &city.parking_spots {
                assert!(!inside(spot.x, spot.y, 0.9), "a car parked inside a building: {spot:?}");
            }
            for spot in &city.standing_spots {
                assert!(!inside(spot.x, spot.y, 0.3), "a person standing inside a building: {spot:?}");
            }
        }
    }

    #[test]
    fn bays_keep_clear_of_junctions_and_the_roundabout() {
        let city = City::generate(4);
        let mixed = city.blocks.iter().filter(|b| b.district == District::Mixed).count();
        let on_bay = |x: f64, y: f64| city.block_at(x, y).is_some_and(|b| bay_at(b, x, y).is_some());
        let kerbside: Vec<_> = city.parking_spots.iter().filter(|s| on_bay(s.x, s.y)).collect();
        assert!(kerbside.len() > 15 * mixed, "{} kerbside places on {mixed} mixed blocks", kerbside.len());
        for spot in kerbside {
            let off = |v: f64| (v - (v / BLOCK_PITCH_M).round() * BLOCK_PITCH_M).abs();
            let near_junction =
                off(spot.x) < KERB_TO_BAY_M + CORNER_CLEAR_M && off(spot.y) < KERB_TO_BAY_M + CORNER_CLEAR_M;
            assert!(!near_junction, "a car parked at a junction: {spot:?}");
            assert!(spot.x.hypot(spot.y) > ROUNDABOUT_CLEAR_M - 1e-9, "a car parked at the roundabout: {spot:?}");
        }
        let people = city.standing_spots.len();
        assert!(people > 5 * mixed, "{people} people standing around {mixed} mixed blocks");
    }
}
