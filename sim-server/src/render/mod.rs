//! The CPU rasteriser: an RGB image, a depth image (metres along each pixel's ray, like AirSim's
//! DepthPerspective; 0 where nothing is hit) and an object-id buffer for ground truth.
//!
//! Solids are boxes; each visible face is clipped against the near plane, projected, and filled pixel by pixel.
//! A pixel's range comes from intersecting its own ray with the face's plane, so depth is exact, not
//! interpolated. Pixels no solid covers see the ground plane z = 0 (textured by the city map) or the sky.
//! Frustum culling (bounding spheres) and a uniform grid over the static solids keep the work to what is seen.

use crate::camera::Camera;
use crate::city::{self, City};
use crate::solid::{Material, Solid};
use convcao_proto::Point3;

/// Nothing farther than this is drawn, metres.
pub const MAX_RANGE_M: f64 = 400.0;
const NEAR_M: f64 = 0.05;
/// Towards the sun (normalised).
const SUN: [f64; 3] = [0.420_084, 0.315_063, 0.850_67];

/// One rendered view.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
    pub depth: Vec<f32>,
    /// Object id per pixel (0: scenery, ground or sky).
    pub ids: Vec<u32>,
}

/// Static solids bucketed on a uniform grid for view queries.
pub struct SolidIndex {
    cell: f64,
    origin: [f64; 2],
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
}

impl SolidIndex {
    pub fn new(solids: &[Solid], cell: f64) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for s in solids {
            let r = s.radius();
            lo = [lo[0].min(s.center.x - r), lo[1].min(s.center.y - r)];
            hi = [hi[0].max(s.center.x + r), hi[1].max(s.center.y + r)];
        }
        if solids.is_empty() {
            (lo, hi) = ([0.0; 2], [1.0; 2]);
        }
        let nx = ((hi[0] - lo[0]) / cell).ceil().max(1.0) as usize;
        let ny = ((hi[1] - lo[1]) / cell).ceil().max(1.0) as usize;
        let mut cells = vec![Vec::new(); nx * ny];
        for (i, s) in solids.iter().enumerate() {
            let r = s.radius();
            let (x0, x1, y0, y1) =
                Self::span(lo, cell, nx, ny, [s.center.x - r, s.center.y - r], [s.center.x + r, s.center.y + r]);
            for x in x0..=x1 {
                for y in y0..=y1 {
                    cells[x * ny + y].push(i as u32);
                }
            }
        }
        Self { cell, origin: lo, nx, ny, cells }
    }

    fn span(
        origin: [f64; 2],
        cell: f64,
        nx: usize,
        ny: usize,
        lo: [f64; 2],
        hi: [f64; 2],
    ) -> (usize, usize, usize, usize) {
        let clamp = |v: f64, n: usize| ((v / cell).floor().max(0.0) as usize).min(n - 1);
        (
            clamp(lo[0] - origin[0], nx),
            clamp(hi[0] - origin[0], nx),
            clamp(lo[1] - origin[1], ny),
            clamp(hi[1] - origin[1], ny),
        )
    }

    /// Indices of the solids whose cells meet the box [lo, hi]; a solid meeting several of those cells comes
    /// once per cell.
    pub fn near(&self, lo: [f64; 2], hi: [f64; 2]) -> impl Iterator<Item = u32> + '_ {
        let (x0, x1, y0, y1) = Self::span(self.origin, self.cell, self.nx, self.ny, lo, hi);
        (x0..=x1).flat_map(move |x| (y0..=y1).flat_map(move |y| self.cells[x * self.ny + y].iter().copied()))
    }

    /// Indices of the solids whose cells meet the box [lo, hi], each once, in increasing order.
    pub fn query(&self, lo: [f64; 2], hi: [f64; 2]) -> Vec<u32> {
        let mut out: Vec<u32> = self.near(lo, hi).collect();
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// What a frame is rendered from.
pub struct View<'a> {
    pub city: &'a City,
    pub statics: &'a [Solid],
    pub index: &'a SolidIndex,
    pub dynamic: &'a [Solid],
}

/// The solids (static then dynamic) that may be in view.
pub fn visible_solids<'a>(camera: &Camera, view: &View<'a>) -> Vec<&'a Solid> {
    let (w, h) = (camera.k.width as f64, camera.k.height as f64);
    let mut lo = [camera.position.x, camera.position.y];
    let mut hi = lo;
    for (u, v) in [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)] {
        let d = camera.to_world_dir(camera.ray_camera(u, v));
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let far = [camera.position.x + d[0] / n * MAX_RANGE_M, camera.position.y + d[1] / n * MAX_RANGE_M];
        lo = [lo[0].min(far[0]), lo[1].min(far[1])];
        hi = [hi[0].max(far[0]), hi[1].max(far[1])];
    }
    let statics = view.index.query(lo, hi).into_iter().map(|i| &view.statics[i as usize]);
    statics.chain(view.dynamic.iter()).filter(|s| in_frustum(camera, s)).collect()
}

fn in_frustum(camera: &Camera, s: &Solid) -> bool {
    let c = camera.to_camera(&s.center);
    let r = s.radius();
    let (tx, ty) = (camera.k.cx / camera.k.fx, camera.k.cy / camera.k.fy);
    c[2] > -r
        && c[2] < MAX_RANGE_M + r
        && c[0].abs() <= c[2] * tx + r * (1.0 + tx * tx).sqrt()
        && c[1].abs() <= c[2] * ty + r * (1.0 + ty * ty).sqrt()
}

/// Renders one frame.
pub fn render(camera: &Camera, view: &View<'_>) -> Frame {
    let (w, h) = (camera.k.width as usize, camera.k.height as usize);
    let mut depth = vec![f32::INFINITY; w * h];
    let mut rgb = vec![0u8; w * h * 3];
    let mut ids = vec![0u32; w * h];
    // Which solid face won each pixel: shading is deferred so each pixel is shaded once, however deep the overdraw.
    const NONE: u32 = u32::MAX;
    let mut owner = vec![NONE; w * h];
    let solids = visible_solids(camera, view);
    let faces: Vec<[([f64; 3], [Point3; 4]); 5]> = solids.iter().map(|s| s.faces()).collect();
    for (si, solid_faces) in faces.iter().enumerate() {
        for (face, (normal, corners)) in solid_faces.iter().enumerate() {
            rasterise(camera, normal, corners, |pixel, range| {
                if range < depth[pixel] as f64 {
                    depth[pixel] = range as f32;
                    owner[pixel] = (si as u32) << 3 | face as u32;
                }
            });
        }
    }
    for v in 0..h {
        for u in 0..w {
            let pixel = v * w + u;
            let c = camera.ray_camera(u as f64 + 0.5, v as f64 + 0.5);
            let d = camera.to_world_dir(c);
            let norm = (c[0] * c[0] + c[1] * c[1] + 1.0).sqrt();
            let color = if owner[pixel] != NONE {
                let (si, face) = ((owner[pixel] >> 3) as usize, (owner[pixel] & 7) as usize);
                let solid = solids[si];
                let t = depth[pixel] as f64 / norm;
                let hit = Point3::new(
                    camera.position.x + t * d[0],
                    camera.position.y + t * d[1],
                    camera.position.z + t * d[2],
                );
                ids[pixel] = solid.object;
                shade(solid, face == 0, &faces[si][face].0, &hit)
            } else {
                // The ground and the sky behind everything else.
                let t = if d[2] < 0.0 { -camera.position.z / d[2] } else { f64::INFINITY };
                if t * norm <= MAX_RANGE_M {
                    depth[pixel] = (t * norm) as f32;
                    city::ground_color(view.city, camera.position.x + t * d[0], camera.position.y + t * d[1])
                } else {
                    depth[pixel] = convcao_proto::messages::NO_HIT_DEPTH;
                    let up = (d[2] / norm).clamp(-1.0, 1.0).max(0.0);
                    let sky = |a: f64, b: f64| (a + (b - a) * up) as u8;
                    [sky(190.0, 90.0), sky(205.0, 140.0), sky(225.0, 220.0)]
                }
            };
            rgb[pixel * 3..pixel * 3 + 3].copy_from_slice(&color);
        }
    }
    Frame { width: w as u32, height: h as u32, rgb, depth, ids }
}

/// Pixels an object's solids would cover with nothing in front (its amodal silhouette): (count, box
/// [u0, v0, u1, v1] in pixels, exclusive max).
pub fn coverage(camera: &Camera, solids: &[&Solid]) -> (usize, Option<[u32; 4]>) {
    let (w, h) = (camera.k.width as usize, camera.k.height as usize);
    let mut covered = vec![false; w * h];
    for solid in solids {
        for (normal, corners) in solid.faces().iter() {
            rasterise(camera, normal, corners, |pixel, _| covered[pixel] = true);
        }
    }
    let mut count = 0;
    let mut bbox: Option<[u32; 4]> = None;
    for (i, _) in covered.iter().enumerate().filter(|(_, c)| **c) {
        count += 1;
        let (u, v) = ((i % w) as u32, (i / w) as u32);
        bbox = Some(match bbox {
            None => [u, v, u + 1, v + 1],
            Some(b) => [b[0].min(u), b[1].min(v), b[2].max(u + 1), b[3].max(v + 1)],
        });
    }
    (count, bbox)
}

/// Calls `plot(pixel index, range)` for every pixel centre inside the face seen from the camera (back faces
/// are skipped).
fn rasterise(camera: &Camera, normal: &[f64; 3], corners: &[Point3; 4], mut plot: impl FnMut(usize, f64)) {
    let p0 = corners[0];
    let to_cam = [camera.position.x - p0.x, camera.position.y - p0.y, camera.position.z - p0.z];
    if normal[0] * to_cam[0] + normal[1] * to_cam[1] + normal[2] * to_cam[2] <= 0.0 {
        return;
    }
    // Clip the quad against the near plane in camera coordinates.
    let cam: [[f64; 3]; 4] = std::array::from_fn(|i| camera.to_camera(&corners[i]));
    let mut poly = [[0.0f64; 3]; 8];
    let mut n = 0;
    for i in 0..4 {
        let (a, b) = (cam[i], cam[(i + 1) % 4]);
        if a[2] >= NEAR_M {
            poly[n] = a;
            n += 1;
        }
        if (a[2] >= NEAR_M) != (b[2] >= NEAR_M) {
            let s = (NEAR_M - a[2]) / (b[2] - a[2]);
            poly[n] = std::array::from_fn(|k| a[k] + s * (b[k] - a[k]));
            n += 1;
        }
    }
    if n < 3 {
        return;
    }
    let pts: [(f64, f64); 8] = std::array::from_fn(|i| if i < n { camera.project_camera(poly[i]) } else { (0.0, 0.0) });
    let pts = &pts[..n];
    let (w, h) = (camera.k.width as f64, camera.k.height as f64);
    let (mut u0, mut u1, mut v0, mut v1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(u, v) in pts {
        (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
    }
    let (iu0, iu1) = ((u0 - 0.5).ceil().max(0.0) as i64, (u1 - 0.5).floor().min(w - 1.0) as i64);
    let (iv0, iv1) = ((v0 - 0.5).ceil().max(0.0) as i64, (v1 - 0.5).floor().min(h - 1.0) as i64);
    if iu1 < iu0 || iv1 < iv0 {
        return;
    }
    let area: f64 = (0..n).map(|i| pts[i].0 * pts[(i + 1) % n].1 - pts[(i + 1) % n].0 * pts[i].1).sum();
    let sign = area.signum();
    // Edge i as E(u, v) = a·u + b·v + c, ≥ 0 inside.
    let edges: [[f64; 3]; 8] = std::array::from_fn(|i| {
        if i >= n {
            return [0.0, 0.0, 1.0];
        }
        let (p, q) = (pts[i], pts[(i + 1) % n]);
        let (a, b) = (-(q.1 - p.1) * sign, (q.0 - p.0) * sign);
        [a, b, -(a * p.0 + b * p.1)]
    });
    // Plane of the face in camera coordinates: n_c · p = n_c · p0_c.
    let nc: [f64; 3] = {
        let tip =
            Point3::new(camera.position.x + normal[0], camera.position.y + normal[1], camera.position.z + normal[2]);
        camera.to_camera(&tip)
    };
    let offset = nc[0] * cam[0][0] + nc[1] * cam[0][1] + nc[2] * cam[0][2];
    let width = camera.k.width as usize;
    let (fx, fy, cx, cy) = (camera.k.fx, camera.k.fy, camera.k.cx, camera.k.cy);
    for v in iv0..=iv1 {
        let pv = v as f64 + 0.5;
        let dy = (pv - cy) / fy;
        // The span of this row inside every edge: each edge bounds u from one side (pixel centres at u + 0.5).
        let (mut lo, mut hi) = (iu0 as f64, iu1 as f64);
        for e in &edges[..n] {
            let k = e[1] * pv + e[2];
            if e[0] > 0.0 {
                lo = lo.max((-k / e[0] - 0.5).ceil());
            } else if e[0] < 0.0 {
                hi = hi.min((-k / e[0] - 0.5).floor());
            } else if k < 0.0 {
                hi = lo - 1.0;
            }
        }
        for u in lo as i64..=hi as i64 {
            let pu = u as f64 + 0.5;
            let dx = (pu - cx) / fx;
            let denom = nc[0] * dx + nc[1] * dy + nc[2];
            if denom.abs() < 1e-12 {
                continue;
            }
            let t = offset / denom;
            let range = t * (dx * dx + dy * dy + 1.0).sqrt();
            if t > NEAR_M && range <= MAX_RANGE_M {
                plot(v as usize * width + u as usize, range);
            }
        }
    }
}

/// Colour of a solid's surface at `hit`.
fn shade(solid: &Solid, top: bool, normal: &[f64; 3], hit: &Point3) -> [u8; 3] {
    let lambert = (normal[0] * SUN[0] + normal[1] * SUN[1] + normal[2] * SUN[2]).max(0.0);
    let light = 0.45 + 0.55 * lambert;
    let grain = city::noise(hit.x + hit.z, hit.y - hit.z, 0.7) * 0.12 - 0.06;
    let base = match (solid.material, top) {
        (Material::Facade, true) => {
            let c = solid.color;
            [c[0] as f64 * 0.75, c[1] as f64 * 0.75, c[2] as f64 * 0.78]
        }
        (Material::Facade, false) => {
            // A grid of windows: 3 m bays, 3.2 m storeys.
            let along = if normal[0].abs() > normal[1].abs() { hit.y } else { hit.x };
            let window = hit.z > 1.0
                && hit.z.rem_euclid(3.2) > 1.0
                && hit.z.rem_euclid(3.2) < 2.4
                && along.rem_euclid(3.0) > 0.6
                && along.rem_euclid(3.0) < 2.4;
            if window {
                let glint = city::noise(along, hit.z, 3.0) * 60.0;
                [60.0 + glint, 75.0 + glint, 95.0 + glint]
            } else {
                solid.color.map(f64::from)
            }
        }
        (Material::Paint, _) if top => solid.color.map(|c| c as f64 * 1.08),
        _ => solid.color.map(f64::from),
    };
    base.map(|c| (c * (light + grain)).clamp(0.0, 255.0) as u8)
}

#[cfg(test)]
mod tests;
