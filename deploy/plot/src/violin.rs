//! Violins: for each group of samples, their density (a Gaussian kernel estimate, Silverman's bandwidth) drawn
//! symmetrically about the group's place on the x axis, with the quartiles as a bar and the median as a dot.

use crate::chart::{Axis, fill_entry, header, span};
use crate::figure::{PlotError, PlotResult};
use crate::font;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One violin.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    pub name: &'static str,
    pub color: RGBColor,
    pub values: Vec<f64>,
}

/// Violins side by side over a value axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Violins {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub groups: Vec<Group>,
}

/// Silverman's rule-of-thumb bandwidth of `values`; a floor of `floor` keeps identical samples drawable.
fn bandwidth(values: &[f64], floor: f64) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    (1.06 * sd * n.powf(-0.2)).max(floor)
}

/// The density of `values` at `at` points spread over `(lo, hi)`; the points and the densities.
fn density(values: &[f64], lo: f64, hi: f64, at: usize) -> Vec<(f64, f64)> {
    let n = values.len() as f64;
    let h = bandwidth(values, 1e-3 * (hi - lo).abs().max(1.0));
    (0..at)
        .map(|i| {
            let y = lo + (hi - lo) * i as f64 / (at - 1) as f64;
            let d = values.iter().map(|v| (-0.5 * ((y - v) / h).powi(2)).exp()).sum::<f64>()
                / (n * h * (2.0 * std::f64::consts::PI).sqrt());
            (y, d)
        })
        .collect()
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    let at = (sorted.len() - 1) as f64 * q;
    let (i, f) = (at.floor() as usize, at - at.floor());
    sorted[i] + (sorted[(i + 1).min(sorted.len() - 1)] - sorted[i]) * f
}

impl Violins {
    pub fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> PlotResult {
        if self.groups.iter().any(|g| g.values.is_empty()) || self.groups.is_empty() {
            return Err(PlotError::Empty("a violin without samples"));
        }
        // Each violin ends a bandwidth beyond its own samples; the axis holds them all.
        let (all_lo, all_hi) = span(self.groups.iter().flat_map(|g| g.values.iter().copied()));
        let floor = 1e-3 * (all_hi - all_lo).max(1.0);
        let ends: Vec<(f64, f64)> = self
            .groups
            .iter()
            .map(|g| {
                let (g_lo, g_hi) = span(g.values.iter().copied());
                let h = bandwidth(&g.values, floor);
                (g_lo - h, g_hi + h)
            })
            .collect();
        let (lo, hi) = (span(ends.iter().map(|e| e.0)).0, span(ends.iter().map(|e| e.1)).1);
        let pad = (hi - lo).max(1.0) * 0.03;
        let (lo, hi) = ((lo - pad).max(0.0), hi + pad);
        let names: Vec<&str> = self.groups.iter().map(|g| g.name).collect();
        let x = Axis::new(self.x_label.clone(), (0.5, self.groups.len() as f64 + 0.5));
        let y = Axis::new(self.y_label.clone(), (lo, hi));
        let legend: Vec<_> = self.groups.iter().map(|g| fill_entry(g.name, g.color)).collect();
        let plot = header(area, &self.title, &legend)?;
        let mut chart = crate::chart::frame(&plot).build_cartesian_2d(x.range.0..x.range.1, y.range.0..y.range.1)?;
        let (x_fmt, y_fmt) = (|v: &f64| x_name(&names, *v), |v: &f64| format!("{v:.0}"));
        chart
            .configure_mesh()
            .x_desc(x.label.as_str())
            .y_desc(y.label.as_str())
            .x_labels(self.groups.len() + 1)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style(font::text(font::TICK, RGBColor(60, 60, 60)))
            .axis_desc_style(font::text(font::AXIS, BLACK))
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(TRANSPARENT)
            .disable_x_mesh()
            .draw()?;
        for (i, g) in self.groups.iter().enumerate() {
            let centre = i as f64 + 1.0;
            let (from, to) = ends[i];
            let curve = density(&g.values, from.max(lo), to.min(hi), 120);
            let peak = curve.iter().map(|p| p.1).fold(0.0, f64::max).max(1e-12);
            let half = |d: f64| 0.4 * d / peak;
            let outline: Vec<(f64, f64)> = curve
                .iter()
                .map(|&(v, d)| (centre - half(d), v))
                .chain(curve.iter().rev().map(|&(v, d)| (centre + half(d), v)))
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(outline.clone(), g.color.mix(0.45).filled())))?;
            chart.draw_series(std::iter::once(PathElement::new(outline, g.color.stroke_width(1))))?;
            let mut sorted = g.values.clone();
            sorted.sort_by(f64::total_cmp);
            let (q1, q2, q3) = (quantile(&sorted, 0.25), quantile(&sorted, 0.5), quantile(&sorted, 0.75));
            chart.draw_series(std::iter::once(Rectangle::new(
                [(centre - 0.03, q1), (centre + 0.03, q3)],
                RGBColor(40, 40, 40).filled(),
            )))?;
            chart.draw_series(std::iter::once(Circle::new((centre, q2), 4, WHITE.filled())))?;
        }
        Ok(())
    }
}

fn x_name(names: &[&str], v: f64) -> String {
    let i = v.round();
    if (v - i).abs() > 1e-9 || i < 1.0 {
        return String::new();
    }
    names.get(i as usize - 1).map_or(String::new(), |n| n.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_density_integrates_to_one_and_peaks_at_the_samples() {
        let values: Vec<f64> = (0..200).map(|i| 50.0 + (i % 7) as f64).collect();
        let d = density(&values, 0.0, 100.0, 1001);
        let integral: f64 = d.windows(2).map(|w| (w[1].0 - w[0].0) * (w[0].1 + w[1].1) / 2.0).sum();
        assert!((integral - 1.0).abs() < 0.01, "{integral}");
        let peak = d.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap().0;
        assert!((50.0..=56.0).contains(&peak), "{peak}");
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.5), 3.0);
        assert_eq!(quantile(&[1.0, 2.0], 0.25), 1.25);
    }

    #[test]
    fn each_group_is_drawn_at_its_place_and_an_empty_one_is_refused() {
        let violins = Violins {
            title: "J".into(),
            x_label: "swarm size".into(),
            y_label: "J".into(),
            groups: vec![
                Group { name: "2 UAVs", color: RGBColor(230, 25, 75), values: vec![30.0, 35.0, 40.0, 38.0] },
                Group { name: "4 UAVs", color: RGBColor(0, 130, 200), values: vec![70.0, 75.0, 80.0, 78.0] },
            ],
        };
        let image = crate::figure::render(500, 360, |a| violins.draw(a)).unwrap();
        let reddish = |x: u32| {
            (80..350).any(|y| {
                let p = image.pixel(x, y);
                p[0] > 200 && p[1] < 190 && p[2] < 190
            })
        };
        let bluish = |x: u32| {
            (80..350).any(|y| {
                let p = image.pixel(x, y);
                p[2] > 180 && p[0] < 170
            })
        };
        // The plot spans about x = 70..478: the first violin in its left half, the second in its right.
        assert!((120..260).any(reddish) && !(300..470).any(reddish));
        assert!((300..470).any(bluish));
        let empty = Violins { groups: vec![Group { name: "x", color: BLACK, values: vec![] }], ..violins };
        assert!(crate::figure::render(100, 100, |a| empty.draw(a)).is_err());
    }
}
