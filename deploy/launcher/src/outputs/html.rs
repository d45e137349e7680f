//! `report.html`: one self-contained page per run directory — the summary, J(k), every Δ_i(k) and own score
//! s_i(k) as inline SVG charts, the trajectories and each UAV's last view (the run's PNGs, embedded), where a
//! step's time goes, membership changes and refused messages. No script, no external file: it opens in any
//! browser, mailed or archived alone.

use super::pictures::j_chart;
use super::summary::Summary;
use convcao_coordinator::runlog::{StepRecord, UavRecord};
use convcao_plot::chart::{Axis, LineChart, Series};
use convcao_plot::palette::{rgb, uav_color};
use convcao_proto::UavId;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

/// The page for the run in `dir`, from its summary and run log; the PNGs of `dir` are embedded when present.
pub fn page(dir: &Path, summary: &Summary, records: &[StepRecord]) -> String {
    let mut h = String::new();
    let title = format!(
        "ConvCAO run: {} UAVs over area #{}, seed {}, {} steps",
        summary.uavs, summary.area, summary.seed, summary.steps
    );
    let _ = write!(
        h,
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>",
        escape(&title)
    );
    let _ = write!(h, "<h1>{}</h1>", escape(&title));
    h += &summary_table(summary);
    h += "<h2>The swarm's score</h2>";
    h += &svg(&j_chart(records));
    h += &svg(&per_uav("Δ_i(k): each UAV's counterfactual contribution", "Δ_i", records, |u| u.delta));
    h += &svg(&per_uav("s_i(k): each UAV's own score", "s_i", records, |u| Some(u.own_score)));
    h += "<h2>Where the UAVs flew, and what they saw last</h2><div class=\"pictures\">";
    h += &embedded_png(&dir.join("trajectories.png"), "trajectories over the area: start ○, final footprints");
    let mut views: Vec<_> = std::fs::read_dir(dir.join("views"))
        .map(|d| d.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "png")).collect())
        .unwrap_or_default();
    views.sort();
    for v in &views {
        let name = v.file_stem().map_or(String::new(), |s| s.to_string_lossy().into_owned());
        h += &embedded_png(v, &format!("{name}: last view with its detections"));
    }
    h += "</div>";
    h += &phases_table(summary);
    h += &membership_table(records);
    h += &refusals_table(summary);
    h += "<p class=\"foot\">Written by <code>swarm run</code> (or <code>swarm report DIR</code>) from \
          <code>summary.json</code>, <code>run.jsonl</code> and the run's pictures.</p></body></html>\n";
    h
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:24px auto;max-width:1000px;color:#222}\
h1{font-size:22px}h2{font-size:18px;margin-top:28px}table{border-collapse:collapse;margin:8px 0}\
td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#f2f2f2}td:first-child,th:first-child{text-align:left}\
.pictures{display:flex;flex-wrap:wrap;gap:12px}.pictures figure{margin:0}.pictures img{max-width:480px;border:1px solid #ccc}\
figcaption{font-size:12px;color:#555}.foot{font-size:12px;color:#777;margin-top:32px}svg{background:#fff}";

fn summary_table(s: &Summary) -> String {
    let rows = [
        ("J, first 5 steps (mean)", format!("{:.2}", s.initial_j)),
        ("J, last 50 steps (mean)", format!("{:.2}", s.final_j)),
        ("steps/s", format!("{:.1}", s.steps_per_s)),
        (
            "ideal steps/s (cores / (n · (render + detect)), CPU time)",
            format!("{:.1} ({:.0} %)", s.ideal_steps_per_s, 100.0 * s.steps_per_s / s.ideal_steps_per_s.max(1e-9)),
        ),
        ("detection, CPU ms (median)", format!("{:.2}", s.detect_cpu_ms.median)),
        ("render, CPU ms (median)", format!("{:.2}", s.render_cpu_ms.median)),
        ("coordination overhead, ms (median)", format!("{:.2}", s.coordination_overhead_ms.median)),
        ("steps with a member's detections missing", s.steps_with_missing.to_string()),
    ];
    let mut h = String::from("<table>");
    for (k, v) in rows {
        let _ = write!(h, "<tr><td>{}</td><td>{}</td></tr>", escape(k), escape(&v));
    }
    h + "</table>"
}

fn phases_table(s: &Summary) -> String {
    let c = &s.phases_ms.critical_path;
    let u = &s.phases_ms.per_uav;
    let mut h = String::from("<h2>Where a step's time goes</h2><table><tr><th>critical path (mean ms)</th>");
    for name in ["frames out", "last report", "scoring", "last command", "advance", "step"] {
        let _ = write!(h, "<th>{name}</th>");
    }
    h += "</tr><tr><td>over the steps</td>";
    for v in [c.frames_out, c.last_report, c.scoring, c.last_command, c.advance, c.step] {
        let _ = write!(h, "<td>{v:.2}</td>");
    }
    h += "</tr></table><table><tr><th>per UAV (median ms)</th>";
    for name in ["render", "frame delivery", "detect", "report delivery", "Δ delivery", "decision", "command delivery"]
    {
        let _ = write!(h, "<th>{name}</th>");
    }
    h += "</tr><tr><td>over the steps</td>";
    for v in [u.render, u.frame_delivery, u.detect, u.report_delivery, u.delta_delivery, u.decision, u.command_delivery]
    {
        let _ = write!(h, "<td>{v:.2}</td>");
    }
    h + "</tr></table>"
}

fn membership_table(records: &[StepRecord]) -> String {
    let changes: Vec<&StepRecord> =
        records.iter().filter(|r| !r.joined.is_empty() || !r.left.is_empty() || !r.missing.is_empty()).collect();
    let mut h = String::from("<h2>Membership</h2>");
    if changes.is_empty() {
        return h + "<p>No member joined, left or missed a step.</p>";
    }
    h += "<table><tr><th>step</th><th>members</th><th>joined</th><th>left</th><th>detections missing</th></tr>";
    let ids = |v: &[UavId]| v.iter().map(|u| u.0.to_string()).collect::<Vec<_>>().join(", ");
    for r in changes {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            r.step,
            r.members.len(),
            ids(&r.joined),
            ids(&r.left),
            ids(&r.missing)
        );
    }
    h + "</table>"
}

fn refusals_table(s: &Summary) -> String {
    let mut h = String::from("<h2>Refused messages</h2>");
    if s.rejected_by_coordinator.is_empty() && s.rejected_by_agents.is_empty() {
        return h + "<p>None: every message of the run was accepted.</p>";
    }
    h += "<table><tr><th>where</th><th>reason</th><th>count</th></tr>";
    for (who, counts) in [("coordinator", &s.rejected_by_coordinator), ("agents", &s.rejected_by_agents)] {
        for (reason, n) in counts {
            let _ = write!(h, "<tr><td>{who}</td><td>{}</td><td>{n}</td></tr>", escape(reason));
        }
    }
    h + "</table>"
}

/// A chart as inline SVG, drawn by the code that draws the run's PNGs (the browser sets its text).
fn svg(chart: &LineChart) -> String {
    convcao_plot::figure::svg(960, 340, |area| chart.draw(area))
        .unwrap_or_else(|e| format!("<p>{}</p>", escape(&e.to_string())))
}

/// One line per UAV of `value` over the steps, with the membership changes marked as in `j.png`.
fn per_uav(title: &str, what: &str, records: &[StepRecord], value: fn(&UavRecord) -> Option<f64>) -> LineChart {
    let mut lines: BTreeMap<UavId, Vec<(f64, f64)>> = BTreeMap::new();
    for r in records {
        for u in &r.uavs {
            if let Some(v) = value(u).filter(|v| v.is_finite()) {
                lines.entry(u.uav).or_default().push((r.step as f64, v));
            }
        }
    }
    let (lo, hi) = convcao_plot::chart::span(lines.values().flatten().map(|p| p.1));
    let pad = 0.05 * (hi - lo).max(1e-9);
    let last = records.last().map_or(1, |r| r.step.max(1)) as f64;
    let mut chart = LineChart::new(title, Axis::new("step k", (0.0, last)), Axis::new(what, (lo - pad, hi + pad)));
    for (uav, points) in lines {
        chart.series.push(Series::line(uav.to_string(), rgb(uav_color(uav)), points).width(1));
    }
    chart.marks = j_chart(records).marks;
    chart
}

fn embedded_png(path: &Path, caption: &str) -> String {
    match std::fs::read(path) {
        Ok(bytes) => format!(
            "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\"><figcaption>{0}</figcaption></figure>",
            escape(caption),
            base64(&bytes)
        ),
        Err(_) => String::new(),
    }
}

/// Text for HTML: the five characters that could open markup or end an attribute, escaped.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Standard base64 with padding (RFC 4648), for the embedded pictures.
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_and_escaping_follow_their_standards() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64(&[0xff, 0xfe, 0x00]), "//4A");
        assert_eq!(escape(r#"<a href="x">&'"#), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
    }
}
