//! Pictures over the city seen from above, on axes in metres (x east, y north): the caller renders the city for
//! the exact frame of the plotting area (one pixel a square of the same side in both directions), and the map
//! adds tracks, start dots, labels and heat cells on top.

use crate::chart::{Swatch, header, segments};
use crate::figure::{PlotError, PlotResult};
use crate::font;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The ground a map's background covers: `width × height` pixels from `min` (south-west corner, metres), each
/// pixel `m_per_px` metres square, rows from north to south.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub min: [f64; 2],
    pub m_per_px: f64,
    pub width: u32,
    pub height: u32,
}

/// A path over the map: start dot, line, and its label at the end.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub label: String,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
}

/// A square of ground, `weight` in [0, 1] of the map's peak.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeatCell {
    pub min: (f64, f64),
    pub side: f64,
    pub weight: f64,
}

/// A map: the ground within `bounds` (metres; widened in one direction to square pixels) and what is on it.
#[derive(Debug, Clone, PartialEq)]
pub struct MapChart {
    pub title: String,
    /// `((x_min, x_max), (y_min, y_max))` that must be in view.
    pub bounds: ((f64, f64), (f64, f64)),
    pub tracks: Vec<Track>,
    pub heat: Vec<HeatCell>,
    /// The heat's legend entry.
    pub heat_label: Option<String>,
}

/// The colour of heat of `weight` (cool to hot), and its opacity.
fn heat_color(weight: f64) -> (RGBColor, f64) {
    let t = weight.clamp(0.0, 1.0);
    (RGBColor((255.0 * t) as u8, (40.0 * (1.0 - t)) as u8, (200.0 * (1.0 - t)) as u8), 0.35 + 0.6 * t)
}

const MARGIN: (u32, u32, u32, u32) = (8, 22, 6, 6); // left, right, top, bottom
const LABELS: (u32, u32) = (62, 44); // y labels' width, x labels' height

impl MapChart {
    pub fn new(title: impl Into<String>, bounds: ((f64, f64), (f64, f64))) -> Self {
        Self { title: title.into(), bounds, tracks: Vec::new(), heat: Vec::new(), heat_label: None }
    }

    /// Draws the map over `area`; `background` renders the city for the frame it is given (an RGB raster of
    /// exactly its size).
    pub fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        background: impl FnOnce(Frame) -> Vec<u8>,
    ) -> PlotResult {
        let mut legend: Vec<(String, Swatch)> =
            self.tracks.iter().map(|t| (t.label.clone(), Swatch::Line(t.color, 2))).collect();
        if let Some(label) = &self.heat_label {
            // The scale from few to most, as three swatches before its label.
            for w in [0.15, 0.5] {
                let (c, a) = heat_color(w);
                legend.push((String::new(), Swatch::Fill(c, a)));
            }
            let (c, a) = heat_color(1.0);
            legend.push((label.clone(), Swatch::Fill(c, a)));
        }
        let plot = header(area, &self.title, &legend)?;
        let (w, h) = plot.dim_in_pixel();
        let (pw, ph) = (
            w.saturating_sub(MARGIN.0 + MARGIN.1 + LABELS.0).max(16),
            h.saturating_sub(MARGIN.2 + MARGIN.3 + LABELS.1).max(16),
        );
        // Square pixels: the bounds widened in the direction that has room to spare.
        let ((x0, x1), (y0, y1)) = self.bounds;
        let m_per_px = ((x1 - x0) / pw as f64).max((y1 - y0) / ph as f64);
        if !(m_per_px.is_finite() && m_per_px > 0.0) {
            return Err(PlotError::Empty("a map of no extent"));
        }
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let (hx, hy) = (pw as f64 * m_per_px / 2.0, ph as f64 * m_per_px / 2.0);
        let (x0, x1, y0, y1) = (cx - hx, cx + hx, cy - hy, cy + hy);
        let mut chart = ChartBuilder::on(&plot)
            .margin_left(MARGIN.0)
            .margin_right(MARGIN.1)
            .margin_top(MARGIN.2)
            .margin_bottom(MARGIN.3)
            .x_label_area_size(LABELS.1)
            .y_label_area_size(LABELS.0)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let (aw, ah) = chart.plotting_area().dim_in_pixel();
        let frame = Frame { min: [x0, y0], m_per_px: (x1 - x0) / aw as f64, width: aw, height: ah };
        let raster = background(frame);
        if raster.len() != (aw * ah * 3) as usize {
            return Err(PlotError::Draw(format!("the map's background is not {aw} × {ah} RGB pixels")));
        }
        let fmt = |v: &f64| format!("{v:.0}");
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m, east)")
            .y_desc("y (m, north)")
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&fmt)
            .y_label_formatter(&fmt)
            .label_style(font::text(font::TICK, RGBColor(60, 60, 60)))
            .axis_desc_style(font::text(font::AXIS, BLACK))
            .draw()?;
        let picture = BitMapElement::with_owned_buffer((x0, y1), (aw, ah), raster)
            .ok_or(PlotError::Draw("the map's background does not fit its frame".into()))?;
        chart.draw_series(std::iter::once(picture))?;
        for c in &self.heat {
            let (color, opacity) = heat_color(c.weight);
            let (ax, ay) = c.min;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(ax, ay + c.side), (ax + c.side, ay)],
                color.mix(opacity).filled(),
            )))?;
        }
        for t in &self.tracks {
            chart.draw_series(segments::<DB>(&t.points, t.color, 2, |p| chart.backend_coord(p)))?;
            if let (Some(first), Some(last)) = (t.points.first(), t.points.last()) {
                chart
                    .draw_series([Circle::new(*first, 6, WHITE.filled()), Circle::new(*first, 4, t.color.filled())])?;
                chart.draw_series(std::iter::once(Circle::new(*last, 4, BLACK.filled())))?;
                let at = chart.backend_coord(last);
                plot.draw(&Text::new(t.label.clone(), (at.0 + 8, at.1 - 16), font::text(font::TICK, BLACK)))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_background_fills_the_plotting_area_in_square_pixels_and_the_track_lies_on_it() {
        let mut map = MapChart::new("area", ((-50.0, 50.0), (-20.0, 20.0)));
        map.tracks.push(Track {
            label: "UAV 0".into(),
            color: RGBColor(0, 0, 255),
            points: vec![(-40.0, 0.0), (40.0, 0.0)],
        });
        let mut seen = None;
        let image = crate::figure::render(500, 400, |area| {
            map.draw(area, |f| {
                seen = Some(f);
                [0, 160, 0].repeat((f.width * f.height) as usize)
            })
        })
        .unwrap();
        let f = seen.expect("the background was asked for");
        // Widened to square pixels: all of x in view, y more than asked.
        assert!(f.min[0] <= -50.0 && f.min[0] + f.width as f64 * f.m_per_px >= 50.0 - 1e-6, "{f:?}");
        assert!(f.height as f64 * f.m_per_px >= 40.0, "{f:?}");
        let green = image.rgb.chunks(3).filter(|p| *p == [0, 160, 0]).count();
        assert!(green as f64 > 0.9 * (f.width * f.height) as f64 - 2000.0, "background drawn: {green}");
        let blue = image.rgb.chunks(3).filter(|p| p[2] > 200 && p[0] < 50 && p[1] < 50).count();
        assert!(blue > 200, "the track: {blue}");
        let wrong = crate::figure::render(300, 300, |area| map.draw(area, |_| vec![0; 3])).unwrap_err();
        assert!(wrong.to_string().contains("background"), "{wrong}");
    }
}
