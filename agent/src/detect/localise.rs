//! 3-D localisation: a box and the depth image become a world point.
//!
//! The pixels of the box's inner part (its central half in each direction, clear of the background that a
//! box's corners hold) are unprojected with their depth through the pinhole model and the camera pose; points
//! more than `max_spread_m` from the median range are dropped (the background seen through gaps), and the
//! coordinate-wise median of the rest is the visible surface. That surface point is pushed along the viewing ray
//! by the class's typical half-thickness to estimate the object's centre. A box without valid depth yields no
//! detection, and its confidence goes with it: detections and their points never get out of step (the authors'
//! code dropped far points but kept their confidences, misaligning the two lists).

use super::BoxDetection;
use convcao_proto::messages::{CameraPose, Detection, Intrinsics};
use convcao_proto::{ClassId, Point3, camera};

/// Parameters of the localisation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocaliseConfig {
    /// Fraction of the box kept on each side of its centre (0.25: the central half).
    pub inner: f32,
    /// Points farther than this from the median range are background, metres.
    pub max_spread_m: f64,
    /// Depths beyond this are not trusted, metres.
    pub max_range_m: f64,
    /// Fewest valid inner pixels for a detection.
    pub min_pixels: usize,
}

impl Default for LocaliseConfig {
    fn default() -> Self {
        Self { inner: 0.25, max_spread_m: 2.5, max_range_m: 150.0, min_pixels: 3 }
    }
}

impl LocaliseConfig {
    /// The `[localise]` section's checks; the error names the field.
    pub fn validate(&self) -> Result<(), convcao_process::config::ConfigError> {
        use convcao_process::config::{check_range, field_error};
        check_range("localise.inner", self.inner as f64, 0.01, 0.5)?;
        check_range("localise.max_spread_m", self.max_spread_m, 0.01, 1000.0)?;
        check_range("localise.max_range_m", self.max_range_m, 0.1, 10_000.0)?;
        if !(1..=1_000_000).contains(&self.min_pixels) {
            return Err(field_error("localise.min_pixels", format!("{} is outside 1..=1000000", self.min_pixels)));
        }
        Ok(())
    }
}

/// Half the depth of an object of the class along a view from above, metres: the surface-to-centre offset.
fn half_thickness(class: ClassId) -> f64 {
    match class {
        ClassId::CAR => 0.7,
        ClassId::TRUCK => 1.1,
        ClassId::PERSON => 0.15,
        _ => 0.5,
    }
}

/// Lifts `boxes` to world detections with `depth` (metres along each ray, ≤ 0 = no hit).
pub fn localise(
    boxes: &[BoxDetection],
    depth: &[f32],
    k: &Intrinsics,
    pose: &CameraPose,
    config: &LocaliseConfig,
) -> Vec<Detection> {
    let (w, h) = (k.width as usize, k.height as usize);
    if depth.len() != w * h {
        return Vec::new();
    }
    let ray = camera::Unprojection::new(pose, k);
    boxes
        .iter()
        .filter_map(|b| {
            let [x0, y0, x1, y1] = b.bbox;
            let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
            let (hw, hh) = ((x1 - x0) * config.inner, (y1 - y0) * config.inner);
            let clamp = |v: f32, n: usize| (v.max(0.0) as usize).min(n);
            let (u0, u1) = (clamp((cx - hw).floor(), w), clamp((cx + hw).ceil(), w));
            let (v0, v1) = (clamp((cy - hh).floor(), h), clamp((cy + hh).ceil(), h));
            let mut samples: Vec<(f64, usize, usize)> = Vec::new();
            for v in v0..v1.max(v0 + 1).min(h) {
                for u in u0..u1.max(u0 + 1).min(w) {
                    let d = depth[v * w + u] as f64;
                    if d > 0.0 && d <= config.max_range_m && d.is_finite() {
                        samples.push((d, u, v));
                    }
                }
            }
            if samples.len() < config.min_pixels {
                return None;
            }
            let median_range = median(samples.iter().map(|s| s.0).collect());
            let points: Vec<Point3> = samples
                .iter()
                .filter(|s| (s.0 - median_range).abs() <= config.max_spread_m)
                .map(|&(d, u, v)| ray.at(u as f64 + 0.5, v as f64 + 0.5, d))
                .collect();
            if points.len() < config.min_pixels {
                return None;
            }
            let surface = Point3::new(
                median(points.iter().map(|p| p.x).collect()),
                median(points.iter().map(|p| p.y).collect()),
                median(points.iter().map(|p| p.z).collect()),
            );
            // Push the surface point away from the camera by the class's half-thickness.
            let (dx, dy, dz) = (surface.x - pose.position.x, surface.y - pose.position.y, surface.z - pose.position.z);
            let n = (dx * dx + dy * dy + dz * dz).sqrt().max(1e-9);
            let t = half_thickness(b.class) / n;
            let point = Point3::new(surface.x + dx * t, surface.y + dy * t, surface.z + dz * t);
            Some(Detection { class: b.class, confidence: b.confidence.clamp(0.0, 1.0), point })
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 }
}
