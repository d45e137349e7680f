//! The paper's figures from an experiment's runs, numbered as in the paper:
//!
//! - `fig3-areas.png`: the three operational areas over the city (its Fig. 3);
//! - `fig4-convergence.png`: J(k) of ConvCAO, mean ± std over runs, on each area (Fig. 4);
//! - `fig5-baselines.png`: ConvCAO against the semi-exhaustive search and the other baselines, per area (Fig. 5);
//! - `fig6-density.png`: where the UAVs spent their last 100 steps, over the map of each area (Fig. 6);
//! - `fig7-sizes.png`: J(k) for each swarm size over area #1, mean ± std (Fig. 7);
//! - `fig8-violin.png`: J over the last 100 steps per swarm size (Fig. 8).
//!
//! A figure whose conditions the experiment did not run is not drawn.

use super::FINAL_STEPS;
use super::report::ConditionRuns;
use anyhow::Context;
use convcao_in_process::Policy;
use convcao_launcher::outputs::pictures::city_background;
use convcao_plot::RGBColor;
use convcao_plot::chart::{Axis, LineChart, Series, header, span};
use convcao_plot::figure::{Image, panels, render};
use convcao_plot::map::{HeatCell, MapChart};
use convcao_plot::palette::{rgb, uav_color};
use convcao_plot::violin::{Group, Violins};
use convcao_proto::{OperationalArea, UavId};
use convcao_sim_server::city::City;
use convcao_sim_server::map::AREA_COLORS;
use std::path::Path;

/// What the figures call each area.
pub const AREA_NAMES: [&str; 3] = ["roundabout", "office complex", "semi-urban district"];

fn color(policy: Policy) -> RGBColor {
    match policy {
        Policy::ConvCao => RGBColor(20, 60, 170),
        Policy::ConvCaoPaper => RGBColor(60, 170, 220),
        Policy::ConvCaoDecentralised => RGBColor(40, 150, 90),
        Policy::Stay => RGBColor(120, 120, 120),
        Policy::RandomWalk => RGBColor(230, 140, 30),
        Policy::SemiExhaustive => RGBColor(200, 30, 60),
    }
}

/// The order the baselines are drawn and listed in.
const SHOWN: [Policy; 5] =
    [Policy::ConvCao, Policy::SemiExhaustive, Policy::ConvCaoPaper, Policy::RandomWalk, Policy::Stay];

/// Every figure the runs allow, written into `out`; their file names.
pub fn all(out: &Path, runs: &[ConditionRuns]) -> anyhow::Result<Vec<&'static str>> {
    let mut written = Vec::new();
    let mut save = |image: Image, name: &'static str| {
        written.push(name);
        image.save_png(&out.join(name)).with_context(|| format!("cannot draw {name}"))
    };
    let four = |area: u8, p: Policy| {
        runs.iter().find(|c| c.condition.area == area && c.condition.uavs == 4 && c.condition.policy == p)
    };
    let areas: Vec<u8> = (1..=3).filter(|a| four(*a, Policy::ConvCao).is_some()).collect();
    if !areas.is_empty() {
        save(areas_figure()?, "fig3-areas.png")?;
        let convcao: Vec<(u8, &ConditionRuns)> =
            areas.iter().map(|&a| (a, four(a, Policy::ConvCao).unwrap())).collect();
        save(render(900, 480, |area| convergence(&convcao).draw(area))?, "fig4-convergence.png")?;
        let by_area: Vec<(u8, Vec<&ConditionRuns>)> =
            areas.iter().map(|&a| (a, SHOWN.into_iter().filter_map(|p| four(a, p)).collect())).collect();
        save(baselines(&by_area)?, "fig5-baselines.png")?;
        save(density(&convcao)?, "fig6-density.png")?;
    }
    let mut sizes: Vec<&ConditionRuns> =
        runs.iter().filter(|c| c.condition.area == 1 && c.condition.policy == Policy::ConvCao).collect();
    sizes.sort_by_key(|c| c.condition.uavs);
    if sizes.len() > 1 {
        save(render(900, 480, |area| by_size(&sizes).draw(area))?, "fig7-sizes.png")?;
        save(render(900, 480, |area| violins(&sizes).draw(area))?, "fig8-violin.png")?;
    }
    if let Some(image) = comm_range(runs)? {
        save(image, "fig9-comm-range.png")?;
    }
    Ok(written)
}

/// The limited-communication figure: per area and swarm size, the decentralised swarm's mean final J (± std)
/// against the radio range, with the central swarm and the decentralised one of unlimited range on the same
/// seeds as lines across. `None` without radio-range conditions.
fn comm_range(runs: &[ConditionRuns]) -> anyhow::Result<Option<Image>> {
    let limited =
        |c: &&ConditionRuns| c.condition.policy == Policy::ConvCaoDecentralised && c.condition.comm_range_m.is_some();
    let mut panels_of: Vec<(u8, u32)> =
        runs.iter().filter(limited).map(|c| (c.condition.area, c.condition.uavs)).collect();
    panels_of.sort();
    panels_of.dedup();
    if panels_of.is_empty() {
        return Ok(None);
    }
    let image = render(900, 380 * panels_of.len().div_ceil(2) as u32, |area| {
        let cells = panels(area, panels_of.len(), 2);
        for (&(a, n), cell) in panels_of.iter().zip(&cells) {
            let here = |c: &&ConditionRuns| c.condition.area == a && c.condition.uavs == n;
            let mut points: Vec<(f64, f64, f64)> = runs
                .iter()
                .filter(here)
                .filter(limited)
                .map(|c| {
                    let (m, sd) = c.final_j();
                    (c.condition.comm_range_m.unwrap_or(0) as f64, m, sd)
                })
                .collect();
            points.sort_by(|p, q| p.0.total_cmp(&q.0));
            let (x0, x1) = (0.0, points[points.len() - 1].0 * 1.1);
            // The panel's J range, so that a few per cent show: every value drawn, ± its std.
            let drawn = runs.iter().filter(here).map(|c| c.final_j());
            let (lo, hi) = span(drawn.flat_map(|(m, sd)| [m - sd, m + sd]));
            let margin = 0.1 * (hi - lo).max(1.0);
            let title = format!("area #{a}, {n} UAVs: final J against the radio range");
            let mut chart = LineChart::new(
                title,
                Axis::new("radio range between UAVs, m", (x0, x1)),
                Axis::new("final J (mean of the last 50 steps)", ((lo - margin).max(0.0), hi + margin)),
            );
            let across = |p: Policy, label: &str, color: RGBColor| {
                let found =
                    runs.iter().filter(here).find(|c| c.condition.policy == p && c.condition.comm_range_m.is_none());
                found.map(|c| {
                    let (m, _) = c.final_j();
                    Series::line(format!("{label} ({} runs)", c.runs.len()), color, vec![(x0, m), (x1, m)])
                })
            };
            chart.series.extend(across(Policy::ConvCao, "central", color(Policy::ConvCao)));
            chart.series.extend(across(
                Policy::ConvCaoDecentralised,
                "decentralised, unlimited range",
                RGBColor(150, 150, 150),
            ));
            chart.series.push(
                Series::line(
                    "decentralised, mean ± std",
                    color(Policy::ConvCaoDecentralised),
                    points.iter().map(|p| (p.0, p.1)).collect(),
                )
                .with_band(points.iter().map(|p| (p.0, (p.1 - p.2).max(0.0), p.1 + p.2)).collect(), 0.15)
                .with_dots(4),
            );
            chart.draw(cell)?;
        }
        Ok(())
    })?;
    Ok(Some(image))
}

/// A condition's mean J(k) as a line, with its ± std band when `band`.
fn curve(label: String, c: &ConditionRuns, color: RGBColor, band: bool) -> Series {
    let stats = c.band();
    let line = Series::line(label, color, stats.iter().enumerate().map(|(k, (m, _))| (k as f64, *m)).collect());
    if !band {
        return line;
    }
    let band = stats.iter().enumerate().map(|(k, (m, s))| (k as f64, (m - s).max(0.0), m + s)).collect();
    line.with_band(band, 0.15)
}

fn steps_axis(shown: &[&ConditionRuns]) -> Axis {
    let steps = shown.iter().map(|c| c.band().len()).max().unwrap_or(2).max(2);
    Axis::new("step k", (0.0, (steps - 1) as f64))
}

fn j_axis(shown: &[&ConditionRuns], bands: bool) -> Axis {
    let top = shown.iter().flat_map(|c| c.band()).map(|(m, s)| if bands { m + s } else { m });
    Axis::from_zero("J (unique-object score)", top)
}

/// Fig. 4: ConvCAO's mean J(k) ± std on each area.
fn convergence(convcao: &[(u8, &ConditionRuns)]) -> LineChart {
    let shown: Vec<&ConditionRuns> = convcao.iter().map(|(_, c)| *c).collect();
    let mut chart = LineChart::new(
        "ConvCAO on the three areas: J(k), mean ± std over runs (4 UAVs)",
        steps_axis(&shown),
        j_axis(&shown, true),
    );
    for (area, c) in convcao {
        let label = format!("area #{area}, {} ({} runs)", AREA_NAMES[*area as usize - 1], c.runs.len());
        chart.series.push(curve(label, c, rgb(AREA_COLORS[*area as usize - 1]), true));
    }
    chart
}

/// Fig. 5: per area, ConvCAO (± std) against each baseline (means); the legend in the fourth cell.
fn baselines(by_area: &[(u8, Vec<&ConditionRuns>)]) -> anyhow::Result<Image> {
    let top = by_area.iter().flat_map(|(_, shown)| shown.iter().flat_map(|c| c.band())).map(|(m, s)| m + s);
    let (_, hi) = span(top);
    let image = render(900, 760, |area| {
        let cells = panels(area, 4, 2);
        for ((a, shown), cell) in by_area.iter().zip(&cells) {
            let title = format!("area #{a}, {}", AREA_NAMES[*a as usize - 1]);
            let mut chart =
                LineChart::new(title, steps_axis(shown), Axis::new("J (unique-object score)", (0.0, hi * 1.05)));
            for c in shown {
                let band = c.condition.policy == Policy::ConvCao;
                chart.series.push(curve(String::new(), c, color(c.condition.policy), band).unlabelled());
            }
            chart.draw(cell)?;
        }
        // The legend, once, in the last cell: which policy each colour is, and its runs on each area.
        let entries: Vec<_> = SHOWN
            .into_iter()
            .filter_map(|p| {
                let runs: Vec<String> = by_area
                    .iter()
                    .map(|(_, shown)| {
                        shown.iter().find(|c| c.condition.policy == p).map_or(0, |c| c.runs.len()).to_string()
                    })
                    .collect();
                if runs.iter().all(|n| n == "0") {
                    return None;
                }
                let what = if p == Policy::ConvCao { "mean ± std" } else { "mean" };
                let label = format!("{}, {what} (runs: {})", p.label(), runs.join(" / "));
                Some(convcao_plot::chart::line_entry(label, color(p)))
            })
            .collect();
        header(&cells[cells.len() - 1], "4 UAVs (runs on area #1 / #2 / #3)", &entries)?;
        Ok(())
    })?;
    Ok(image)
}

/// The whole city of seed 0 and each area's neighbourhood, every area outlined in its colour (Fig. 3).
fn areas_figure() -> anyhow::Result<Image> {
    let city = City::generate(0);
    let areas: Vec<OperationalArea> = (1..=3).map(|a| convcao_proto::paper_area(a).expect("areas 1-3")).collect();
    let image = render(900, 900, |area| {
        let cells = panels(area, 4, 2);
        for (i, (shape, cell)) in areas.iter().zip(&cells).enumerate() {
            let title = format!("area #{}, {}: {:.0} m²", i + 1, AREA_NAMES[i], shape.area_m2());
            MapChart::new(title, around(shape, 25.0)).draw(cell, |f| city_background(&city, &areas, f))?;
        }
        let half = convcao_sim_server::city::HALF_EXTENT_M + 20.0;
        MapChart::new("the city of seed 0 with the three areas", ((-half, half), (-half, half)))
            .draw(&cells[3], |f| city_background(&city, &areas, f))?;
        Ok(())
    })?;
    Ok(image)
}

/// An area's bounding box widened by `margin` metres.
fn around(shape: &OperationalArea, margin: f64) -> ((f64, f64), (f64, f64)) {
    let (lo, hi) = shape.bounding_box();
    ((lo[0] - margin, hi[0] + margin), (lo[1] - margin, hi[1] + margin))
}

/// Fig. 6: where every UAV was over each run's last 100 steps, in 4 m cells over the map of the area (the city
/// of seed 0: the road grid and the areas are the same in every city, the buildings are not).
fn density(convcao: &[(u8, &ConditionRuns)]) -> anyhow::Result<Image> {
    const CELL_M: f64 = 4.0;
    let city = City::generate(0);
    let image = render(900, 900, |area| {
        let cells = panels(area, convcao.len(), 2);
        for ((a, runs), cell) in convcao.iter().zip(&cells) {
            let shape: OperationalArea = convcao_proto::paper_area(*a).expect("areas 1-3");
            let mut counts = std::collections::BTreeMap::<(i64, i64), u32>::new();
            for (x, y) in runs.runs.iter().flat_map(|r| &r.late_poses) {
                *counts.entry(((x / CELL_M).floor() as i64, (y / CELL_M).floor() as i64)).or_default() += 1;
            }
            let peak = counts.values().copied().max().unwrap_or(1).max(1) as f64;
            let title = format!("area #{a}: the UAVs' last 100 poses, {} runs", runs.runs.len());
            let mut map = MapChart::new(title, around(&shape, 20.0));
            map.heat = counts
                .iter()
                .map(|(&(i, j), &n)| HeatCell {
                    min: (i as f64 * CELL_M, j as f64 * CELL_M),
                    side: CELL_M,
                    weight: (n as f64 / peak).sqrt(),
                })
                .collect();
            map.heat_label = Some(format!("the UAVs' poses in a {CELL_M:.0} m cell, few to most"));
            let mut outlines = vec![OperationalArea::Circle { center: [1e9, 1e9], radius: 1.0 }; 3];
            outlines[*a as usize - 1] = shape;
            map.draw(cell, |f| faded(city_background(&city, &outlines, f)))?;
        }
        Ok(())
    })?;
    Ok(image)
}

/// The map faded towards white, so that the heat over it reads.
fn faded(mut rgb: Vec<u8>) -> Vec<u8> {
    for v in rgb.iter_mut() {
        *v = (*v as f64 * 0.45 + 255.0 * 0.55) as u8;
    }
    rgb
}

/// Fig. 7: J(k) over area #1 per swarm size, mean ± std.
fn by_size(sizes: &[&ConditionRuns]) -> LineChart {
    let mut chart = LineChart::new(
        "ConvCAO over area #1 by swarm size: J(k), mean ± std over runs",
        steps_axis(sizes),
        j_axis(sizes, true),
    );
    for (i, c) in sizes.iter().enumerate() {
        let label = format!("{} UAVs ({} runs)", c.condition.uavs, c.runs.len());
        chart.series.push(curve(label, c, rgb(uav_color(UavId(i as u32))), true));
    }
    chart
}

/// Fig. 8: J over the last 100 steps of every run, one violin per swarm size.
fn violins(sizes: &[&ConditionRuns]) -> Violins {
    let tail = |c: &ConditionRuns| -> Vec<f64> {
        c.runs.iter().flat_map(|r| r.j[r.j.len().saturating_sub(2 * FINAL_STEPS)..].to_vec()).collect()
    };
    const NAMES: [&str; 8] = ["1 UAV", "2 UAVs", "3 UAVs", "4 UAVs", "5 UAVs", "6 UAVs", "7 UAVs", "8 UAVs"];
    Violins {
        title: "ConvCAO over area #1: J over each run's last 100 steps, by swarm size".into(),
        x_label: "swarm size".into(),
        y_label: "J (unique-object score)".into(),
        groups: sizes
            .iter()
            .enumerate()
            .map(|(i, c)| Group {
                name: NAMES.get(c.condition.uavs as usize - 1).copied().unwrap_or("many UAVs"),
                color: rgb(uav_color(UavId(i as u32))),
                values: tail(c),
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::Condition;
    use crate::experiment::report::RunSummary;

    /// `runs` runs of a condition whose J is `j` throughout, ± `spread` across seeds.
    fn flat(policy: Policy, area: u8, uavs: u32, range: Option<u32>, j: f64) -> ConditionRuns {
        let condition = Condition { comm_range_m: range, ..Condition::new(policy, area, uavs, 200, (0..5).collect()) };
        let runs = (0..5).map(|s| RunSummary::from_j(s, vec![j + s as f64 - 2.0; 200])).collect();
        ConditionRuns { condition, runs }
    }

    #[test]
    fn the_comm_range_figure_has_a_panel_per_area_and_size_and_only_with_ranges_flown() {
        let mut runs = vec![flat(Policy::ConvCao, 1, 4, None, 80.0)];
        assert!(comm_range(&runs).unwrap().is_none(), "no radio range flown, no figure");
        runs.clear();
        for (area, uavs) in [(1, 4), (1, 8), (2, 4), (2, 8)] {
            runs.push(flat(Policy::ConvCao, area, uavs, None, 80.0 + area as f64 * 20.0));
            runs.push(flat(Policy::ConvCaoDecentralised, area, uavs, None, 79.0 + area as f64 * 20.0));
            for (r, loss) in [(160, 1.0), (80, 2.0), (40, 6.0), (20, 15.0)] {
                runs.push(flat(Policy::ConvCaoDecentralised, area, uavs, Some(r), 80.0 + area as f64 * 20.0 - loss));
            }
        }
        let image = comm_range(&runs).unwrap().expect("a figure");
        let path = std::env::temp_dir().join(format!("convcao-comm-range-{}.png", std::process::id()));
        image.save_png(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        if std::env::var_os("CONVCAO_KEEP_FIGURE").is_none() {
            let _ = std::fs::remove_file(&path);
        }
        assert!(bytes.starts_with(b"\x89PNG"));
        // Two rows of two panels.
        assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 760, "height");
    }
}
