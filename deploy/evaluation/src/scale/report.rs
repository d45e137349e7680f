//! The benchmark's tables (Markdown) and picture: the rate against the ideal, the time per phase, the step's
//! critical path, and what each process kind and link costs.

use super::ScaleRow;
use convcao_plot::RGBColor;
use convcao_plot::chart::{Axis, LineChart, Note, Series, Ticks, span};
use convcao_plot::figure::{Image, PlotError, PlotResult, panels, render};
use std::fmt::Write;

/// Every table, with a heading line each.
pub fn tables(rows: &[ScaleRow]) -> String {
    let mut s = String::new();
    s += "Rate: steps/s against cores / (n · (render + detect)), from the run's median CPU times.\n\n";
    s += "| UAVs | area | steps | steps/s | ideal steps/s | ratio | render CPU ms | detect CPU ms | render / detect wall ms | steps missing / timed out | host CPU stolen |\n";
    s += "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | #{} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} / {:.2} | {} / {} | {} |",
            uavs(r),
            r.area,
            r.steps,
            r.steps_per_s,
            r.ideal_steps_per_s,
            r.ratio(),
            r.render_cpu_ms,
            r.detect_cpu_ms,
            r.render_ms,
            r.detect_ms,
            r.steps_with_missing,
            r.timed_out_steps,
            r.cost.host_cpu_stolen.map_or("—".to_string(), |f| format!("{:.1} %", 100.0 * f))
        );
    }
    s += "\nPhases, per UAV and step (medians, wall ms; scoring is per step).\n\n";
    s += "| UAVs | render | frame delivery | detect | report delivery | scoring | Δ delivery | decision | command delivery |\n";
    s += "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for r in rows {
        let (u, c) = (&r.phases_ms.per_uav, &r.phases_ms.critical_path);
        let _ = writeln!(
            s,
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            uavs(r),
            u.render,
            u.frame_delivery,
            u.detect,
            u.report_delivery,
            c.scoring,
            u.delta_delivery,
            u.decision,
            u.command_delivery
        );
    }
    s += "\nThe step's critical path (means, wall ms; they add up to the step): from the step's start to its last \
          frame out, to the last report in, to the step scored, to the last command in, to the next step.\n\n";
    s += "| UAVs | frames out | last report | scoring | last command | advance | step |\n";
    s += "| --- | --- | --- | --- | --- | --- | --- |\n";
    for r in rows {
        let c = &r.phases_ms.critical_path;
        let _ = writeln!(
            s,
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            uavs(r),
            c.frames_out,
            c.last_report,
            c.scoring,
            c.last_command,
            c.advance,
            c.step
        );
    }
    s += "\nCost: CPU ms per step by process kind (all its processes; the launcher hosts the router), the CPU the \
          ideal counts (n · (render + detect)), the CPU bound (that CPU over all of it: the ratio with no core ever \
          idle) and the ratio's share of it, peak RSS MB per process, and kB per step on each link (Δ counted once \
          per receiver).\n\n";
    s += "| UAVs | CPU sim / coordinator / agents / launcher | ideal CPU | CPU bound | ratio ÷ bound | RSS sim / \
          coordinator / agent / launcher | frames | reports | Δ | commands | router in / out |\n";
    s += "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for r in rows {
        let cpu = |k: &str| r.cost.cpu_ms_per_step.get(k).map_or("—".into(), |v| format!("{v:.1}"));
        let rss = |k: &str| r.cost.rss_mb.get(k).map_or("—".into(), |v| format!("{v:.0}"));
        let b = &r.phases_ms.bytes_per_step;
        let kb = |v: f64| format!("{:.1}", v / 1e3);
        let delta_out =
            b.router_out - b.sim_to_agents - b.sim_to_coordinator - b.agents_to_coordinator - b.agents_to_sim;
        let (bound, share) = match r.cpu_bound() {
            Some(bound) => (format!("{bound:.2}"), format!("{:.2}", r.ratio() / bound)),
            None => ("—".into(), "—".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {} / {} / {} / {} | {:.1} | {} | {} | {} / {} / {} / {} | {} | {} | {} | {} | {} / {} |",
            uavs(r),
            cpu("sim-server"),
            cpu("coordinator"),
            cpu("agent"),
            cpu("launcher"),
            r.ideal_cpu_ms(),
            bound,
            share,
            rss("sim-server"),
            rss("coordinator"),
            rss("agent"),
            rss("launcher"),
            kb(b.sim_to_agents),
            kb(b.agents_to_coordinator),
            kb(delta_out),
            kb(b.agents_to_sim),
            kb(b.router_in),
            kb(b.router_out),
        );
    }
    s += &by_mode(rows);
    s
}

/// Every mode against the central one, size by size (when another was flown): the bytes an agent receives per
/// step besides its frame, each against its value at the smallest size, and steps/s.
fn by_mode(rows: &[ScaleRow]) -> String {
    let mut modes: Vec<&str> = Vec::new();
    for r in rows.iter().filter(|r| r.added.is_none()) {
        if !modes.contains(&r.mode.as_str()) {
            modes.push(&r.mode);
        }
    }
    if modes.len() < 2 {
        return String::new();
    }
    let mut sizes: Vec<u32> = rows.iter().filter(|r| r.added.is_none()).map(|r| r.uavs).collect();
    sizes.sort();
    sizes.dedup();
    let find = |n: u32, mode: &str| rows.iter().find(|r| r.uavs == n && r.mode == mode && r.added.is_none());
    let smallest =
        |mode: &str| sizes.iter().find_map(|&n| find(n, mode)).map_or(0.0, |r| r.received_bytes_per_agent_step);
    let mut s = String::from(
        "\nCoordination by mode: payload bytes an agent receives per step besides its frame (the agents' own count, \
         past the warm-up: Δ(k), or the tick, footprints, statuses and neighbours' reports) with × its value at \
         the smallest size, the reports it scored with (its own included), and steps/s.\n\n| UAVs |",
    );
    for m in &modes {
        let _ = write!(s, " {m} B | × | reports | steps/s |");
    }
    s += "\n|";
    s += &" --- |".repeat(1 + 4 * modes.len());
    s += "\n";
    for &n in &sizes {
        let _ = write!(s, "| {n} |");
        for m in &modes {
            match find(n, m) {
                Some(r) => {
                    let b = r.received_bytes_per_agent_step;
                    let times = if smallest(m) > 0.0 { format!("{:.2}", b / smallest(m)) } else { "—".into() };
                    let heard = r.heard_per_uav.map_or("—".into(), |h| format!("{h:.1}"));
                    let _ = write!(s, " {b:.0} | {times} | {heard} | {:.2} |", r.steps_per_s);
                }
                None => s += " — | — | — | — |",
            }
        }
        s += "\n";
    }
    s
}

/// The size column: `64 + 16 (all from step 22)` for a run that grew, `16 decentralised` for that mode.
fn uavs(r: &ScaleRow) -> String {
    if r.mode != "central" {
        return format!("{} {}", r.uavs, r.mode);
    }
    match r.added {
        None => r.uavs.to_string(),
        Some((more, Some(step))) => format!("{} + {more} (all from step {step})", r.uavs),
        Some((more, None)) => format!("{} + {more} (never all)", r.uavs),
    }
}

/// Three panels: steps/s and the ideal rate against n (both axes log₂), and the share of the step each part
/// of its critical path takes, of the first mode flown; and the bytes an agent receives per step besides its
/// frame, by mode.
pub fn chart(rows: &[ScaleRow]) -> PlotResult<Image> {
    let first = rows.first().map(|r| r.mode.clone()).unwrap_or_default();
    let sizes: Vec<ScaleRow> = rows.iter().filter(|r| r.added.is_none() && r.mode == first).cloned().collect();
    if sizes.is_empty() {
        return Err(PlotError::Empty("no swarm size was measured"));
    }
    let all: Vec<ScaleRow> = rows.iter().filter(|r| r.added.is_none()).cloned().collect();
    render(1500, 460, |area| {
        let cells = panels(area, 3, 3);
        rate(&sizes).draw(&cells[0])?;
        path(&sizes).draw(&cells[1])?;
        received(&all).draw(&cells[2])
    })
}

fn received(rows: &[ScaleRow]) -> LineChart {
    let value = |r: &ScaleRow| log2(r.received_bytes_per_agent_step.max(1.0));
    let (y0, y1) = span(rows.iter().map(value));
    let y = Axis::new("bytes per agent and step (log scale)", (y0.floor() - 0.5, y1.ceil() + 0.5))
        .ticks(Ticks::PowersOfTwo);
    let mut chart = LineChart::new("What each agent receives besides its frame", uavs_axis(rows, (0.25, 0.25)), y);
    let colors = [RGBColor(30, 80, 180), RGBColor(200, 120, 40), RGBColor(40, 150, 90), RGBColor(120, 60, 160)];
    let mut modes: Vec<&str> = Vec::new();
    for r in rows {
        if !modes.contains(&r.mode.as_str()) {
            modes.push(&r.mode);
        }
    }
    for (mode, color) in modes.into_iter().zip(colors.into_iter().cycle()) {
        let points: Vec<(f64, f64)> =
            rows.iter().filter(|r| r.mode == mode).map(|r| (log2(r.uavs as f64), value(r))).collect();
        if !points.is_empty() {
            chart.series.push(Series::line(mode, color, points).with_dots(3));
        }
    }
    chart
}

fn log2(v: f64) -> f64 {
    v.max(1e-3).log2()
}

/// Log₂ of the sizes, with room to either side (`room.0` left, `room.1` right).
fn uavs_axis(rows: &[ScaleRow], room: (f64, f64)) -> Axis {
    let (x0, x1) = span(rows.iter().map(|r| log2(r.uavs as f64)));
    Axis::new("UAVs (log scale)", (x0 - room.0, x1.max(x0 + 1.0) + room.1)).ticks(Ticks::PowersOfTwo)
}

fn rate(rows: &[ScaleRow]) -> LineChart {
    let (y0, y1) = span(rows.iter().flat_map(|r| [log2(r.steps_per_s), log2(r.ideal_steps_per_s)]));
    let y = Axis::new("steps/s (log scale)", (y0.floor() - 0.5, y1.ceil() + 0.25)).ticks(Ticks::PowersOfTwo);
    let measured: Vec<(f64, f64)> = rows.iter().map(|r| (log2(r.uavs as f64), log2(r.steps_per_s))).collect();
    let ideal: Vec<(f64, f64)> = rows.iter().map(|r| (log2(r.uavs as f64), log2(r.ideal_steps_per_s))).collect();
    let (blue, grey) = (RGBColor(30, 80, 180), RGBColor(150, 150, 150));
    let mut chart =
        LineChart::new("Steps/s of the distributed swarm against its ideal rate", uavs_axis(rows, (0.25, 1.0)), y)
            .series(Series::line("ideal: cores / (n · (render + detect)), CPU time", grey, ideal).with_dots(3))
            .series(Series::line("measured", blue, measured.clone()).with_dots(3));
    for (r, (x, y)) in rows.iter().zip(&measured) {
        // Below and to the right of its point, clear of both lines.
        let text = format!("{:.0} % of ideal", 100.0 * r.ratio());
        chart.notes.push(Note { at: (*x + 0.12, *y - 0.2), text, color: blue });
    }
    chart
}

fn path(rows: &[ScaleRow]) -> LineChart {
    type Part = fn(&convcao_launcher::outputs::phases::CriticalPath) -> f64;
    let parts: [(&str, RGBColor, Part); 5] = [
        ("render, frames out", RGBColor(200, 120, 40), |p| p.frames_out),
        ("to the last report", RGBColor(30, 80, 180), |p| p.last_report),
        ("scoring", RGBColor(120, 60, 160), |p| p.scoring),
        ("to the last command", RGBColor(40, 150, 90), |p| p.last_command),
        ("advance", RGBColor(150, 150, 150), |p| p.advance),
    ];
    let mut chart = LineChart::new(
        "Where a step's time goes (its critical path)",
        uavs_axis(rows, (0.0, 0.0)),
        Axis::new("share of the step", (0.0, 1.0)),
    );
    let mut below = vec![0.0; rows.len()];
    for (name, color, part) in parts {
        let band: Vec<(f64, f64, f64)> = rows
            .iter()
            .zip(below.iter_mut())
            .map(|(r, lo)| {
                let p = &r.phases_ms.critical_path;
                let share = if p.step > 0.0 { part(p) / p.step } else { 0.0 };
                let band = (log2(r.uavs as f64), *lo, *lo + share);
                *lo += share;
                band
            })
            .collect();
        chart.series.push(Series::band(name, color, band, 0.85));
    }
    chart
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scale::sample::ProcessCost;
    use convcao_launcher::outputs::phases::{CriticalPath, Phases, Traffic};

    fn row(uavs: u32, steps_per_s: f64, ideal_steps_per_s: f64) -> ScaleRow {
        let critical_path = CriticalPath {
            frames_out: 4.0,
            last_report: 4.0,
            scoring: 0.5,
            last_command: 1.0,
            advance: 0.5,
            step: 10.0,
        };
        let bytes_per_step = Traffic { sim_to_agents: 1_075_404.0, ..Traffic::default() };
        let phases = Phases { critical_path, bytes_per_step, ..Phases::default() };
        ScaleRow {
            uavs,
            mode: "central".into(),
            received_bytes_per_agent_step: 60.0 + uavs as f64 * 40.0,
            heard_per_uav: None,
            area: 1,
            steps: 40,
            steps_per_s,
            ideal_steps_per_s,
            cores: 2,
            render_cpu_ms: 2.5,
            detect_cpu_ms: 3.5,
            render_ms: 3.0,
            detect_ms: 7.0,
            coordination_overhead_ms: 0.8,
            steps_with_missing: 0,
            timed_out_steps: 0,
            added: None,
            phases_ms: phases,
            cost: ProcessCost {
                rss_mb: [("agent".to_string(), 57.0)].into_iter().collect(),
                cpu_ms_per_step: [("agent".to_string(), 15.25)].into_iter().collect(),
                host_cpu_stolen: Some(0.158),
            },
        }
    }

    #[test]
    fn the_tables_give_each_size_its_ratio_phases_and_costs() {
        let r = row(4, 20.0, 50.0);
        assert_eq!(r.ratio(), 0.4);
        let t = tables(std::slice::from_ref(&r));
        assert!(
            t.contains("| 4 | #1 | 40 | 20.00 | 50.00 | 0.40 | 2.50 | 3.50 | 3.00 / 7.00 | 0 / 0 | 15.8 % |"),
            "{t}"
        );
        assert!(t.contains("| 4 | 4.00 | 4.00 | 0.50 | 1.00 | 0.50 | 10.00 |"), "{t}");
        assert!(t.contains("| 4 | — / — / 15.2 / — | 40.0 | 2.62 | 0.15 | — / — / 57 / — | 1075.4 |"), "{t}");
        // 40 ms of the ideal's CPU in 50 of the swarm's: no idle core could do better than 0.8, and 0.4 is half.
        let kinds = [("sim-server", 20.0), ("coordinator", 1.0), ("agent", 25.0), ("launcher", 4.0)];
        let cpu_ms_per_step = kinds.iter().map(|&(k, v)| (k.to_string(), v)).collect();
        let all = ScaleRow { cost: ProcessCost { cpu_ms_per_step, ..r.cost.clone() }, ..r.clone() };
        assert!((all.cpu_bound().unwrap() - 0.8).abs() < 1e-12);
        assert!(tables(std::slice::from_ref(&all)).contains("| 20.0 / 1.0 / 25.0 / 4.0 | 40.0 | 0.80 | 0.50 |"));
        let unsampled = ScaleRow { cost: ProcessCost::default(), ..r.clone() };
        assert_eq!(unsampled.cpu_bound(), None);
        assert!(tables(std::slice::from_ref(&unsampled)).contains("| 40.0 | — | — |"));
        assert!(tables(std::slice::from_ref(&unsampled)).contains("| 0 / 0 | — |"), "no steal reading: a dash");
        let grown = ScaleRow { added: Some((16, Some(22))), ..row(64, 3.0, 4.0) };
        assert!(tables(std::slice::from_ref(&grown)).contains("| 64 + 16 (all from step 22) | #1 |"));
        let c = chart(&[r.clone(), row(16, 5.0, 12.5), grown]).unwrap();
        assert_eq!((c.width, c.height), (1500, 460), "three panels side by side");
        // Both modes: the table of what an agent receives, size by size, against the smallest size.
        let dec =
            |n, b| ScaleRow { mode: "decentralised".into(), received_bytes_per_agent_step: b, ..row(n, 4.0, 12.5) };
        let both = [r.clone(), row(16, 5.0, 12.5), dec(4, 1000.0), dec(16, 1500.0)];
        let t = tables(&both);
        assert!(t.contains("| 4 | 220 | 1.00 | — | 20.00 | 1000 | 1.00 | — | 4.00 |"), "{t}");
        assert!(t.contains("| 16 | 700 | 3.18 | — | 5.00 | 1500 | 1.50 | — | 4.00 |"), "{t}");
        assert!(t.contains("| 16 decentralised | #1 |"), "{t}");
        assert!(!tables(std::slice::from_ref(&r)).contains("Coordination by mode"), "one mode: no such table");
        assert_eq!(received(&both).series.len(), 2, "a line per mode");
        let rate = rate(&[r.clone(), row(16, 5.0, 12.5)]);
        assert_eq!(rate.notes.len(), 2, "each size's share of its ideal, beside its point");
        assert_eq!(rate.notes[0].text, "40 % of ideal");
        let shares = path(std::slice::from_ref(&r));
        let tops: Vec<f64> = shares.series.iter().map(|s| s.band.as_ref().unwrap()[0].2).collect();
        assert!((tops[4] - 1.0).abs() < 1e-12, "the parts add up to the step: {tops:?}");
        assert!(chart(&[]).is_err());
    }
}
