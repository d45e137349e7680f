//! `swarm bench-scale`: the real distributed swarm (`swarm run`, every process separate, over Zenoh) at growing
//! sizes, against the rate its own render and detection CPU times allow, with where each step's time goes,
//! what crosses each link, and what each kind of process costs.
//!
//! For each size n and mode of coordination it runs `swarm run --uavs n` into `OUT/n-<n>` (the decentralised
//! mode: `OUT/n-<n>-decentralised`) while sampling that run's processes from `/proc` ([`sample`]), then reads
//! the run's `summary.json` (its rate, the ideal, the phases and the bytes per link) and its agents' logs (the
//! bytes each received besides its frames). It writes `OUT/scale.json`, `OUT/scale.md` (the tables) and
//! `OUT/scale.png` ([`report`]).

pub mod report;
pub mod sample;

use anyhow::{Context, bail};
use convcao_agent::peers::Neighbourhood;
use convcao_launcher::outputs::phases::Phases;
use sample::{ProcessCost, Watch};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};

/// One size of the benchmark.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ScaleRow {
    pub uavs: u32,
    /// `central` (a coordinator) or `decentralised` (every agent scores its own Δ_i).
    #[serde(default = "central")]
    pub mode: String,
    /// Mean payload bytes an agent received per step besides its frame (the agents' own count, past the
    /// warm-up): Δ(k), or the tick, footprints, statuses and neighbours' reports.
    #[serde(default)]
    pub received_bytes_per_agent_step: f64,
    /// The decentralised modes: the mean number of reports a UAV scored its Δ_i with, its own included (the
    /// run log's `heard`, past the warm-up).
    #[serde(default)]
    pub heard_per_uav: Option<f64>,
    pub area: u8,
    pub steps: usize,
    pub steps_per_s: f64,
    pub ideal_steps_per_s: f64,
    /// Cores the ideal counts.
    pub cores: usize,
    /// Medians, ms: CPU time of one render and one detection (what the ideal counts), and their wall times.
    pub render_cpu_ms: f64,
    pub detect_cpu_ms: f64,
    pub render_ms: f64,
    pub detect_ms: f64,
    pub coordination_overhead_ms: f64,
    pub steps_with_missing: usize,
    /// Steps the sim-server advanced on its timeout rather than on every command.
    pub timed_out_steps: u64,
    /// Agents launched mid-run, and the step at which the coordinator first scored them all (`None`: never).
    pub added: Option<(u32, Option<u64>)>,
    pub phases_ms: Phases,
    pub cost: ProcessCost,
}

fn central() -> String {
    "central".into()
}

impl ScaleRow {
    pub fn ratio(&self) -> f64 {
        if self.ideal_steps_per_s > 0.0 { self.steps_per_s / self.ideal_steps_per_s } else { 0.0 }
    }

    /// The CPU ms per step the ideal counts: n · (render + detect), n averaged over the run's steps.
    pub fn ideal_cpu_ms(&self) -> f64 {
        if self.ideal_steps_per_s > 0.0 { self.cores as f64 * 1e3 / self.ideal_steps_per_s } else { 0.0 }
    }

    /// The ratio the cores would reach if they never idled: the CPU the ideal counts over all the swarm's CPU
    /// per step (every process kind, the launcher's router included). `None` without CPU samples.
    pub fn cpu_bound(&self) -> Option<f64> {
        let all: f64 = self.cost.cpu_ms_per_step.values().sum();
        (all > 0.0 && self.ideal_steps_per_s > 0.0).then(|| self.ideal_cpu_ms() / all)
    }
}

/// What to run.
pub struct ScalePlan {
    pub sizes: Vec<u32>,
    pub steps: u64,
    /// Each size flies at least this many UAV-steps: small swarms get more steps ([`ScalePlan::steps_for`]).
    pub min_uav_steps: u64,
    /// Areas by size: area #1 below `large_from` UAVs, #3 from there (room for many).
    pub large_from: u32,
    pub seed: u64,
    pub out: PathBuf,
    /// The `swarm` executable to run.
    pub swarm: PathBuf,
    pub insecure: bool,
    /// Every message over the links, none through Zenoh's shared memory (`[zenoh] shared_memory_mb = 0`).
    pub no_shared_memory: bool,
    /// After the sizes, one run that grows mid-run: `(start, more, at_step)` UAVs over area #3.
    pub grow: Option<(u32, u32, u64)>,
    /// Each size is flown in each of these modes (the growing run in the first).
    pub modes: Vec<ScaleMode>,
}

impl ScalePlan {
    /// Steps for a swarm of `n`: at least `steps`, and at least `min_uav_steps` / n. Forty steps of 4 UAVs last
    /// under 2 s, and their rate moved by ±0.07 of the ideal from run to run; 150 steps gave the same to 0.01.
    pub fn steps_for(&self, n: u32) -> u64 {
        self.steps.max(self.min_uav_steps.div_ceil(u64::from(n.max(1))))
    }
}

/// Runs every size in turn; a failed size stops the benchmark with its log named.
pub fn bench(plan: &ScalePlan) -> anyhow::Result<Vec<ScaleRow>> {
    if plan.sizes.is_empty() {
        bail!("no sizes to run");
    }
    if plan.modes.is_empty() {
        bail!("no mode of coordination to run");
    }
    std::fs::create_dir_all(&plan.out).with_context(|| format!("cannot create {}", plan.out.display()))?;
    let mut rows = Vec::new();
    let sizes = plan.sizes.iter().flat_map(|&n| plan.modes.iter().map(move |&m| (n, m, None)));
    let growing = plan.grow.map(|(n, more, at)| (n, plan.modes[0], Some((more, at))));
    for (n, mode, grow) in sizes.chain(growing) {
        let area: u8 = if n >= plan.large_from || grow.is_some() { 3 } else { 1 };
        let suffix = match mode {
            ScaleMode::Central => String::new(),
            other => format!("-{}", other.name()),
        };
        let dir = match grow {
            None => plan.out.join(format!("n-{n}{suffix}")),
            Some((more, at)) => plan.out.join(format!("n-{n}-add-{more}-at-{at}{suffix}")),
        };
        if dir.exists() {
            bail!("{} exists: choose a new --out", dir.display());
        }
        let growing = grow.map_or(String::new(), |(more, at)| format!(", {more} more from step {at}"));
        // The growth run keeps --steps: its step of growth is given against them.
        let steps = if grow.is_some() { plan.steps } else { plan.steps_for(n) };
        let name = mode.name();
        eprintln!("bench-scale: {n} UAVs over area #{area}{growing}, {name}, {steps} steps…");
        let mut cmd = Command::new(&plan.swarm);
        cmd.args(["run", "--quiet", "--uavs", &n.to_string(), "--area", &area.to_string()])
            .args(["--steps", &steps.to_string(), "--seed", &plan.seed.to_string()])
            .arg("--out")
            .arg(&dir);
        if plan.insecure {
            cmd.arg("--insecure");
        }
        let mut config = String::new();
        if plan.no_shared_memory {
            config += "[zenoh]\nshared_memory_mb = 0\n";
        }
        if let ScaleMode::Decentralised(neighbours) = mode {
            let neighbours = serde_json::to_value(neighbours)?;
            config += &format!("[coordination]\nmode = \"decentralised\"\nneighbours = {neighbours}\n");
        }
        if !config.is_empty() {
            let path = plan.out.join(format!("n-{n}{suffix}.toml"));
            std::fs::write(&path, config).with_context(|| format!("cannot write {}", path.display()))?;
            cmd.arg("--config").arg(&path);
        }
        if let Some((more, at)) = grow {
            cmd.args(["--add-uavs", &more.to_string(), "--add-at-step", &at.to_string()]);
        }
        let mut child = cmd.spawn().with_context(|| format!("cannot start {}", plan.swarm.display()))?;
        let done = AtomicBool::new(false);
        let marker = dir.join("swarm.toml").display().to_string();
        let watch = Watch { marker: &marker, launcher: child.id(), timeline: dir.join("sim-steps.jsonl") };
        let (status, cost) = std::thread::scope(|s| {
            let sampler = s.spawn(|| sample::sample(&watch, &done));
            let status = child.wait();
            done.store(true, Ordering::Relaxed);
            (status, sampler.join().unwrap_or_default())
        });
        let status = status.with_context(|| format!("waiting for {}", plan.swarm.display()))?;
        if !status.success() {
            bail!("the {n}-UAV run failed ({status}); see {}", dir.join("logs").display());
        }
        let read = |name: &str| -> anyhow::Result<serde_json::Value> {
            let path = dir.join(name);
            let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
            serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))
        };
        let mut row = row(n, area, &read("summary.json")?, cost)?;
        row.mode = name.to_string();
        row.received_bytes_per_agent_step = received_per_agent_step(&dir.join("agents"));
        row.heard_per_uav = heard_per_uav(&dir.join("run.jsonl"))?;
        row.timed_out_steps = read("sim-summary.json")?["timed_out_steps"].as_u64().unwrap_or(0);
        if let Some((more, _)) = grow {
            let records = convcao_coordinator::runlog::RunLog::read(&dir.join("run.jsonl"))?;
            let all = (n + more) as usize;
            row.added = Some((more, records.iter().find(|r| r.members.len() >= all).map(|r| r.step)));
        }
        rows.push(row);
    }
    Ok(rows)
}

/// How a size is flown: with a coordinator, or decentralised with the neighbourhood its agents hear.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScaleMode {
    Central,
    Decentralised(Neighbourhood),
}

impl ScaleMode {
    /// `central`, `decentralised` (the default neighbourhood, connected), `decentralised-matching`,
    /// `decentralised-everyone`.
    pub fn name(self) -> &'static str {
        match self {
            ScaleMode::Central => "central",
            ScaleMode::Decentralised(Neighbourhood::Connected) => "decentralised",
            ScaleMode::Decentralised(Neighbourhood::Matching) => "decentralised-matching",
            ScaleMode::Decentralised(Neighbourhood::Everyone) => "decentralised-everyone",
        }
    }

    pub fn parse(text: &str) -> Result<Self, String> {
        let all = [
            ScaleMode::Central,
            ScaleMode::Decentralised(Neighbourhood::Connected),
            ScaleMode::Decentralised(Neighbourhood::Matching),
            ScaleMode::Decentralised(Neighbourhood::Everyone),
        ];
        all.into_iter().find(|m| m.name() == text).ok_or_else(|| {
            let names: Vec<&str> = all.iter().map(|m| m.name()).collect();
            format!("{text:?} is not a mode: {}", names.join(", "))
        })
    }
}

/// The mean over the agents' log lines past the warm-up of the bytes each received besides its frame.
fn received_per_agent_step(agents: &std::path::Path) -> f64 {
    let timings = convcao_launcher::outputs::phases::read_agent_timings(agents);
    let past: Vec<f64> = timings
        .iter()
        .filter(|(_, step, _, _)| *step >= convcao_launcher::outputs::phases::WARM_UP_STEPS)
        .map(|(_, _, _, t)| t.received_bytes as f64)
        .collect();
    if past.is_empty() { 0.0 } else { past.iter().sum::<f64>() / past.len() as f64 }
}

/// The mean length of the run log's `heard` lists past the warm-up (`None`: the central mode has none).
fn heard_per_uav(log: &std::path::Path) -> anyhow::Result<Option<f64>> {
    let records = convcao_coordinator::runlog::RunLog::read(log)?;
    let lens: Vec<usize> = records
        .iter()
        .filter(|r| r.step >= convcao_launcher::outputs::phases::WARM_UP_STEPS)
        .flat_map(|r| r.uavs.iter().filter_map(|u| u.heard.as_ref().map(Vec::len)))
        .collect();
    Ok((!lens.is_empty()).then(|| lens.iter().sum::<usize>() as f64 / lens.len() as f64))
}

/// A size's row from its run's `summary.json` and the sampled cost.
fn row(uavs: u32, area: u8, summary: &serde_json::Value, cost: ProcessCost) -> anyhow::Result<ScaleRow> {
    let number = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    Ok(ScaleRow {
        uavs,
        mode: central(),
        received_bytes_per_agent_step: 0.0,
        heard_per_uav: None,
        area,
        steps: summary["steps"].as_u64().unwrap_or(0) as usize,
        steps_per_s: number(&summary["steps_per_s"]),
        ideal_steps_per_s: number(&summary["ideal_steps_per_s"]),
        cores: summary["cores"].as_u64().unwrap_or(1) as usize,
        render_cpu_ms: number(&summary["render_cpu_ms"]["median"]),
        detect_cpu_ms: number(&summary["detect_cpu_ms"]["median"]),
        render_ms: number(&summary["render_ms"]["median"]),
        detect_ms: number(&summary["detect_ms"]["median"]),
        coordination_overhead_ms: number(&summary["coordination_overhead_ms"]["median"]),
        steps_with_missing: summary["steps_with_missing"].as_u64().unwrap_or(0) as usize,
        timed_out_steps: 0,
        added: None,
        phases_ms: serde_json::from_value(summary["phases_ms"].clone()).context("summary.json: phases_ms")?,
        cost,
    })
}

/// `--grow`: `START+MORE@STEP` (`START` UAVs, then `MORE` from step `STEP` on), or `none`.
pub fn parse_grow(text: &str) -> Result<Option<(u32, u32, u64)>, String> {
    if text == "none" {
        return Ok(None);
    }
    let bad = || format!("{text:?}: expected START+MORE@STEP (e.g. 64+16@20) or none");
    let (sizes, at) = text.split_once('@').ok_or_else(bad)?;
    let (start, more) = sizes.split_once('+').ok_or_else(bad)?;
    let (start, more, at): (u32, u32, u64) =
        (start.parse().map_err(|_| bad())?, more.parse().map_err(|_| bad())?, at.parse().map_err(|_| bad())?);
    if start == 0 || more == 0 || start + more > convcao_process::security::MAX_AGENT_IDS {
        return Err(format!(
            "{text:?}: START and MORE ≥ 1, at most {} in all",
            convcao_process::security::MAX_AGENT_IDS
        ));
    }
    Ok(Some((start, more, at)))
}

/// Runs the benchmark and writes its results into `plan.out`.
pub fn command(plan: &ScalePlan) -> anyhow::Result<()> {
    if let Some((_, _, at)) = plan.grow
        && at + 1 >= plan.steps
    {
        bail!("--grow: step {at} is past the run's last ({})", plan.steps - 1);
    }
    let rows = bench(plan)?;
    let md = report::tables(&rows);
    std::fs::write(plan.out.join("scale.json"), serde_json::to_string_pretty(&rows)? + "\n")?;
    std::fs::write(plan.out.join("scale.md"), &md)?;
    report::chart(&rows)?.save_png(&plan.out.join("scale.png"))?;
    println!("{md}");
    println!("wrote {}: scale.json, scale.md, scale.png", plan.out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_swarms_fly_more_steps_and_large_ones_the_steps_given() {
        let plan = |steps, min_uav_steps| ScalePlan {
            sizes: vec![],
            steps,
            min_uav_steps,
            large_from: 8,
            seed: 0,
            out: PathBuf::new(),
            swarm: PathBuf::new(),
            insecure: false,
            no_shared_memory: false,
            grow: None,
            modes: vec![ScaleMode::Central],
        };
        let steps = |p: &ScalePlan| [1, 2, 3, 4, 16, 64].map(|n| p.steps_for(n));
        assert_eq!(steps(&plan(40, 640)), [640, 320, 214, 160, 40, 40]);
        assert_eq!(steps(&plan(40, 0)), [40; 6], "0: --steps everywhere");
        assert_eq!(steps(&plan(100, 640)), [640, 320, 214, 160, 100, 100]);
    }

    #[test]
    fn modes_are_named_and_parsed_back() {
        for name in ["central", "decentralised", "decentralised-matching", "decentralised-everyone"] {
            assert_eq!(ScaleMode::parse(name).unwrap().name(), name);
        }
        assert!(ScaleMode::parse("decentral").unwrap_err().contains("decentralised-matching"));
    }

    #[test]
    fn the_growth_option_is_parsed_or_refused_with_its_form() {
        assert_eq!(parse_grow("64+16@20"), Ok(Some((64, 16, 20))));
        assert_eq!(parse_grow("none"), Ok(None));
        for bad in ["64+16", "64@20", "x+1@2", "0+1@2", "200+100@2", ""] {
            assert!(parse_grow(bad).is_err(), "{bad:?} accepted");
        }
    }
}
