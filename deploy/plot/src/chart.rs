//! A chart of lines over two numeric axes: series with an optional ± band, dots, vertical marks and notes, and a
//! legend in a strip of its own under the title, so that it never covers the data.

use crate::figure::PlotResult;
use crate::font;
use plotters::coord::Shift;
use plotters::prelude::*;

/// How an axis labels its ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Ticks {
    /// Plain numbers.
    #[default]
    Numbers,
    /// The axis holds log₂ of the value: ticks at whole numbers, labelled 2, 4, 8, ….
    PowersOfTwo,
}

/// One axis: what it shows (with its unit), its range and its ticks.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub label: String,
    pub range: (f64, f64),
    pub ticks: Ticks,
}

impl Axis {
    pub fn new(label: impl Into<String>, range: (f64, f64)) -> Self {
        Self { label: label.into(), range, ticks: Ticks::Numbers }
    }

    pub fn ticks(self, ticks: Ticks) -> Self {
        Self { ticks, ..self }
    }

    /// From 0 (or below, for data that goes there) to a little above the highest value.
    pub fn from_zero(label: impl Into<String>, values: impl IntoIterator<Item = f64>) -> Self {
        let (lo, hi) = span(values);
        Self::new(label, (lo.min(0.0), if hi > 0.0 { hi * 1.05 } else { 1.0 }))
    }

    fn labels(&self) -> usize {
        match self.ticks {
            Ticks::Numbers => 8,
            Ticks::PowersOfTwo => (self.range.1 - self.range.0).ceil().max(1.0) as usize + 1,
        }
    }

    fn format(&self, v: f64) -> String {
        let whole = (v - v.round()).abs() < 1e-9;
        match self.ticks {
            Ticks::Numbers => number(v, self.range.1 - self.range.0),
            Ticks::PowersOfTwo if whole => format!("{}", 2f64.powf(v.round())),
            Ticks::PowersOfTwo => String::new(),
        }
    }
}

/// The least and greatest of `values` (finite ones only); (0, 1) for none.
pub fn span(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi { (0.0, 1.0) } else { (lo, hi) }
}

/// A tick label with as many decimals as the axis's extent needs.
fn number(v: f64, extent: f64) -> String {
    let decimals = if extent >= 10.0 {
        0
    } else if extent >= 1.0 {
        1
    } else {
        2
    };
    let s = format!("{v:.decimals$}");
    // "-0" reads as a sign error.
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// A line through `points`, `width` pixels wide, as separate segments: plotters joins the segments of one wide
/// polyline with unbounded mitres, so a track that turns back on itself (a UAV stepping to and fro) would draw
/// a spike far off the chart. Segments that cover no pixel are left out.
pub fn segments<DB: DrawingBackend>(
    points: &[(f64, f64)],
    color: RGBColor,
    width: u32,
    pixel: impl Fn(&(f64, f64)) -> (i32, i32),
) -> Vec<PathElement<(f64, f64)>> {
    let style = color.stroke_width(width);
    if width <= 1 {
        return vec![PathElement::new(points.to_vec(), style)];
    }
    points
        .windows(2)
        .filter(|w| pixel(&w[0]) != pixel(&w[1]))
        .map(|w| PathElement::new(vec![w[0], w[1]], style))
        .collect()
}

/// One series: a line through its points, and optionally its ± band and a dot at each point.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Its legend entry; `None` keeps it out of the legend.
    pub label: Option<String>,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
    /// `(x, low, high)` around the line, filled.
    pub band: Option<Vec<(f64, f64, f64)>>,
    /// The band's opacity.
    pub band_opacity: f64,
    /// Pixels; 0 draws no line.
    pub line_width: u32,
    /// Dots of this radius at the points (0: none).
    pub dots: u32,
}

impl Series {
    pub fn line(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self { label: Some(label.into()), color, points, band: None, band_opacity: 0.18, line_width: 2, dots: 0 }
    }

    pub fn unlabelled(self) -> Self {
        Self { label: None, ..self }
    }

    pub fn width(self, line_width: u32) -> Self {
        Self { line_width, ..self }
    }

    pub fn with_band(self, band: Vec<(f64, f64, f64)>, opacity: f64) -> Self {
        Self { band: Some(band), band_opacity: opacity, ..self }
    }

    pub fn with_dots(self, radius: u32) -> Self {
        Self { dots: radius, ..self }
    }

    /// Points only, no line.
    pub fn dots(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>, radius: u32) -> Self {
        Self { line_width: 0, dots: radius, ..Self::line(label, color, points) }
    }

    /// A filled band only (a stacked share, say), no line.
    pub fn band(label: impl Into<String>, color: RGBColor, band: Vec<(f64, f64, f64)>, opacity: f64) -> Self {
        Self { line_width: 0, ..Self::line(label, color, Vec::new()).with_band(band, opacity) }
    }
}

/// A vertical line across the chart at `x` (a member joined, say), in the legend under its label once.
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    pub x: f64,
    pub color: RGBColor,
    pub label: String,
}

/// A text at a point of the chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    pub at: (f64, f64),
    pub text: String,
    pub color: RGBColor,
}

/// What a legend entry shows beside its label.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Swatch {
    Line(RGBColor, u32),
    Fill(RGBColor, f64),
    Dot(RGBColor),
}

/// The margins and label areas every chart of the project shares, around the plot under its header.
pub(crate) fn frame<'a, 'b, DB: DrawingBackend>(plot: &'a DrawingArea<DB, Shift>) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(plot);
    builder.margin_left(8).margin_right(22).margin_top(6).margin_bottom(6).x_label_area_size(44).y_label_area_size(62);
    builder
}

/// A chart: title, axes, series (drawn bands first, then lines, in order), marks and notes.
#[derive(Debug, Clone, PartialEq)]
pub struct LineChart {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series>,
    pub marks: Vec<Mark>,
    pub notes: Vec<Note>,
}

impl LineChart {
    pub fn new(title: impl Into<String>, x: Axis, y: Axis) -> Self {
        Self { title: title.into(), x, y, series: Vec::new(), marks: Vec::new(), notes: Vec::new() }
    }

    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    fn legend(&self) -> Vec<(String, Swatch)> {
        let mut entries: Vec<(String, Swatch)> = Vec::new();
        for s in &self.series {
            let Some(label) = &s.label else { continue };
            let swatch = match (s.line_width, &s.band, s.dots) {
                (0, Some(_), _) => Swatch::Fill(s.color, s.band_opacity.max(0.5)),
                (0, None, _) => Swatch::Dot(s.color),
                (w, _, _) => Swatch::Line(s.color, w.max(2)),
            };
            entries.push((label.clone(), swatch));
        }
        for m in &self.marks {
            if !entries.iter().any(|(l, _)| *l == m.label) {
                entries.push((m.label.clone(), Swatch::Line(m.color, 1)));
            }
        }
        entries
    }

    /// Draws the chart over the whole of `area`.
    pub fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> PlotResult {
        let plot = header(area, &self.title, &self.legend())?;
        let (x0, x1) = self.x.range;
        let (y0, y1) = self.y.range;
        let mut chart = frame(&plot).build_cartesian_2d(x0..x1.max(x0 + 1e-9), y0..y1.max(y0 + 1e-9))?;
        let (x_fmt, y_fmt) = (|v: &f64| self.x.format(*v), |v: &f64| self.y.format(*v));
        chart
            .configure_mesh()
            .x_desc(self.x.label.as_str())
            .y_desc(self.y.label.as_str())
            .x_labels(self.x.labels())
            .y_labels(self.y.labels())
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style(font::text(font::TICK, RGBColor(60, 60, 60)))
            .axis_desc_style(font::text(font::AXIS, BLACK))
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(TRANSPARENT)
            .axis_style(RGBColor(90, 90, 90))
            .draw()?;
        for s in &self.series {
            if let Some(band) = &s.band
                && !band.is_empty()
            {
                let outline: Vec<(f64, f64)> = band
                    .iter()
                    .map(|&(x, lo, _)| (x, lo))
                    .chain(band.iter().rev().map(|&(x, _, hi)| (x, hi)))
                    .collect();
                chart.draw_series(std::iter::once(Polygon::new(outline, s.color.mix(s.band_opacity).filled())))?;
            }
        }
        for m in &self.marks {
            chart.draw_series(LineSeries::new([(m.x, y0), (m.x, y1)], m.color.stroke_width(1)))?;
        }
        for s in &self.series {
            if s.line_width > 0 && s.points.len() > 1 {
                let pixel = |p: &(f64, f64)| chart.backend_coord(p);
                chart.draw_series(segments::<DB>(&s.points, s.color, s.line_width, pixel))?;
            }
            if s.dots > 0 {
                chart.draw_series(s.points.iter().map(|p| Circle::new(*p, s.dots, s.color.filled())))?;
            }
        }
        for n in &self.notes {
            chart.draw_series(std::iter::once(Text::new(n.text.clone(), n.at, font::text(font::TICK, n.color))))?;
        }
        Ok(())
    }
}

/// The title and, below it, the legend's strip (entries left to right, wrapped into rows); returns the area
/// left for the chart.
pub fn header<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    entries: &[(String, Swatch)],
) -> PlotResult<DrawingArea<DB, Shift>> {
    let (width, _) = area.dim_in_pixel();
    let title_h = if title.is_empty() { 4 } else { font::TITLE + 12 };
    let legend_font = font::text(font::TICK, BLACK);
    // Lay the entries out in rows of the panel's width.
    let (swatch_w, gap, row_h, left) = (26i32, 18i32, font::TICK as i32 + 8, 70i32);
    let mut rows: Vec<Vec<(i32, &(String, Swatch))>> = vec![Vec::new()];
    let mut x = left;
    for e in entries {
        let (w, _) = area.estimate_text_size(&e.0, &legend_font)?;
        let need = swatch_w + 6 + w as i32;
        if x + need > width as i32 - 10 && x > left {
            rows.push(Vec::new());
            x = left;
        }
        rows.last_mut().expect("a row").push((x, e));
        x += need + gap;
    }
    let legend_h = if entries.is_empty() { 0 } else { rows.len() as i32 * row_h + 4 };
    let (top, rest) = area.split_vertically(title_h as i32 + legend_h);
    if !title.is_empty() {
        top.draw(&Text::new(title.to_string(), (left, 8), font::text(font::TITLE, BLACK)))?;
    }
    for (r, row) in rows.iter().enumerate() {
        let y = title_h as i32 + r as i32 * row_h + row_h / 2;
        for (x, (label, swatch)) in row {
            match *swatch {
                Swatch::Line(c, w) => {
                    top.draw(&PathElement::new(vec![(*x, y), (*x + swatch_w, y)], c.stroke_width(w)))?
                }
                Swatch::Fill(c, a) => {
                    top.draw(&Rectangle::new([(*x, y - 6), (*x + swatch_w, y + 6)], c.mix(a).filled()))?
                }
                Swatch::Dot(c) => top.draw(&Circle::new((*x + swatch_w / 2, y), 4, c.filled()))?,
            }
            top.draw(&Text::new(
                label.clone(),
                (*x + swatch_w + 6, y - font::TICK as i32 / 2 - 1),
                legend_font.clone(),
            ))?;
        }
    }
    Ok(rest)
}

/// A legend entry for a figure's own legend (see [`header`]): a filled swatch.
pub fn fill_entry(label: impl Into<String>, color: RGBColor) -> (String, Swatch) {
    (label.into(), Swatch::Fill(color, 0.6))
}

/// A legend entry: a line of the colour.
pub fn line_entry(label: impl Into<String>, color: RGBColor) -> (String, Swatch) {
    (label.into(), Swatch::Line(color, 2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figure::render;

    fn chart() -> LineChart {
        let rising: Vec<(f64, f64)> = (0..50).map(|k| (k as f64, 10.0 + k as f64)).collect();
        let band = rising.iter().map(|&(x, y)| (x, y - 3.0, y + 3.0)).collect();
        LineChart::new("J(k)", Axis::new("step k", (0.0, 49.0)), Axis::from_zero("J", [0.0, 62.0]))
            .series(Series::line("ConvCAO", RGBColor(20, 60, 170), rising).with_band(band, 0.2))
    }

    #[test]
    fn the_line_and_its_band_are_drawn_inside_the_axes_and_the_legend_above_them() {
        let image = render(600, 400, |area| chart().draw(area)).unwrap();
        // The line's colour, or a blend of it with white at its anti-aliased edge (not the light band).
        let blue = |p: [u8; 3]| p[2] > 150 && p[0] < 120 && p[1] < 140;
        let rows_with_line: Vec<u32> = (0..400).filter(|&y| (60..560).any(|x| blue(image.pixel(x, y)))).collect();
        // The legend's swatch sits in the strip under the title; the line below it, rising to the right.
        let legend_row = *rows_with_line.first().expect("the legend's swatch");
        assert!(legend_row < 60, "legend at row {legend_row}");
        let line_rows: Vec<u32> = rows_with_line.iter().copied().filter(|&y| y > 70).collect();
        assert!(line_rows.len() > 100, "the rising line spans many rows: {}", line_rows.len());
        let left = (70..560).find(|&x| (80..380).any(|y| blue(image.pixel(x, y)))).unwrap();
        let right = (70..590).rev().find(|&x| (80..380).any(|y| blue(image.pixel(x, y)))).unwrap();
        let row_at = |x: u32| (80..380).find(|&y| blue(image.pixel(x, y))).unwrap();
        assert!(row_at(left) > row_at(right), "J rises: higher on the right ({} vs {})", row_at(left), row_at(right));
        // The band, lighter, around the line.
        let light = (0..400).any(|y| {
            let p = image.pixel(300, y);
            p[2] > 200 && p[0] > 180 && p[0] < 250
        });
        assert!(light, "no band at x = 300");
    }

    #[test]
    fn a_line_through_repeated_points_stays_inside_the_chart() {
        // A track that turns back on itself, and holds its pose, drawn 3 pixels wide: nothing may land outside
        // the plotting area.
        let held = vec![(10.0, 10.0), (20.0, 20.0), (10.5, 10.2), (20.0, 20.0), (20.0001, 20.0), (30.0, 25.0)];
        let chart = LineChart::new("", Axis::new("x", (0.0, 40.0)), Axis::new("y", (0.0, 40.0)))
            .series(Series::line("held", RGBColor(255, 0, 0), held).width(3).unlabelled());
        let image = render(400, 300, |area| chart.draw(area)).unwrap();
        let red_top = (0..300).find(|&y| (0..400).any(|x| image.pixel(x, y) == [255, 0, 0]));
        assert!(red_top.is_some_and(|y| y > 20), "red above the chart: {red_top:?}");
    }

    #[test]
    fn ticks_read_as_numbers_or_powers_of_two() {
        assert_eq!(Axis::new("", (0.0, 200.0)).format(150.0), "150");
        assert_eq!(Axis::new("", (0.0, 1.5)).format(0.25), "0.2");
        assert_eq!(Axis::new("", (0.0, 0.5)).format(0.25), "0.25");
        assert_eq!(Axis::new("", (-1.0, 1.0)).format(-0.0001), "0.0");
        let log = Axis::new("UAVs", (1.0, 6.0)).ticks(Ticks::PowersOfTwo);
        assert_eq!((log.format(3.0), log.format(3.5)), ("8".to_string(), String::new()));
    }

    #[test]
    fn a_chart_also_draws_as_svg_with_its_text() {
        let svg = crate::figure::svg(600, 300, |area| chart().draw(area)).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("ConvCAO") && svg.contains("step k"), "{}", &svg[..200]);
    }
}
