//! The ground: which surface lies at (x, y), and its colour, with enough texture (lane markings, crossings,
//! parking stalls, grass noise) that an image of it is not flat colour.

use super::{
    BLOCK_PITCH_M, City, District, HALF_EXTENT_M, LANE_WIDTH_M, ROAD_HALF_WIDTH_M, ROUNDABOUT_ISLAND_M,
    ROUNDABOUT_OUTER_M, SIDEWALK_M,
};

/// What the ground is at a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    Road,
    Marking,
    Crossing,
    Sidewalk,
    Grass,
    Parking,
    StallLine,
    Courtyard,
    Outside,
}

/// Offset from the nearest road centreline along one axis.
fn road_offset(v: f64) -> f64 {
    v - (v / BLOCK_PITCH_M).round() * BLOCK_PITCH_M
}

/// The surface at (x, y).
pub fn surface(city: &City, x: f64, y: f64) -> Surface {
    if x.abs() > HALF_EXTENT_M + ROAD_HALF_WIDTH_M + SIDEWALK_M
        || y.abs() > HALF_EXTENT_M + ROAD_HALF_WIDTH_M + SIDEWALK_M
    {
        return Surface::Outside;
    }
    let r = x.hypot(y);
    if r < ROUNDABOUT_ISLAND_M {
        return Surface::Grass;
    }
    if r < ROUNDABOUT_OUTER_M {
        return if (r - (ROUNDABOUT_ISLAND_M + LANE_WIDTH_M * 1.4)).abs() < 0.12
            && (r * y.atan2(x)).rem_euclid(6.0) < 3.0
        {
            Surface::Marking
        } else {
            Surface::Road
        };
    }
    let (ox, oy) = (road_offset(x), road_offset(y));
    let on_x_road = ox.abs() < ROAD_HALF_WIDTH_M; // a road running north-south
    let on_y_road = oy.abs() < ROAD_HALF_WIDTH_M;
    if on_x_road || on_y_road {
        if on_x_road && on_y_road {
            return Surface::Road; // the intersection box
        }
        let (across, along) = if on_x_road { (ox, oy) } else { (oy, ox) };
        // Zebra crossings just outside each intersection box.
        let from_box = along.abs() - ROAD_HALF_WIDTH_M;
        if (1.0..4.0).contains(&from_box) {
            return if across.rem_euclid(1.0) < 0.5 { Surface::Crossing } else { Surface::Road };
        }
        let dash = along.rem_euclid(6.0) < 3.0;
        let centre = across.abs() < 0.15;
        let divider = (across.abs() - LANE_WIDTH_M).abs() < 0.1 && dash;
        return if centre || divider { Surface::Marking } else { Surface::Road };
    }
    if ox.abs() < ROAD_HALF_WIDTH_M + SIDEWALK_M || oy.abs() < ROAD_HALF_WIDTH_M + SIDEWALK_M {
        return Surface::Sidewalk;
    }
    match city.block_at(x, y) {
        Some(block) => {
            if let Some((lo, _)) =
                block.parking.iter().find(|(lo, hi)| (lo[0]..hi[0]).contains(&x) && (lo[1]..hi[1]).contains(&y))
            {
                let stall = (x - lo[0] - 0.2).rem_euclid(2.6) < 0.12 && (y - lo[1]).rem_euclid(12.0) < 6.0;
                return if stall { Surface::StallLine } else { Surface::Parking };
            }
            if let Some(line) = super::street::bay_at(block, x, y) {
                return if line { Surface::StallLine } else { Surface::Parking };
            }
            match block.district {
                District::Mixed | District::Office => Surface::Courtyard,
                District::SemiUrban | District::Park => Surface::Grass,
            }
        }
        None => Surface::Outside,
    }
}

/// A cheap deterministic hash of a position, in [0, 1).
pub(crate) fn noise(x: f64, y: f64, scale: f64) -> f64 {
    let (i, j) = ((x / scale).floor() as i64, (y / scale).floor() as i64);
    let mut h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 29;
    h = h.wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^= h >> 32;
    (h & 0xFFFF) as f64 / 65536.0
}

/// Colour of the ground at (x, y).
pub fn color(city: &City, x: f64, y: f64) -> [u8; 3] {
    let n = noise(x, y, 0.5) * 0.6 + noise(x, y, 2.0) * 0.4;
    let shade = |base: [f64; 3], amount: f64| -> [u8; 3] {
        std::array::from_fn(|i| (base[i] * (1.0 - amount / 2.0 + amount * n)).clamp(0.0, 255.0) as u8)
    };
    match surface(city, x, y) {
        Surface::Road => shade([78.0, 80.0, 84.0], 0.15),
        Surface::Marking | Surface::Crossing | Surface::StallLine => shade([225.0, 225.0, 215.0], 0.1),
        Surface::Sidewalk => shade([168.0, 164.0, 156.0], 0.2),
        Surface::Grass => shade([72.0, 128.0, 58.0], 0.4),
        Surface::Parking => shade([98.0, 98.0, 100.0], 0.15),
        Surface::Courtyard => shade([190.0, 176.0, 150.0], 0.25),
        Surface::Outside => shade([120.0, 140.0, 90.0], 0.3),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn surfaces_where_the_layout_puts_them() {
        let city = City::generate(1);
        assert_eq!(surface(&city, 0.0, 0.0), Surface::Grass, "roundabout island");
        assert_eq!(surface(&city, 17.5, 0.0), Surface::Road, "roundabout ring");
        assert_eq!(surface(&city, 2.0, 50.0), Surface::Road, "north avenue, a lane");
        assert_eq!(surface(&city, 8.5, 50.0), Surface::Sidewalk);
        assert_eq!(surface(&city, 40.0, 40.0), Surface::Courtyard, "inside a mixed block");
        assert_eq!(surface(&city, 0.05, 50.0), Surface::Marking, "centre line");
        assert_eq!(surface(&city, 2000.0, 0.0), Surface::Outside);
    }
}
