//! `summary.json`: the run in a few numbers, from the coordinator's run log and the agents' logs.

use convcao_coordinator::runlog::StepRecord;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    /// Mean J over the last 50 steps (all of them when fewer).
    pub final_j: f64,
    /// Mean J over the first 5 steps.
    pub initial_j: f64,
    pub steps: usize,
    pub uavs: u32,
    pub area: u8,
    pub seed: u64,
    /// Scored steps per second of wall time, from the first step's Δ to the last's.
    pub steps_per_s: f64,
    /// Per step, from the last member's detections being published to its Δ arriving (the coordination
    /// overhead: transport both ways and Algorithm 1), milliseconds.
    pub coordination_overhead_ms: Percentiles,
    /// One detection (inference, decode, NMS, localisation), milliseconds: wall time, and the CPU time of the
    /// agent's thread.
    pub detect_ms: Percentiles,
    pub detect_cpu_ms: Percentiles,
    /// Rendering one UAV's frame in the sim-server, milliseconds (from its `sim-summary.json`): wall time, and
    /// the CPU time of the rendering thread.
    pub render_ms: Percentiles,
    pub render_cpu_ms: Percentiles,
    /// The rate at which this machine's cores would run this swarm if the only work were each UAV's render and
    /// detection: cores / (n · (median render + median detection)), from this run's own medians of their CPU
    /// times. (Wall times would count the time a thread waited for a core as work: with more busy threads
    /// than cores, the ideal would fall with the very crowding it is meant to measure.)
    pub ideal_steps_per_s: f64,
    /// Cores the ideal rate counts.
    pub cores: usize,
    /// Where a step's time goes, from the three kinds of process's timelines ([`super::phases`]).
    pub phases_ms: super::phases::Phases,
    /// Steps where some member's detections missed the timeout.
    pub steps_with_missing: usize,
    /// Steps at which the membership changed.
    pub membership_changes: Vec<u64>,
    /// Refused messages at the coordinator by reason, and at the agents summed.
    pub rejected_by_coordinator: BTreeMap<String, u64>,
    /// Members whose reports kept failing the checks against the sim (the run log's last `flagged`).
    #[serde(default)]
    pub flagged: Vec<convcao_proto::UavId>,
    pub rejected_by_agents: BTreeMap<String, u64>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct Percentiles {
    pub median: f64,
    pub p90: f64,
    pub samples: usize,
}

impl Percentiles {
    pub fn of(mut v: Vec<f64>) -> Self {
        v.retain(|x| x.is_finite());
        if v.is_empty() {
            return Self::default();
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Self { median: at(0.5), p90: at(0.9), samples: v.len() }
    }
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() { 0.0 } else { v.iter().sum::<f64>() / v.len() as f64 }
}

/// One agent's times of one step, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentStepTimes {
    /// Detections published → Δ taken (NaN when Δ did not come).
    pub delta_latency: f64,
    pub detect: f64,
    /// NaN in logs written before it was recorded.
    pub detect_cpu: f64,
}

/// Per step, each agent's times.
pub type AgentTimings = BTreeMap<u64, Vec<AgentStepTimes>>;

/// The agents' per-step lines (`agents/agent-N.jsonl`), as loose JSON: their timings, and the sum of each
/// agent's last counters of refused messages.
pub fn read_agent_logs(dir: &Path) -> (AgentTimings, BTreeMap<String, u64>) {
    let mut by_step = AgentTimings::new();
    let mut rejected = BTreeMap::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return (by_step, rejected) };
    for entry in entries.flatten() {
        let Ok(text) = std::fs::read_to_string(entry.path()) else { continue };
        let mut last_rejected: Option<serde_json::Value> = None;
        for line in text.lines() {
            let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else { continue };
            let (Some(step), Some(detect)) = (v["step"].as_u64(), v["detect_ms"].as_f64()) else { continue };
            let delta_latency = v["delta_latency_ms"].as_f64().unwrap_or(f64::NAN);
            let detect_cpu = v["detect_cpu_ms"].as_f64().unwrap_or(f64::NAN);
            by_step.entry(step).or_default().push(AgentStepTimes { delta_latency, detect, detect_cpu });
            last_rejected = Some(v["rejected"].clone());
        }
        if let Some(serde_json::Value::Object(m)) = last_rejected {
            for (k, n) in m {
                *rejected.entry(k).or_default() += n.as_u64().unwrap_or(0);
            }
        }
    }
    (by_step, rejected)
}

/// The sim-server's render times from its `sim-summary.json`, wall and CPU (empty when it wrote none).
pub fn read_render_times(sim_summary: &Path) -> (Percentiles, Percentiles) {
    let Ok(text) = std::fs::read_to_string(sim_summary) else { return Default::default() };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else { return Default::default() };
    let times = |r: &serde_json::Value| match (r["median"].as_f64(), r["p90"].as_f64(), r["frames"].as_u64()) {
        (Some(median), Some(p90), Some(frames)) => Percentiles { median, p90, samples: frames as usize },
        _ => Percentiles::default(),
    };
    (times(&v["render_ms"]), times(&v["render_cpu_ms"]))
}

/// cores / (n · (render + detect)) steps per second for a swarm of `uavs` (a mean, when it changed); 0 when a
/// time is missing.
pub fn ideal_steps_per_s(cores: usize, uavs: f64, render_ms: f64, detect_ms: f64) -> f64 {
    let per_step_s = uavs * (render_ms + detect_ms) / 1e3;
    if per_step_s > 0.0 && render_ms > 0.0 && detect_ms > 0.0 { cores as f64 / per_step_s } else { 0.0 }
}

pub fn summarise(
    records: &[StepRecord],
    agents_dir: &Path,
    run: &convcao_process::config::RunSection,
    steps_per_s: f64,
    (render_ms, render_cpu_ms): (Percentiles, Percentiles),
    phases_ms: super::phases::Phases,
) -> Summary {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let j: Vec<f64> = records.iter().map(|r| r.j).collect();
    let (by_step, rejected_by_agents) = read_agent_logs(agents_dir);
    // The member that reported last waited only for the coordination itself: the step's smallest latency.
    let overhead: Vec<f64> = by_step
        .values()
        .filter_map(|v| v.iter().map(|t| t.delta_latency).filter(|l| l.is_finite()).min_by(f64::total_cmp))
        .collect();
    let detect_ms = Percentiles::of(by_step.values().flatten().map(|t| t.detect).collect());
    // The swarm's size, averaged over its steps (a swarm that grew mid-run has more frames to render late on).
    let members: Vec<f64> = records.iter().map(|r| r.members.len() as f64).collect();
    let mean_members = if members.is_empty() { run.uavs as f64 } else { mean(&members) };
    let detect_cpu_ms = Percentiles::of(by_step.values().flatten().map(|t| t.detect_cpu).collect());
    Summary {
        final_j: mean(&j[j.len().saturating_sub(50)..]),
        initial_j: mean(&j[..j.len().min(5)]),
        steps: records.len(),
        uavs: run.uavs,
        area: run.area,
        seed: run.seed,
        steps_per_s,
        coordination_overhead_ms: Percentiles::of(overhead),
        ideal_steps_per_s: ideal_steps_per_s(cores, mean_members, render_cpu_ms.median, detect_cpu_ms.median),
        detect_ms,
        detect_cpu_ms,
        render_ms,
        render_cpu_ms,
        cores,
        phases_ms,
        steps_with_missing: records.iter().filter(|r| !r.missing.is_empty()).count(),
        membership_changes: records
            .iter()
            .skip(1)
            .filter(|r| !r.joined.is_empty() || !r.left.is_empty())
            .map(|r| r.step)
            .collect(),
        rejected_by_coordinator: records.last().map(|r| r.rejected.clone()).unwrap_or_default(),
        flagged: records.last().map(|r| r.flagged.clone()).unwrap_or_default(),
        rejected_by_agents,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_small_sample() {
        let p = Percentiles::of(vec![5.0, 1.0, f64::NAN, 3.0, 2.0, 4.0]);
        assert_eq!((p.median, p.p90, p.samples), (3.0, 5.0, 5));
        assert_eq!(Percentiles::of(vec![]), Percentiles::default());
    }

    #[test]
    fn the_ideal_rate_is_the_cores_over_the_swarms_render_and_detection_work() {
        // 4 UAVs × (3 + 6) ms = 36 ms of work a step; 2 cores: 55.6 steps/s.
        assert!((ideal_steps_per_s(2, 4.0, 3.0, 6.0) - 2.0 / 0.036).abs() < 1e-9);
        assert_eq!(ideal_steps_per_s(2, 4.0, 0.0, 6.0), 0.0, "no render time measured: no ideal");
        let dir = std::env::temp_dir().join(format!("convcao-render-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("sim-summary.json");
        let sim = r#"{"steps": 3, "render_ms": {"median": 2.5, "p90": 4.0, "frames": 12},
                      "render_cpu_ms": {"median": 2.25, "p90": 3.0, "frames": 12}}"#;
        std::fs::write(&file, sim).unwrap();
        let (wall, cpu) = read_render_times(&file);
        assert_eq!(wall, Percentiles { median: 2.5, p90: 4.0, samples: 12 });
        assert_eq!(cpu, Percentiles { median: 2.25, p90: 3.0, samples: 12 });
        std::fs::write(&file, "not json").unwrap();
        assert_eq!(read_render_times(&file), Default::default());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
