//! Small charts on the simulator's canvas (no plotting library, no fonts to ship): axes with ticks, lines,
//! shaded bands, violins and a legend, and panels stacked into one picture.

use convcao_sim_server::font::text_width;
use convcao_sim_server::image_io::Canvas;

const INK: [u8; 3] = [40, 40, 40];

/// A chart: a plotting rectangle with data ranges on a canvas.
pub struct Chart {
    canvas: Canvas,
    left: f64,
    top: f64,
    width: f64,
    height: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Chart {
    /// A `w` × `h` chart titled `title`, showing the `x` range and `y` from its low end to a round number above
    /// its high end, with grid lines and round tick labels (none on x when `x_ticks` is false).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        w: u32,
        h: u32,
        title: &str,
        x_label: &str,
        y_label: &str,
        x: (f64, f64),
        y: (f64, f64),
        x_ticks: bool,
    ) -> Self {
        let (left, right, top, bottom) = (70.0, 20.0, 40.0, 46.0);
        let y_ticks = nice_ticks(y.0, if y.1 > y.0 { y.1 } else { y.0 + 1.0 });
        let y_top = *y_ticks.last().expect("at least two ticks");
        let mut c = Self {
            canvas: Canvas::new(w, h, [255, 255, 255]),
            left,
            top,
            width: w as f64 - left - right,
            height: h as f64 - top - bottom,
            x,
            y: (y.0, y_top),
        };
        for v in y_ticks {
            let (_, py) = c.at(c.x.0, v);
            c.canvas.line((left, py), (left + c.width, py), [228, 228, 228], 1);
            let label = tick(v);
            c.canvas.text(left as i64 - 8 - text_width(&label, 2) as i64, py as i64 - 5, &label, INK, 2);
        }
        for v in nice_ticks(x.0, x.1).into_iter().filter(|v| x_ticks && *v <= x.1 + 1e-9) {
            let (px, _) = c.at(v, c.y.0);
            let label = tick(v);
            c.canvas.text(px as i64 - text_width(&label, 2) as i64 / 2, (top + c.height) as i64 + 8, &label, INK, 2);
        }
        c.canvas.line((left, top), (left, top + c.height), [0, 0, 0], 2);
        c.canvas.line((left, top + c.height), (left + c.width, top + c.height), [0, 0, 0], 2);
        c.canvas.text(left as i64, 12, title, [0, 0, 0], 2);
        let xl = (left + c.width) as i64 - text_width(x_label, 2) as i64;
        c.canvas.text(xl, h as i64 - 16, x_label, INK, 2);
        c.canvas.text(4, 26, y_label, INK, 2);
        c
    }

    /// Pixel coordinates of a data point.
    pub fn at(&self, x: f64, y: f64) -> (f64, f64) {
        let fx = (x - self.x.0) / (self.x.1 - self.x.0);
        let fy = (y - self.y.0) / (self.y.1 - self.y.0);
        (self.left + self.width * fx, self.top + self.height * (1.0 - fy.clamp(-0.05, 1.05)))
    }

    pub fn line(&mut self, points: &[(f64, f64)], color: [u8; 3], thickness: i64) {
        for pair in points.windows(2) {
            let (a, b) = (self.at(pair[0].0, pair[0].1), self.at(pair[1].0, pair[1].1));
            self.canvas.line(a, b, color, thickness);
        }
    }

    /// A shaded band between `lo` and `hi` at each x (x, lo, hi), blended over what is drawn.
    pub fn band(&mut self, points: &[(f64, f64, f64)], color: [u8; 3], alpha: f64) {
        for pair in points.windows(2) {
            let (a, b) = (self.at(pair[0].0, 0.0).0, self.at(pair[1].0, 0.0).0);
            for px in a.round() as i64..b.round().max(a.round() + 1.0) as i64 {
                let t = ((px as f64 - a) / (b - a).max(1e-9)).clamp(0.0, 1.0);
                let lo = pair[0].1 + t * (pair[1].1 - pair[0].1);
                let hi = pair[0].2 + t * (pair[1].2 - pair[0].2);
                let (y0, y1) = (self.at(0.0, hi).1, self.at(0.0, lo).1);
                for py in y0.round() as i64..=y1.round() as i64 {
                    self.canvas.blend(px, py, color, alpha);
                }
            }
        }
    }

    /// A violin of `values` at `x`: a Gaussian kernel density, mirrored, at most `half_px` wide, with the
    /// median marked.
    pub fn violin(&mut self, x: f64, values: &[f64], half_px: f64, color: [u8; 3]) {
        let v: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        if v.is_empty() {
            return;
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / n).sqrt().max(1e-6);
        let bw = 1.06 * sd * n.powf(-0.2); // Silverman's rule
        let (lo, hi) =
            (v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        let (y_top, y_bottom) = (self.at(0.0, hi).1.round() as i64, self.at(0.0, lo).1.round() as i64);
        let density = |y: f64| v.iter().map(|a| (-0.5 * ((y - a) / bw).powi(2)).exp()).sum::<f64>();
        let rows: Vec<(i64, f64)> = (y_top..=y_bottom)
            .map(|py| {
                let y = self.y.0 + (self.y.1 - self.y.0) * (1.0 - (py as f64 - self.top) / self.height);
                (py, density(y))
            })
            .collect();
        let peak = rows.iter().map(|r| r.1).fold(1e-12, f64::max);
        let cx = self.at(x, 0.0).0;
        for (py, d) in rows {
            let half = half_px * d / peak;
            for px in (cx - half).round() as i64..=(cx + half).round() as i64 {
                self.canvas.blend(px, py, color, 0.75);
            }
        }
        let mut sorted = v.clone();
        sorted.sort_by(f64::total_cmp);
        let med = sorted[sorted.len() / 2];
        let (_, my) = self.at(x, med);
        self.canvas.line((cx - half_px * 0.6, my), (cx + half_px * 0.6, my), [0, 0, 0], 2);
    }

    /// A filled dot of `radius` pixels at a data point.
    pub fn dot(&mut self, x: f64, y: f64, radius: f64, color: [u8; 3]) {
        let p = self.at(x, y);
        self.canvas.disc(p, radius, color);
    }

    /// A text label centred under a data point.
    pub fn label(&mut self, x: f64, y: f64, text: &str, color: [u8; 3]) {
        let (px, py) = self.at(x, y);
        self.canvas.text(px as i64 - text_width(text, 2) as i64 / 2, py as i64 + 8, text, color, 2);
    }

    /// A legend on white in the top-left corner of the plotting rectangle.
    pub fn legend(&mut self, entries: &[(&str, [u8; 3])]) {
        let widest = entries.iter().map(|(t, _)| text_width(t, 2)).max().unwrap_or(0) as f64;
        let x = self.left + 10.0;
        let (x1, y1) = (x + widest + 34.0, self.top + 12.0 + 16.0 * entries.len() as f64);
        for py in self.top as i64 + 2..y1 as i64 {
            for px in x as i64 - 4..x1 as i64 {
                self.canvas.blend(px, py, [255, 255, 255], 0.85);
            }
        }
        for (i, (text, color)) in entries.iter().enumerate() {
            let y = self.top + 8.0 + 16.0 * i as f64;
            self.canvas.line((x, y + 5.0), (x + 20.0, y + 5.0), *color, 3);
            self.canvas.text(x as i64 + 26, y as i64, text, INK, 2);
        }
    }

    pub fn into_canvas(self) -> Canvas {
        self.canvas
    }
}

/// Round tick values from `lo` up to the first one at or above `hi`: steps of 1, 2 or 5 × 10^k, about five.
pub fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-9);
    let raw = span / 5.0;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * magnitude).find(|s| *s >= raw).unwrap_or(10.0 * magnitude);
    let first = (lo / step).ceil() * step;
    let mut ticks = Vec::new();
    let mut v = first;
    while ticks.len() < 50 {
        ticks.push(v);
        if v >= hi - 1e-9 {
            break;
        }
        v += step;
    }
    if ticks.len() < 2 {
        ticks.push(first + step);
    }
    ticks
}

/// A tick label: no more digits than the value needs.
fn tick(v: f64) -> String {
    if v.abs() >= 100.0 || (v - v.round()).abs() < 1e-9 { format!("{v:.0}") } else { format!("{v:.1}") }
}

/// Panels side by side (`columns` per row), on white.
pub fn grid(panels: Vec<Canvas>, columns: usize) -> Canvas {
    let columns = columns.max(1);
    let (w, h) =
        (panels.iter().map(|p| p.width).max().unwrap_or(1), panels.iter().map(|p| p.height).max().unwrap_or(1));
    let rows = panels.len().div_ceil(columns).max(1);
    let mut out = Canvas::new(w * columns.min(panels.len().max(1)) as u32, h * rows as u32, [255, 255, 255]);
    for (i, p) in panels.iter().enumerate() {
        let (ox, oy) = ((i % columns) as u32 * w, (i / columns) as u32 * h);
        for y in 0..p.height {
            for x in 0..p.width {
                let k = ((y * p.width + x) * 3) as usize;
                out.put((ox + x) as i64, (oy + y) as i64, [p.rgb[k], p.rgb[k + 1], p.rgb[k + 2]]);
            }
        }
    }
    out
}
