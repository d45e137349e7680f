//! The paper's figures from an experiment's runs:
//!
//! - `fig3-areas.png`: J(k) of ConvCAO, mean ± std over runs, on areas #1–#3 (the paper's Fig. 3);
//! - `fig4-baselines.png`: ConvCAO against stay, random walk and semi-exhaustive, per area (Fig. 4);
//! - `fig5-density.png`: where the UAVs spent their last 100 steps, over the map of each area (Fig. 5);
//! - `fig6-sizes.png`: J(k) for each swarm size over area #1 (Fig. 6);
//! - `fig7-violin.png`: J over the last 100 steps per swarm size (Fig. 7).
//!
//! A figure whose conditions the experiment did not run is not drawn.

use super::FINAL_STEPS;
use super::report::ConditionRuns;
use anyhow::Context;
use convcao_in_process::Policy;
use convcao_plot::chart::{Chart, grid};
use convcao_plot::palette::uav_color;
use convcao_proto::{OperationalArea, UavId};
use convcao_sim_server::city::City;
use convcao_sim_server::image_io::Canvas;
use convcao_sim_server::map::{self, MapFrame};
use std::path::Path;

fn color(policy: Policy) -> [u8; 3] {
    match policy {
        Policy::ConvCao => [20, 60, 170],
        Policy::ConvCaoPaper => [60, 170, 220],
        Policy::Stay => [120, 120, 120],
        Policy::RandomWalk => [230, 140, 30],
        Policy::SemiExhaustive => [200, 30, 60],
    }
}

/// Every figure the runs allow, written into `out`.
pub fn all(out: &Path, runs: &[ConditionRuns]) -> anyhow::Result<()> {
    let save = |c: Canvas, name: &str| c.save_png(&out.join(name)).with_context(|| format!("cannot write {name}"));
    let four = |area: u8, p: Policy| {
        runs.iter().find(|c| c.condition.area == area && c.condition.uavs == 4 && c.condition.policy == p)
    };
    let areas: Vec<u8> = (1..=3).filter(|a| four(*a, Policy::ConvCao).is_some()).collect();
    if !areas.is_empty() {
        let panels = areas
            .iter()
            .map(|&a| curves(&format!("AREA {a}: CONVCAO, MEAN +- STD"), &[four(a, Policy::ConvCao).unwrap()], true))
            .collect();
        save(grid(panels, 3), "fig3-areas.png")?;
        let panels = areas
            .iter()
            .map(|&a| {
                let shown: Vec<&ConditionRuns> =
                    [Policy::ConvCao, Policy::SemiExhaustive, Policy::ConvCaoPaper, Policy::RandomWalk, Policy::Stay]
                        .into_iter()
                        .filter_map(|p| four(a, p))
                        .collect();
                curves(&format!("AREA {a}: CONVCAO AND BASELINES"), &shown, false)
            })
            .collect();
        save(grid(panels, 3), "fig4-baselines.png")?;
        let panels = areas.iter().map(|&a| density(a, four(a, Policy::ConvCao).unwrap())).collect();
        save(grid(panels, 3), "fig5-density.png")?;
    }
    let mut sizes: Vec<&ConditionRuns> =
        runs.iter().filter(|c| c.condition.area == 1 && c.condition.policy == Policy::ConvCao).collect();
    sizes.sort_by_key(|c| c.condition.uavs);
    if sizes.len() > 1 {
        save(curves("AREA 1: CONVCAO BY SWARM SIZE", &sizes, false), "fig6-sizes.png")?;
        save(violins(&sizes), "fig7-violin.png")?;
    }
    Ok(())
}

/// Mean J(k) of each condition (with its ± std band when `bands`, else for the first only), legend by
/// policy or swarm size.
fn curves(title: &str, shown: &[&ConditionRuns], bands: bool) -> Canvas {
    let steps = shown.iter().map(|c| c.band().len()).max().unwrap_or(1).max(2);
    // Head room for the legend above the curves.
    let top = shown.iter().flat_map(|c| c.band()).map(|(m, s)| m + s).fold(1.0, f64::max) * 1.3;
    let mut chart = Chart::new(620, 380, title, "STEP K", "J", (0.0, (steps - 1) as f64), (0.0, top), true);
    let by_size = shown.windows(2).any(|w| w[0].condition.uavs != w[1].condition.uavs);
    let pick =
        |i: usize, c: &ConditionRuns| if by_size { uav_color(UavId(i as u32)) } else { color(c.condition.policy) };
    for (i, c) in shown.iter().enumerate() {
        let band = c.band();
        if bands || i == 0 {
            let pts: Vec<(f64, f64, f64)> =
                band.iter().enumerate().map(|(k, (m, s))| (k as f64, (m - s).max(0.0), m + s)).collect();
            chart.band(&pts, pick(i, c), 0.18);
        }
    }
    for (i, c) in shown.iter().enumerate() {
        let pts: Vec<(f64, f64)> = c.band().iter().enumerate().map(|(k, (m, _))| (k as f64, *m)).collect();
        chart.line(&pts, pick(i, c), 2);
    }
    let names: Vec<String> = shown
        .iter()
        .map(|c| {
            let who =
                if by_size { format!("{} UAVS", c.condition.uavs) } else { c.condition.policy.label().to_uppercase() };
            format!("{who} ({} RUNS)", c.runs.len())
        })
        .collect();
    let entries: Vec<(&str, [u8; 3])> =
        names.iter().zip(shown).enumerate().map(|(i, (n, c))| (n.as_str(), pick(i, c))).collect();
    chart.legend(&entries);
    chart.into_canvas()
}

/// The positions of every UAV over each run's last 100 steps, as a heat map over the area's map (the city
/// of seed 0: the road grid and the areas are the same in every city, the buildings are not).
fn density(area: u8, runs: &ConditionRuns) -> Canvas {
    let shape: OperationalArea = convcao_proto::paper_area(area).expect("areas 1-3");
    let (lo, hi) = shape.bounding_box();
    let margin = 20.0;
    let side = (hi[0] - lo[0]).max(hi[1] - lo[1]) + 2.0 * margin;
    let m_per_px = side / 380.0;
    let frame = MapFrame {
        min: [lo[0] - margin, lo[1] - margin],
        m_per_px,
        width: ((hi[0] - lo[0] + 2.0 * margin) / m_per_px).ceil() as u32,
        height: ((hi[1] - lo[1] + 2.0 * margin) / m_per_px).ceil() as u32,
    };
    let city = City::generate(0);
    let mut c = map::draw_city(&city, &frame);
    // Fade the map so the heat reads.
    for v in c.rgb.iter_mut() {
        *v = (*v as f64 * 0.45 + 255.0 * 0.55) as u8;
    }
    let cell = 4.0; // metres
    let (nx, ny) = (
        (frame.width as f64 * m_per_px / cell).ceil() as usize,
        (frame.height as f64 * m_per_px / cell).ceil() as usize,
    );
    let mut counts = vec![0u32; nx * ny];
    for (x, y) in runs.runs.iter().flat_map(|r| &r.late_poses) {
        let (i, j) = (((x - frame.min[0]) / cell).floor(), ((y - frame.min[1]) / cell).floor());
        if i >= 0.0 && j >= 0.0 && (i as usize) < nx && (j as usize) < ny {
            counts[j as usize * nx + i as usize] += 1;
        }
    }
    let peak = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
    for py in 0..frame.height {
        for px in 0..frame.width {
            let (x, y) = frame.to_world(px as f64 + 0.5, py as f64 + 0.5);
            let (i, j) = (((x - frame.min[0]) / cell) as usize, ((y - frame.min[1]) / cell) as usize);
            let n = counts.get(j * nx + i).copied().unwrap_or(0);
            if n > 0 {
                let t = (n as f64 / peak).sqrt();
                c.blend(
                    px as i64,
                    py as i64,
                    [(255.0 * t) as u8, (40.0 * (1.0 - t)) as u8, (200.0 * (1.0 - t)) as u8],
                    0.35 + 0.6 * t,
                );
            }
        }
    }
    let mut areas = vec![OperationalArea::Circle { center: [1e9, 1e9], radius: 1.0 }; 3];
    areas[area as usize - 1] = shape;
    map::draw_areas(&mut c, &frame, &areas);
    c.label(6, 6, &format!("AREA {area}: LAST 100 POSES, {} RUNS", runs.runs.len()), [0, 0, 0], [255, 255, 255], 2);
    c
}

/// J over the last 100 steps of every run, one violin per swarm size.
fn violins(sizes: &[&ConditionRuns]) -> Canvas {
    let tail = |c: &ConditionRuns| -> Vec<f64> {
        c.runs.iter().flat_map(|r| r.j[r.j.len().saturating_sub(2 * FINAL_STEPS)..].to_vec()).collect()
    };
    let top = sizes.iter().flat_map(|c| tail(c)).fold(1.0, f64::max) * 1.05;
    let n = sizes.len() as f64;
    let mut chart = Chart::new(
        620,
        380,
        "AREA 1: J OVER THE LAST 100 STEPS BY SWARM SIZE",
        "",
        "J",
        (0.5, n + 0.5),
        (0.0, top),
        false,
    );
    for (i, c) in sizes.iter().enumerate() {
        chart.violin(i as f64 + 1.0, &tail(c), 40.0, uav_color(UavId(i as u32)));
        chart.label(i as f64 + 1.0, 0.0, &format!("{} UAVS", c.condition.uavs), [0, 0, 0]);
    }
    chart.into_canvas()
}
