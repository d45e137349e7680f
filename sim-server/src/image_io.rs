//! Writing what the simulator makes: PNG images, PFM float images, and a little drawing for pictures.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// An RGB raster for pictures.
#[derive(Debug, Clone)]
pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Canvas {
    pub fn new(width: u32, height: u32, fill: [u8; 3]) -> Self {
        Self { width, height, rgb: fill.iter().copied().cycle().take((width * height * 3) as usize).collect() }
    }

    pub fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            let i = (y as usize * self.width as usize + x as usize) * 3;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    /// A line `thickness` pixels wide (Bresenham with a square brush).
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3], thickness: i64) {
        let steps = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as i64).max(1);
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            let (x, y) = ((x0 + t * (x1 - x0)).round() as i64, (y0 + t * (y1 - y0)).round() as i64);
            for dx in -(thickness / 2)..=(thickness - 1) / 2 {
                for dy in -(thickness / 2)..=(thickness - 1) / 2 {
                    self.put(x + dx, y + dy, c);
                }
            }
        }
    }

    /// A closed polygon outline.
    pub fn polygon(&mut self, points: &[(f64, f64)], c: [u8; 3], thickness: i64) {
        for i in 0..points.len() {
            self.line(points[i], points[(i + 1) % points.len()], c, thickness);
        }
    }

    pub fn disc(&mut self, (cx, cy): (f64, f64), r: f64, c: [u8; 3]) {
        let ri = r.ceil() as i64;
        for dx in -ri..=ri {
            for dy in -ri..=ri {
                if ((dx * dx + dy * dy) as f64) <= r * r {
                    self.put(cx.round() as i64 + dx, cy.round() as i64 + dy, c);
                }
            }
        }
    }

    /// Blends `c` over the pixel with opacity `alpha`.
    pub fn blend(&mut self, x: i64, y: i64, c: [u8; 3], alpha: f64) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            let i = (y as usize * self.width as usize + x as usize) * 3;
            for (dst, src) in self.rgb[i..i + 3].iter_mut().zip(c) {
                *dst = (*dst as f64 * (1.0 - alpha) + src as f64 * alpha) as u8;
            }
        }
    }

    pub fn save_png(&self, path: &Path) -> std::io::Result<()> {
        write_png(path, self.width, self.height, png::ColorType::Rgb, png::BitDepth::Eight, &self.rgb)
    }
}

/// Writes an 8-bit RGB or grey, or 16-bit grey (big-endian samples) PNG.
pub fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> std::io::Result<()> {
    let file = BufWriter::new(File::create(path)?);
    let mut encoder = png::Encoder::new(file, width, height);
    encoder.set_color(color);
    encoder.set_depth(depth);
    let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
    writer.write_image_data(data).map_err(std::io::Error::other)
}

/// Writes a single-channel float image as PFM (lossless; rows bottom to top, little-endian, as the format says).
pub fn write_pfm(path: &Path, width: u32, height: u32, values: &[f32]) -> std::io::Result<()> {
    let mut out = BufWriter::new(File::create(path)?);
    write!(out, "Pf\n{width} {height}\n-1.0\n")?;
    for row in (0..height as usize).rev() {
        for v in &values[row * width as usize..(row + 1) * width as usize] {
            out.write_all(&v.to_le_bytes())?;
        }
    }
    out.flush()
}

/// A depth image as a picture: log-scaled range from `near_m` (bright yellow) to `far_m` (dark violet);
/// no-hit pixels black.
pub fn depth_picture(width: u32, height: u32, depth: &[f32], near_m: f32, far_m: f32) -> Canvas {
    // A viridis-like ramp, far to near.
    const RAMP: [[f32; 3]; 5] =
        [[68.0, 1.0, 84.0], [59.0, 82.0, 139.0], [33.0, 145.0, 140.0], [94.0, 201.0, 98.0], [253.0, 231.0, 37.0]];
    let mut c = Canvas::new(width, height, [0, 0, 0]);
    let span = (far_m / near_m).ln();
    for (i, d) in depth.iter().enumerate() {
        if *d > 0.0 {
            let t = 1.0 - ((d / near_m).ln() / span).clamp(0.0, 1.0);
            let x = t * (RAMP.len() - 1) as f32;
            let (k, f) = ((x.floor() as usize).min(RAMP.len() - 2), x - x.floor().min((RAMP.len() - 2) as f32));
            let rgb: [u8; 3] = std::array::from_fn(|j| (RAMP[k][j] + (RAMP[k + 1][j] - RAMP[k][j]) * f) as u8);
            c.rgb[i * 3..i * 3 + 3].copy_from_slice(&rgb);
        }
    }
    c
}
