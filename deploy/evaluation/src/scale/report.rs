//! The benchmark's tables (Markdown) and picture: the rate against the ideal, the time per phase, the step's
//! critical path, and what each process kind and link costs.

use super::ScaleRow;
use convcao_plot::chart::{Chart, grid};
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
    s
}

/// The size column: `64 + 16 (all from step 22)` for a run that grew.
fn uavs(r: &ScaleRow) -> String {
    match r.added {
        None => r.uavs.to_string(),
        Some((more, Some(step))) => format!("{} + {more} (all from step {step})", r.uavs),
        Some((more, None)) => format!("{} + {more} (never all)", r.uavs),
    }
}

/// Two panels: steps/s and the ideal rate against n (both axes log₂), and the share of the step each part of
/// its critical path takes.
pub fn chart(rows: &[ScaleRow]) -> convcao_sim_server::image_io::Canvas {
    let sizes: Vec<ScaleRow> = rows.iter().filter(|r| r.added.is_none()).cloned().collect();
    grid(vec![rate(&sizes), path(&sizes)], 2)
}

const LOG_FLOOR: f64 = 1e-3;

fn log2(v: f64) -> f64 {
    v.max(LOG_FLOOR).log2()
}

fn span(v: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    (v.clone().fold(f64::INFINITY, f64::min), v.fold(f64::NEG_INFINITY, f64::max))
}

fn rate(rows: &[ScaleRow]) -> convcao_sim_server::image_io::Canvas {
    let (x0, x1) = span(rows.iter().map(|r| log2(r.uavs as f64)));
    let (y0, y1) = span(rows.iter().flat_map(|r| [log2(r.steps_per_s), log2(r.ideal_steps_per_s)]));
    let mut c = Chart::new(
        640,
        400,
        "Steps/s of the distributed swarm against its ideal rate",
        "log2 UAVs",
        "log2 steps/s",
        // Room on the right for the last point's label.
        (x0 - 0.2, x1.max(x0 + 1.0) + 1.4),
        (y0.floor() - 1.0, y1.ceil()),
        true,
    );
    let measured: Vec<(f64, f64)> = rows.iter().map(|r| (log2(r.uavs as f64), log2(r.steps_per_s))).collect();
    let ideal: Vec<(f64, f64)> = rows.iter().map(|r| (log2(r.uavs as f64), log2(r.ideal_steps_per_s))).collect();
    let (blue, grey) = ([30, 80, 180], [150, 150, 150]);
    c.line(&ideal, grey, 2);
    c.line(&measured, blue, 2);
    for (r, (x, y)) in rows.iter().zip(&measured) {
        // Below and to the right of its point, clear of both lines.
        c.label(*x + 0.55, *y - 0.35, &format!("{} UAVs: {:.0} %", r.uavs, 100.0 * r.ratio()), blue);
    }
    c.legend(&[("measured", blue), ("ideal: cores / (n (render + detect)), CPU time", grey)]);
    c.into_canvas()
}

fn path(rows: &[ScaleRow]) -> convcao_sim_server::image_io::Canvas {
    let (x0, x1) = span(rows.iter().map(|r| log2(r.uavs as f64)));
    let mut c = Chart::new(
        640,
        400,
        "Where a step's time goes (critical path)",
        "log2 UAVs",
        "share of the step",
        (x0, x1.max(x0 + 1.0)),
        // Room above the bands for the legend.
        (0.0, 1.45),
        true,
    );
    type Part = fn(&convcao_launcher::outputs::phases::CriticalPath) -> f64;
    let parts: [(&str, [u8; 3], Part); 5] = [
        ("render, frames out", [200, 120, 40], |p| p.frames_out),
        ("to the last report", [30, 80, 180], |p| p.last_report),
        ("scoring", [120, 60, 160], |p| p.scoring),
        ("to the last command", [40, 150, 90], |p| p.last_command),
        ("advance", [150, 150, 150], |p| p.advance),
    ];
    let mut below = vec![0.0; rows.len()];
    for (_, color, part) in &parts {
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
        c.band(&band, *color, 0.8);
    }
    let legend: Vec<(&str, [u8; 3])> = parts.iter().map(|(name, color, _)| (*name, *color)).collect();
    c.legend(&legend);
    c.into_canvas()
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
        let c = chart(&[r.clone(), row(16, 5.0, 12.5), grown]);
        assert_eq!((c.width, c.height), (1280, 400), "two panels side by side");
    }
}
