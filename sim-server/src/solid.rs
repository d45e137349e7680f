//! Solids of the world: oriented boxes standing on (or above) the ground.

use convcao_proto::Point3;

/// What a solid is, for shading and ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Material {
    /// Facade with a window grid.
    Facade,
    /// Flat roof.
    Roof,
    Foliage,
    Bark,
    /// Vehicle body paint.
    Paint,
    Glass,
    /// Clothing of a pedestrian.
    Cloth,
    Skin,
}

/// A box of half-extents `half` centred at `center`, rotated by `yaw` about the vertical axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solid {
    pub center: Point3,
    pub half: [f64; 3],
    pub yaw: f64,
    pub color: [u8; 3],
    pub material: Material,
    /// Ground-truth object id (objects of interest only; 0 = scenery).
    pub object: u32,
}

impl Solid {
    /// An axis-aligned box on the ground from its footprint and height.
    pub fn building(min: [f64; 2], max: [f64; 2], height: f64, color: [u8; 3]) -> Self {
        Self {
            center: Point3::new((min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0, height / 2.0),
            half: [(max[0] - min[0]) / 2.0, (max[1] - min[1]) / 2.0, height / 2.0],
            yaw: 0.0,
            color,
            material: Material::Facade,
            object: 0,
        }
    }

    /// Local (box frame) coordinates of a world point.
    pub fn to_local(&self, p: &Point3) -> [f64; 3] {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (p.x - self.center.x, p.y - self.center.y);
        [c * dx + s * dy, -s * dx + c * dy, p.z - self.center.z]
    }

    /// World coordinates of a local point.
    pub fn to_world(&self, l: [f64; 3]) -> Point3 {
        let (s, c) = self.yaw.sin_cos();
        Point3::new(self.center.x + c * l[0] - s * l[1], self.center.y + s * l[0] + c * l[1], self.center.z + l[2])
    }

    /// Euclidean distance from `p` to the box (0 inside).
    pub fn distance(&self, p: &Point3) -> f64 {
        let l = self.to_local(p);
        let d: [f64; 3] = std::array::from_fn(|i| (l[i].abs() - self.half[i]).max(0.0));
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    }

    /// Radius of the bounding sphere.
    pub fn radius(&self) -> f64 {
        (self.half[0].powi(2) + self.half[1].powi(2) + self.half[2].powi(2)).sqrt()
    }

    /// Top of the box above the ground.
    pub fn top(&self) -> f64 {
        self.center.z + self.half[2]
    }

    /// The horizontal footprint contains (x, y), grown by `margin`.
    pub fn footprint_contains(&self, x: f64, y: f64, margin: f64) -> bool {
        let l = self.to_local(&Point3::new(x, y, self.center.z));
        l[0].abs() <= self.half[0] + margin && l[1].abs() <= self.half[1] + margin
    }

    /// The five faces seen from outside (no bottom): outward normal and the four corners, counter-clockwise
    /// seen from outside.
    pub fn faces(&self) -> [([f64; 3], [Point3; 4]); 5] {
        let [hx, hy, hz] = self.half;
        let c = |x: f64, y: f64, z: f64| self.to_world([x * hx, y * hy, z * hz]);
        let (s, co) = self.yaw.sin_cos();
        let ex = [co, s, 0.0];
        let ey = [-s, co, 0.0];
        let neg = |v: [f64; 3]| [-v[0], -v[1], -v[2]];
        [
            ([0.0, 0.0, 1.0], [c(-1., -1., 1.), c(1., -1., 1.), c(1., 1., 1.), c(-1., 1., 1.)]),
            (ex, [c(1., -1., -1.), c(1., 1., -1.), c(1., 1., 1.), c(1., -1., 1.)]),
            (neg(ex), [c(-1., 1., -1.), c(-1., -1., -1.), c(-1., -1., 1.), c(-1., 1., 1.)]),
            (ey, [c(1., 1., -1.), c(-1., 1., -1.), c(-1., 1., 1.), c(1., 1., 1.)]),
            (neg(ey), [c(-1., -1., -1.), c(1., -1., -1.), c(1., -1., 1.), c(-1., -1., 1.)]),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_world_round_trip_and_distance() {
        let b = Solid { yaw: 0.7, ..Solid::building([0.0, 0.0], [4.0, 2.0], 3.0, [1, 2, 3]) };
        let p = Point3::new(5.0, -1.0, 2.0);
        let back = b.to_world(b.to_local(&p));
        assert!(back.distance(&p) < 1e-12);
        assert_eq!(b.distance(&b.center), 0.0);
        let above = Point3::new(b.center.x, b.center.y, 5.0);
        assert!((b.distance(&above) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn faces_point_outwards() {
        let b = Solid { yaw: 0.3, ..Solid::building([0.0, 0.0], [4.0, 2.0], 3.0, [0; 3]) };
        for (n, corners) in b.faces() {
            let mid = corners.iter().fold([0.0; 3], |a, p| [a[0] + p.x / 4.0, a[1] + p.y / 4.0, a[2] + p.z / 4.0]);
            let out = [mid[0] - b.center.x, mid[1] - b.center.y, mid[2] - b.center.z];
            assert!(n[0] * out[0] + n[1] * out[1] + n[2] * out[2] > 0.0);
            // Counter-clockwise seen from outside: (c1 − c0) × (c2 − c0) points along n.
            let (a, bb, c) = (corners[0], corners[1], corners[2]);
            let u = [bb.x - a.x, bb.y - a.y, bb.z - a.z];
            let v = [c.x - a.x, c.y - a.y, c.z - a.z];
            let cr = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            assert!(cr[0] * n[0] + cr[1] * n[1] + cr[2] * n[2] > 0.0);
        }
    }
}
