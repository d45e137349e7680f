//! The shape of an operational area: a circle or a simple polygon, with the checks every constraint uses.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A region of the ground plane the swarm must stay inside.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum OperationalArea {
    Circle {
        center: [f64; 2],
        radius: f64,
    },
    /// A simple (non-self-intersecting) polygon; either winding.
    Polygon {
        vertices: Vec<[f64; 2]>,
    },
}

/// Why an area description was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AreaError {
    #[error("area has a non-finite coordinate or radius")]
    NonFinite,
    #[error("circle radius must be positive, got {0}")]
    BadRadius(f64),
    #[error("polygon needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    #[error("polygon has {0} vertices, more than the limit of {MAX_POLYGON_VERTICES}")]
    TooManyVertices(usize),
    #[error("polygon edges {0} and {1} cross: the polygon must be simple")]
    SelfIntersecting(usize, usize),
    #[error("polygon has zero area")]
    Degenerate,
}

/// Upper bound on polygon size, so an untrusted config cannot make every constraint check slow.
pub const MAX_POLYGON_VERTICES: usize = 1024;

impl OperationalArea {
    /// Checks that the area is well formed. Every area that comes from outside goes through this.
    pub fn validate(&self) -> Result<(), AreaError> {
        match self {
            Self::Circle { center, radius } => {
                if !(center[0].is_finite() && center[1].is_finite() && radius.is_finite()) {
                    return Err(AreaError::NonFinite);
                }
                if *radius <= 0.0 {
                    return Err(AreaError::BadRadius(*radius));
                }
                Ok(())
            }
            Self::Polygon { vertices } => {
                let n = vertices.len();
                if n < 3 {
                    return Err(AreaError::TooFewVertices(n));
                }
                if n > MAX_POLYGON_VERTICES {
                    return Err(AreaError::TooManyVertices(n));
                }
                if vertices.iter().any(|v| !(v[0].is_finite() && v[1].is_finite())) {
                    return Err(AreaError::NonFinite);
                }
                for i in 0..n {
                    for j in (i + 1)..n {
                        let adjacent = j == i + 1 || (i == 0 && j == n - 1);
                        if !adjacent && segments_cross(edge(vertices, i), edge(vertices, j)) {
                            return Err(AreaError::SelfIntersecting(i, j));
                        }
                    }
                }
                if self.area_m2() <= 1e-9 {
                    return Err(AreaError::Degenerate);
                }
                Ok(())
            }
        }
    }

    /// Surface of the area, m².
    pub fn area_m2(&self) -> f64 {
        match self {
            Self::Circle { radius, .. } => std::f64::consts::PI * radius * radius,
            Self::Polygon { vertices } => {
                let n = vertices.len();
                let twice: f64 = (0..n)
                    .map(|i| {
                        let (a, b) = (vertices[i], vertices[(i + 1) % n]);
                        a[0] * b[1] - b[0] * a[1]
                    })
                    .sum();
                twice.abs() / 2.0
            }
        }
    }

    /// Signed distance from (x, y) to the boundary: positive inside, negative outside, metres.
    pub fn signed_distance(&self, x: f64, y: f64) -> f64 {
        match self {
            Self::Circle { center, radius } => radius - (x - center[0]).hypot(y - center[1]),
            Self::Polygon { vertices } => {
                let n = vertices.len();
                let mut inside = false;
                let mut nearest = f64::INFINITY;
                for i in 0..n {
                    let (a, b) = edge(vertices, i);
                    nearest = nearest.min(point_segment_distance([x, y], a, b));
                    // Even-odd rule: count crossings of a ray towards +x.
                    if (a[1] > y) != (b[1] > y) {
                        let t = (y - a[1]) / (b[1] - a[1]);
                        if x < a[0] + t * (b[0] - a[0]) {
                            inside = !inside;
                        }
                    }
                }
                if inside { nearest } else { -nearest }
            }
        }
    }

    /// True when (x, y) is inside and at least `margin` metres from the boundary.
    pub fn contains_with_margin(&self, x: f64, y: f64, margin: f64) -> bool {
        self.signed_distance(x, y) >= margin
    }

    /// Axis-aligned bounding box as ([min x, min y], [max x, max y]).
    pub fn bounding_box(&self) -> ([f64; 2], [f64; 2]) {
        match self {
            Self::Circle { center, radius } => {
                ([center[0] - radius, center[1] - radius], [center[0] + radius, center[1] + radius])
            }
            Self::Polygon { vertices } => {
                vertices.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), v| {
                    ([lo[0].min(v[0]), lo[1].min(v[1])], [hi[0].max(v[0]), hi[1].max(v[1])])
                })
            }
        }
    }
}

fn edge(vertices: &[[f64; 2]], i: usize) -> ([f64; 2], [f64; 2]) {
    (vertices[i], vertices[(i + 1) % vertices.len()])
}

fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (abx, aby) = (b[0] - a[0], b[1] - a[1]);
    let len2 = abx * abx + aby * aby;
    let t = if len2 > 0.0 { (((p[0] - a[0]) * abx + (p[1] - a[1]) * aby) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (p[0] - (a[0] + t * abx)).hypot(p[1] - (a[1] + t * aby))
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Proper or touching intersection of two closed segments.
fn segments_cross((p1, p2): ([f64; 2], [f64; 2]), (q1, q2): ([f64; 2], [f64; 2])) -> bool {
    let d1 = cross(q1, q2, p1);
    let d2 = cross(q1, q2, p2);
    let d3 = cross(p1, p2, q1);
    let d4 = cross(p1, p2, q2);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    let on = |a: [f64; 2], b: [f64; 2], p: [f64; 2], d: f64| {
        d == 0.0 && p[0] >= a[0].min(b[0]) && p[0] <= a[0].max(b[0]) && p[1] >= a[1].min(b[1]) && p[1] <= a[1].max(b[1])
    };
    on(q1, q2, p1, d1) || on(q1, q2, p2, d2) || on(p1, p2, q1, d3) || on(p1, p2, q2, d4)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> OperationalArea {
        OperationalArea::Polygon { vertices: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]] }
    }

    #[test]
    fn circle_of_paper_area_one() {
        let a = OperationalArea::Circle { center: [0.0, 0.0], radius: 70.0 };
        assert!(a.validate().is_ok());
        assert!((a.area_m2() - 15_393.8).abs() < 0.1);
        assert!(a.contains_with_margin(0.0, 65.0, 4.9));
        assert!(!a.contains_with_margin(0.0, 65.0, 5.1));
        assert!(!a.contains_with_margin(80.0, 0.0, 0.0));
    }

    #[test]
    fn polygon_inside_outside_and_margin() {
        let a = square();
        assert!(a.validate().is_ok());
        assert_eq!(a.area_m2(), 100.0);
        assert!((a.signed_distance(5.0, 5.0) - 5.0).abs() < 1e-12);
        assert!((a.signed_distance(1.0, 5.0) - 1.0).abs() < 1e-12);
        assert!((a.signed_distance(-2.0, 5.0) + 2.0).abs() < 1e-12);
        assert!(a.contains_with_margin(2.0, 2.0, 2.0));
        assert!(!a.contains_with_margin(1.9, 5.0, 2.0));
    }

    #[test]
    fn concave_polygon_notch_is_outside() {
        // A "U": the notch between the arms is outside.
        let u = OperationalArea::Polygon {
            vertices: vec![
                [0.0, 0.0],
                [9.0, 0.0],
                [9.0, 9.0],
                [6.0, 9.0],
                [6.0, 3.0],
                [3.0, 3.0],
                [3.0, 9.0],
                [0.0, 9.0],
            ],
        };
        assert!(u.validate().is_ok());
        assert!(u.signed_distance(4.5, 6.0) < 0.0);
        assert!(u.signed_distance(1.5, 6.0) > 0.0);
        assert!(u.signed_distance(7.5, 6.0) > 0.0);
    }

    #[test]
    fn bad_areas_are_refused_with_a_reason() {
        let bow_tie = OperationalArea::Polygon { vertices: vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]] };
        assert!(matches!(bow_tie.validate(), Err(AreaError::SelfIntersecting(..))));
        let two = OperationalArea::Polygon { vertices: vec![[0.0, 0.0], [1.0, 1.0]] };
        assert_eq!(two.validate(), Err(AreaError::TooFewVertices(2)));
        let line = OperationalArea::Polygon { vertices: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]] };
        assert!(line.validate().is_err());
        let nan = OperationalArea::Circle { center: [f64::NAN, 0.0], radius: 1.0 };
        assert_eq!(nan.validate(), Err(AreaError::NonFinite));
        let neg = OperationalArea::Circle { center: [0.0, 0.0], radius: -1.0 };
        assert_eq!(neg.validate(), Err(AreaError::BadRadius(-1.0)));
    }
}
