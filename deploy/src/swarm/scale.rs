//! `swarm bench-scale`: the real distributed swarm (`swarm run`, every process separate, over Zenoh) at growing
//! sizes, against the rate its own render and detection times allow, with each process kind's memory.
//!
//! For each size n it runs `swarm run --uavs n` into `OUT/n-<n>` while sampling the resident memory of that
//! run's processes (found by the run file on their command line), then reads the run's `summary.json`. It
//! writes `OUT/scale.json`, `OUT/scale.md` (the table) and `OUT/scale.png` (steps/s and the ideal rate
//! against n).

use super::summary::Percentiles;
use crate::experiment::chart::Chart;
use anyhow::{Context, bail};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// One size of the benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct ScaleRow {
    pub uavs: u32,
    pub area: u8,
    pub steps: usize,
    pub steps_per_s: f64,
    pub ideal_steps_per_s: f64,
    pub render_ms: f64,
    pub detect_ms: f64,
    pub coordination_overhead_ms: f64,
    pub steps_with_missing: usize,
    /// Largest resident memory seen per process kind, MB: the median over that kind's processes.
    pub rss_mb: BTreeMap<String, f64>,
}

impl ScaleRow {
    pub fn ratio(&self) -> f64 {
        if self.ideal_steps_per_s > 0.0 { self.steps_per_s / self.ideal_steps_per_s } else { 0.0 }
    }
}

/// What to run.
pub struct ScalePlan {
    pub sizes: Vec<u32>,
    pub steps: u64,
    /// Areas by size: area #1 below `large_from` UAVs, #3 from there (room for many).
    pub large_from: u32,
    pub seed: u64,
    pub out: PathBuf,
    /// The `swarm` executable to run.
    pub swarm: PathBuf,
    pub insecure: bool,
}

/// Runs every size in turn; a failed size stops the benchmark with its log named.
pub fn bench(plan: &ScalePlan) -> anyhow::Result<Vec<ScaleRow>> {
    if plan.sizes.is_empty() {
        bail!("no sizes to run");
    }
    std::fs::create_dir_all(&plan.out).with_context(|| format!("cannot create {}", plan.out.display()))?;
    let mut rows = Vec::new();
    for &n in &plan.sizes {
        let area: u8 = if n >= plan.large_from { 3 } else { 1 };
        let dir = plan.out.join(format!("n-{n}"));
        if dir.exists() {
            bail!("{} exists: choose a new --out", dir.display());
        }
        eprintln!("bench-scale: {n} UAVs over area #{area}, {} steps…", plan.steps);
        let mut cmd = Command::new(&plan.swarm);
        cmd.args(["run", "--quiet", "--uavs", &n.to_string(), "--area", &area.to_string()])
            .args(["--steps", &plan.steps.to_string(), "--seed", &plan.seed.to_string()])
            .arg("--out")
            .arg(&dir);
        if plan.insecure {
            cmd.arg("--insecure");
        }
        let done = AtomicBool::new(false);
        let marker = dir.join("swarm.toml").display().to_string();
        let (status, rss) = std::thread::scope(|s| {
            let sampler = s.spawn(|| sample_rss(&marker, &done));
            let status = cmd.status();
            done.store(true, Ordering::Relaxed);
            (status, sampler.join().unwrap_or_default())
        });
        let status = status.with_context(|| format!("cannot start {}", plan.swarm.display()))?;
        if !status.success() {
            bail!("the {n}-UAV run failed ({status}); see {}", dir.join("logs").display());
        }
        let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json"))?)?;
        let number = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
        rows.push(ScaleRow {
            uavs: n,
            area,
            steps: summary["steps"].as_u64().unwrap_or(0) as usize,
            steps_per_s: number(&summary["steps_per_s"]),
            ideal_steps_per_s: number(&summary["ideal_steps_per_s"]),
            render_ms: number(&summary["render_ms"]["median"]),
            detect_ms: number(&summary["detect_ms"]["median"]),
            coordination_overhead_ms: number(&summary["coordination_overhead_ms"]["median"]),
            steps_with_missing: summary["steps_with_missing"].as_u64().unwrap_or(0) as usize,
            rss_mb: rss,
        });
    }
    Ok(rows)
}

/// Every 200 ms until `done`, the resident memory of each process whose command line holds `marker`; per kind
/// (its executable's name), the median over processes of each one's largest, MB.
fn sample_rss(marker: &str, done: &AtomicBool) -> BTreeMap<String, f64> {
    let mut peak: BTreeMap<u32, (String, f64)> = BTreeMap::new();
    while !done.load(Ordering::Relaxed) {
        if let Ok(entries) = std::fs::read_dir("/proc") {
            for entry in entries.flatten() {
                let Some(pid) = entry.file_name().to_str().and_then(|p| p.parse::<u32>().ok()) else { continue };
                let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else { continue };
                let args: Vec<String> =
                    cmdline.split(|&b| b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
                if !args.iter().any(|a| a == marker) {
                    continue;
                }
                let kind = Path::new(&args[0]).file_name().map_or("?".into(), |n| n.to_string_lossy().into_owned());
                if let Some(mb) = rss_mb(&entry.path()) {
                    let e = peak.entry(pid).or_insert((kind, 0.0));
                    e.1 = e.1.max(mb);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let mut by_kind: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for (kind, mb) in peak.into_values() {
        by_kind.entry(kind).or_default().push(mb);
    }
    by_kind.into_iter().map(|(k, v)| (k, Percentiles::of(v).median)).collect()
}

/// VmRSS of /proc/<pid>, MB.
fn rss_mb(proc_dir: &Path) -> Option<f64> {
    let status = std::fs::read_to_string(proc_dir.join("status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The table, as Markdown.
pub fn table(rows: &[ScaleRow]) -> String {
    let mut s = String::from(
        "| UAVs | area | steps | steps/s | ideal steps/s | ratio | render ms | detect ms | coordination ms | steps missing | RSS MB: sim / coordinator / agent |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        let rss = |k: &str| r.rss_mb.get(k).map_or("—".into(), |v| format!("{v:.0}"));
        let _ = writeln!(
            s,
            "| {} | #{} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} / {} / {} |",
            r.uavs,
            r.area,
            r.steps,
            r.steps_per_s,
            r.ideal_steps_per_s,
            r.ratio(),
            r.render_ms,
            r.detect_ms,
            r.coordination_overhead_ms,
            r.steps_with_missing,
            rss("sim-server"),
            rss("coordinator"),
            rss("agent"),
        );
    }
    s
}

/// Steps/s and the ideal rate against n, both axes log₂.
pub fn chart(rows: &[ScaleRow]) -> convcao_sim::image_io::Canvas {
    let log = |v: f64| v.max(1e-3).log2();
    let xs: Vec<f64> = rows.iter().map(|r| log(r.uavs as f64)).collect();
    let ys: Vec<f64> = rows.iter().flat_map(|r| [log(r.steps_per_s), log(r.ideal_steps_per_s)]).collect();
    let (x0, x1) =
        (xs.iter().copied().fold(f64::INFINITY, f64::min), xs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    let (y0, y1) =
        (ys.iter().copied().fold(f64::INFINITY, f64::min), ys.iter().copied().fold(f64::NEG_INFINITY, f64::max));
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
    let measured: Vec<(f64, f64)> = rows.iter().map(|r| (log(r.uavs as f64), log(r.steps_per_s))).collect();
    let ideal: Vec<(f64, f64)> = rows.iter().map(|r| (log(r.uavs as f64), log(r.ideal_steps_per_s))).collect();
    let (blue, grey) = ([30, 80, 180], [150, 150, 150]);
    c.line(&ideal, grey, 2);
    c.line(&measured, blue, 2);
    for (r, (x, y)) in rows.iter().zip(&measured) {
        // Below and to the right of its point, clear of both lines.
        c.label(*x + 0.55, *y - 0.35, &format!("{} UAVs: {:.0} %", r.uavs, 100.0 * r.ratio()), blue);
    }
    c.legend(&[("measured", blue), ("ideal: cores / (n (render + detect))", grey)]);
    c.into_canvas()
}

/// `swarm bench-scale`.
#[derive(Debug, clap::Args)]
pub struct ScaleArgs {
    /// Swarm sizes, e.g. 2,4,8,16,32,64
    #[arg(long, value_delimiter = ',', default_value = "2,4,8,16,32,64",
          value_parser = clap::value_parser!(u32).range(1..=256))]
    pub sizes: Vec<u32>,
    /// Steps per size (the first few include start-up and are not in steps/s)
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u64).range(5..=100_000))]
    pub steps: u64,
    /// From this many UAVs on, fly area #3 (the largest); below, area #1
    #[arg(long, default_value_t = 8)]
    pub large_from: u32,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Directory for the runs (OUT/n-<n>) and the results (scale.json, scale.md, scale.png); must not hold them
    #[arg(long)]
    pub out: PathBuf,
    /// Run the swarms without TLS and access control (measures what security costs at scale)
    #[arg(long)]
    pub insecure: bool,
}

/// Runs the benchmark and writes its results.
pub fn command(args: ScaleArgs) -> anyhow::Result<()> {
    let plan = ScalePlan {
        sizes: args.sizes,
        steps: args.steps,
        large_from: args.large_from,
        seed: args.seed,
        out: args.out.clone(),
        swarm: std::env::current_exe()?,
        insecure: args.insecure,
    };
    let rows = bench(&plan)?;
    let md = table(&rows);
    std::fs::write(args.out.join("scale.json"), serde_json::to_string_pretty(&rows)? + "\n")?;
    std::fs::write(args.out.join("scale.md"), &md)?;
    chart(&rows).save_png(&args.out.join("scale.png"))?;
    println!("{md}");
    println!("wrote {}: scale.json, scale.md, scale.png", args.out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_memory_of_the_runs_processes_is_found_by_their_run_file() {
        let marker = format!("/tmp/convcao-scale-test-{}/swarm.toml", std::process::id());
        let mut child = Command::new("sh").args(["-c", "sleep 1", &marker]).spawn().unwrap();
        let done = AtomicBool::new(false);
        let rss = std::thread::scope(|s| {
            let sampler = s.spawn(|| sample_rss(&marker, &done));
            child.wait().unwrap();
            done.store(true, Ordering::Relaxed);
            sampler.join().unwrap()
        });
        assert!(rss.get("sh").is_some_and(|mb| *mb > 0.0), "{rss:?}");
        assert_eq!(rss.len(), 1, "only the marked process: {rss:?}");
    }

    #[test]
    fn the_table_gives_each_size_its_ratio_to_the_ideal() {
        let row = ScaleRow {
            uavs: 4,
            area: 1,
            steps: 40,
            steps_per_s: 20.0,
            ideal_steps_per_s: 50.0,
            render_ms: 3.0,
            detect_ms: 7.0,
            coordination_overhead_ms: 0.8,
            steps_with_missing: 0,
            rss_mb: [("agent".to_string(), 57.0)].into_iter().collect(),
        };
        assert_eq!(row.ratio(), 0.4);
        let t = table(std::slice::from_ref(&row));
        assert!(t.contains("| 4 | #1 | 40 | 20.00 | 50.00 | 0.40 |") && t.contains("— / — / 57 |"), "{t}");
        let c = chart(&[row.clone(), ScaleRow { uavs: 16, steps_per_s: 5.0, ideal_steps_per_s: 12.5, ..row }]);
        assert_eq!((c.width, c.height), (640, 400), "the chart draws two sizes without panicking");
    }
}
