//! The bird's-eye map: the city from above with roofs shaded by height, the operational areas, UAVs and
//! their camera footprints.

use crate::camera::Camera;
use crate::city::{self, City, HALF_EXTENT_M};
use crate::image_io::Canvas;
use crate::solid::{Material, Solid};
use crate::traffic::Object;
use convcao_proto::OperationalArea;

/// Colours of areas #1, #2, #3 on the map.
pub const AREA_COLORS: [[u8; 3]; 3] = [[230, 40, 40], [40, 90, 230], [240, 160, 20]];

/// Pixel ↔ world mapping of a map picture (north up).
#[derive(Debug, Clone, Copy)]
pub struct MapFrame {
    pub min: [f64; 2],
    pub m_per_px: f64,
    pub width: u32,
    pub height: u32,
}

impl MapFrame {
    /// The whole city with a margin.
    pub fn city(m_per_px: f64) -> Self {
        let half = HALF_EXTENT_M + 20.0;
        let side = (2.0 * half / m_per_px).ceil() as u32;
        Self { min: [-half, -half], m_per_px, width: side, height: side }
    }

    pub fn to_px(&self, x: f64, y: f64) -> (f64, f64) {
        ((x - self.min[0]) / self.m_per_px, self.height as f64 - (y - self.min[1]) / self.m_per_px)
    }

    pub fn to_world(&self, px: f64, py: f64) -> (f64, f64) {
        (self.min[0] + px * self.m_per_px, self.min[1] + (self.height as f64 - py) * self.m_per_px)
    }
}

/// The city seen from straight above.
pub fn draw_city(city: &City, frame: &MapFrame) -> Canvas {
    let mut canvas = Canvas::new(frame.width, frame.height, [0, 0, 0]);
    for py in 0..frame.height {
        for px in 0..frame.width {
            let (x, y) = frame.to_world(px as f64 + 0.5, py as f64 + 0.5);
            canvas.put(px as i64, py as i64, city::ground_color(city, x, y));
        }
    }
    let mut solids: Vec<_> = city.solids.iter().collect();
    solids.sort_by(|a, b| a.top().total_cmp(&b.top()));
    for s in solids {
        let r = s.radius();
        let (x0, y0) = frame.to_px(s.center.x - r, s.center.y + r);
        let (x1, y1) = frame.to_px(s.center.x + r, s.center.y - r);
        let lift = (s.top() / 60.0).clamp(0.0, 1.0);
        let roof: [u8; 3] = match s.material {
            Material::Facade => {
                std::array::from_fn(|i| (s.color[i] as f64 * (0.55 + 0.45 * lift) + 40.0 * lift).min(255.0) as u8)
            }
            _ => s.color,
        };
        for py in y0.floor() as i64..=y1.ceil() as i64 {
            for px in x0.floor() as i64..=x1.ceil() as i64 {
                let (x, y) = frame.to_world(px as f64 + 0.5, py as f64 + 0.5);
                if s.footprint_contains(x, y, 0.0) {
                    canvas.put(px, py, roof);
                }
            }
        }
    }
    canvas
}

/// Vehicles and pedestrians, from above.
pub fn draw_objects(canvas: &mut Canvas, frame: &MapFrame, objects: &[Object]) {
    for s in objects.iter().flat_map(|o| o.solids.iter()) {
        fill_solid(canvas, frame, s, s.color);
    }
}

fn fill_solid(canvas: &mut Canvas, frame: &MapFrame, s: &Solid, color: [u8; 3]) {
    let r = s.radius();
    let (x0, y0) = frame.to_px(s.center.x - r, s.center.y + r);
    let (x1, y1) = frame.to_px(s.center.x + r, s.center.y - r);
    for py in y0.floor() as i64..=y1.ceil() as i64 {
        for px in x0.floor() as i64..=x1.ceil() as i64 {
            let (x, y) = frame.to_world(px as f64 + 0.5, py as f64 + 0.5);
            if s.footprint_contains(x, y, 0.0) {
                canvas.put(px, py, color);
            }
        }
    }
}

/// Outlines of the operational areas.
pub fn draw_areas(canvas: &mut Canvas, frame: &MapFrame, areas: &[OperationalArea]) {
    for (area, color) in areas.iter().zip(AREA_COLORS) {
        match area {
            OperationalArea::Circle { center, radius } => {
                let pts: Vec<(f64, f64)> = (0..180)
                    .map(|i| {
                        let a = i as f64 * std::f64::consts::TAU / 180.0;
                        frame.to_px(center[0] + radius * a.cos(), center[1] + radius * a.sin())
                    })
                    .collect();
                canvas.polygon(&pts, color, 3);
            }
            OperationalArea::Polygon { vertices } => {
                let pts: Vec<(f64, f64)> = vertices.iter().map(|v| frame.to_px(v[0], v[1])).collect();
                canvas.polygon(&pts, color, 3);
            }
        }
    }
}

/// Where the camera's view meets the ground, as a polygon traced along the image border (each ray clamped at
/// `max_range_m`).
pub fn footprint(camera: &Camera, max_range_m: f64) -> Vec<(f64, f64)> {
    let (w, h) = (camera.k.width as f64, camera.k.height as f64);
    let border: Vec<(f64, f64)> = (0..=20)
        .map(|i| (w * i as f64 / 20.0, 0.0))
        .chain((0..=20).map(|i| (w, h * i as f64 / 20.0)))
        .chain((0..=20).map(|i| (w * (20 - i) as f64 / 20.0, h)))
        .chain((0..=20).map(|i| (0.0, h * (20 - i) as f64 / 20.0)))
        .collect();
    border
        .into_iter()
        .map(|(u, v)| {
            let d = camera.to_world_dir(camera.ray_camera(u, v));
            let t_ground = if d[2] < 0.0 { -camera.position.z / d[2] } else { f64::INFINITY };
            let t = t_ground.min(max_range_m / (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-9));
            (camera.position.x + t * d[0], camera.position.y + t * d[1])
        })
        .collect()
}

/// A UAV marker with its heading and its camera footprint out to `range_m`, shaded.
pub fn draw_uav(canvas: &mut Canvas, frame: &MapFrame, camera: &Camera, color: [u8; 3], range_m: f64) {
    let poly: Vec<(f64, f64)> = footprint(camera, range_m).into_iter().map(|(x, y)| frame.to_px(x, y)).collect();
    fill_polygon(canvas, &poly, color, 0.3);
    canvas.polygon(&poly, color, 2);
    let at = frame.to_px(camera.position.x, camera.position.y);
    let nose = frame.to_px(camera.position.x + 12.0 * camera.yaw.cos(), camera.position.y + 12.0 * camera.yaw.sin());
    canvas.line(at, nose, [20, 20, 20], 3);
    canvas.disc(at, 5.0, [20, 20, 20]);
    canvas.disc(at, 3.5, color);
}

/// Fills a simple polygon with a translucent colour (even-odd scanlines).
pub fn fill_polygon(canvas: &mut Canvas, poly: &[(f64, f64)], color: [u8; 3], alpha: f64) {
    let (y0, y1) = poly.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    for py in y0.floor().max(0.0) as i64..=y1.ceil().min(canvas.height as f64) as i64 {
        let y = py as f64 + 0.5;
        let mut xs: Vec<f64> = (0..poly.len())
            .filter_map(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                ((a.1 > y) != (b.1 > y)).then(|| a.0 + (y - a.1) / (b.1 - a.1) * (b.0 - a.0))
            })
            .collect();
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks(2) {
            if let [a, b] = pair {
                for px in a.round() as i64..b.round() as i64 {
                    canvas.blend(px, py, color, alpha);
                }
            }
        }
    }
}
