//! Where a step's time goes: the sim-server's, the coordinator's and the agents' timelines of each step (wall
//! clock, µs, one host) joined into the time per phase of the lockstep.
//!
//! One step, for UAV i: the sim renders x_i's frame and publishes it → the frame reaches agent i → it detects
//! → its report reaches the coordinator → Algorithm 1 scores the step once every report is in → Δ(k) reaches
//! agent i → Algorithm 2 decides → the command reaches the sim, which advances the world once every command is
//! in. The per-UAV phases are medians over UAVs and steps. The step's *critical path* splits each step at the
//! moments the whole swarm waits on (the last frame out, the last report in, Δ out, the last command in):
//! those five are means, so they add up to the mean step.

use convcao_agent::AgentTimes;
use convcao_coordinator::runlog::StepRecord;
use convcao_proto::UavId;
use convcao_sim_server::service::timeline::{FrameTimes, StepTimes};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Steps left out at the start: connections and caches warming up.
pub const WARM_UP_STEPS: u64 = 3;

/// Medians over UAVs and steps, milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct PerUav {
    pub render: f64,
    /// Frame published by the sim → taken by the agent.
    pub frame_delivery: f64,
    pub detect: f64,
    /// Report published by the agent → stored by the coordinator.
    pub report_delivery: f64,
    /// Step scored (Algorithm 1 done) → Δ(k) taken by the agent; includes writing the run log.
    pub delta_delivery: f64,
    /// Δ(k) taken → the command published (Algorithm 2).
    pub decision: f64,
    /// Command published → taken by the sim.
    pub command_delivery: f64,
}

/// Means over steps, milliseconds; they add up to `step`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct CriticalPath {
    /// The step begins → its last frame is published (states, rendering, frames).
    pub frames_out: f64,
    /// → the last report reaches the coordinator (delivery and detection of the slowest member).
    pub last_report: f64,
    /// → the step is scored (Algorithm 1 and all Δ_i).
    pub scoring: f64,
    /// → the last command reaches the sim (log, Δ delivery, decisions, command delivery).
    pub last_command: f64,
    /// → the next step begins (pacing, physics, the sim's loop).
    pub advance: f64,
    pub step: f64,
}

/// Bytes per step on each link of the lockstep, as published (means over steps). Every message goes through
/// the router: into it once from its publisher, out of it once per subscriber.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Traffic {
    /// Frames (each to its own agent).
    pub sim_to_agents: f64,
    /// The tick (to the coordinator).
    pub sim_to_coordinator: f64,
    /// Every UAV's state (no member of a run subscribes: they reach the router only).
    pub sim_states: f64,
    /// Detection reports.
    pub agents_to_coordinator: f64,
    /// Δ(k), once into the router and out once to each member (and to the launcher's observer).
    pub coordinator_to_agents: f64,
    /// Commands.
    pub agents_to_sim: f64,
    /// Everything into the router, and out of it.
    pub router_in: f64,
    pub router_out: f64,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Phases {
    pub per_uav: PerUav,
    pub critical_path: CriticalPath,
    pub bytes_per_step: Traffic,
    /// Steps whose timelines were complete in all three (after the warm-up).
    pub steps: usize,
}

/// One agent log line's timing: its UAV, step, detection time (ms) and moments.
pub type AgentTiming = (UavId, u64, f64, AgentTimes);

/// The phases of the steps all three timelines cover, past [`WARM_UP_STEPS`].
pub fn phases(sim: &[StepTimes], records: &[StepRecord], agents: &[AgentTiming]) -> Phases {
    let by_step: BTreeMap<u64, &StepRecord> =
        records.iter().filter(|r| r.timeline.is_some()).map(|r| (r.step, r)).collect();
    let agent: BTreeMap<(UavId, u64), (f64, AgentTimes)> =
        agents.iter().map(|&(uav, step, detect, t)| ((uav, step), (detect, t))).collect();
    let ms = |from: u64, to: u64| (to as f64 - from as f64) / 1e3;
    let mut per: [Vec<f64>; 7] = Default::default();
    let mut path: Vec<[f64; 6]> = Vec::new();
    let mut traffic: Vec<Traffic> = Vec::new();
    for (k, s) in sim.iter().enumerate() {
        let Some(record) = by_step.get(&s.step) else { continue };
        let Some(scored) = &record.timeline else { continue };
        if s.step < WARM_UP_STEPS || s.frames.is_empty() || s.commands.is_empty() {
            continue;
        }
        let reports: BTreeMap<UavId, u64> = scored.reports_us.iter().copied().collect();
        let mut t = Traffic {
            sim_to_agents: s.frames.iter().map(|f| f.bytes as f64).sum(),
            sim_to_coordinator: s.tick_bytes as f64,
            sim_states: s.state_bytes as f64,
            coordinator_to_agents: scored.delta_bytes as f64,
            ..Traffic::default()
        };
        for &FrameTimes { uav, .. } in &s.frames {
            if let Some((_, a)) = agent.get(&(uav, s.step)) {
                t.agents_to_coordinator += a.report_bytes as f64;
                t.agents_to_sim += a.command_bytes as f64;
            }
        }
        let members = s.frames.len() as f64;
        let shared = t.sim_to_agents + t.sim_to_coordinator + t.agents_to_coordinator + t.agents_to_sim;
        t.router_in = shared + t.sim_states + t.coordinator_to_agents;
        t.router_out = shared + (members + 1.0) * t.coordinator_to_agents;
        traffic.push(t);
        let commands: BTreeMap<UavId, u64> = s.commands.iter().copied().collect();
        for &FrameTimes { uav, render_ms, published_us: published, .. } in &s.frames {
            per[0].push(render_ms);
            let Some(&(detect, a)) = agent.get(&(uav, s.step)) else { continue };
            per[1].push(ms(published, a.frame_us));
            per[2].push(detect);
            if let Some(&at) = reports.get(&uav) {
                per[3].push(ms(a.report_us, at));
            }
            if let Some(delta) = a.delta_us {
                per[4].push(ms(scored.scored_us, delta));
                if let Some(command) = a.command_us {
                    per[5].push(ms(delta, command));
                    if let Some(&at) = commands.get(&uav) {
                        per[6].push(ms(command, at));
                    }
                }
            }
        }
        // The critical path needs the next step's start.
        let Some(next) = sim.get(k + 1).filter(|n| n.step == s.step + 1) else { continue };
        let last_frame = s.frames.iter().map(|f| f.published_us).max().unwrap_or(s.started_us);
        let last_report = scored.reports_us.iter().map(|r| r.1).max().unwrap_or(last_frame);
        let last_command = s.commands.iter().map(|c| c.1).max().unwrap_or(scored.scored_us);
        path.push([
            ms(s.started_us, last_frame),
            ms(last_frame, last_report),
            ms(last_report, scored.scored_us),
            ms(scored.scored_us, last_command),
            ms(last_command, next.started_us),
            ms(s.started_us, next.started_us),
        ]);
    }
    let median = |v: &mut Vec<f64>| super::summary::Percentiles::of(std::mem::take(v)).median;
    let mean =
        |i: usize| if path.is_empty() { 0.0 } else { path.iter().map(|p| p[i]).sum::<f64>() / path.len() as f64 };
    Phases {
        per_uav: PerUav {
            render: median(&mut per[0]),
            frame_delivery: median(&mut per[1]),
            detect: median(&mut per[2]),
            report_delivery: median(&mut per[3]),
            delta_delivery: median(&mut per[4]),
            decision: median(&mut per[5]),
            command_delivery: median(&mut per[6]),
        },
        critical_path: CriticalPath {
            frames_out: mean(0),
            last_report: mean(1),
            scoring: mean(2),
            last_command: mean(3),
            advance: mean(4),
            step: mean(5),
        },
        bytes_per_step: mean_traffic(&traffic),
        steps: path.len(),
    }
}

fn mean_traffic(steps: &[Traffic]) -> Traffic {
    let n = steps.len().max(1) as f64;
    let sum = |f: fn(&Traffic) -> f64| steps.iter().map(f).sum::<f64>() / n;
    Traffic {
        sim_to_agents: sum(|t| t.sim_to_agents),
        sim_to_coordinator: sum(|t| t.sim_to_coordinator),
        sim_states: sum(|t| t.sim_states),
        agents_to_coordinator: sum(|t| t.agents_to_coordinator),
        coordinator_to_agents: sum(|t| t.coordinator_to_agents),
        agents_to_sim: sum(|t| t.agents_to_sim),
        router_in: sum(|t| t.router_in),
        router_out: sum(|t| t.router_out),
    }
}

/// The sim-server's timeline (`sim-steps.jsonl`); lines that do not parse are skipped.
pub fn read_sim_timeline(path: &Path) -> Vec<StepTimes> {
    let Ok(text) = std::fs::read_to_string(path) else { return Vec::new() };
    text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect()
}

/// The agents' timings from their logs (`agents/agent-N.jsonl`); lines without a timeline are skipped.
pub fn read_agent_timings(dir: &Path) -> Vec<AgentTiming> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return out };
    for entry in entries.flatten() {
        let Ok(text) = std::fs::read_to_string(entry.path()) else { continue };
        for line in text.lines() {
            let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else { continue };
            let (Some(uav), Some(step), Some(detect)) =
                (v["uav"].as_u64(), v["step"].as_u64(), v["detect_ms"].as_f64())
            else {
                continue;
            };
            let Ok(times) = serde_json::from_value::<AgentTimes>(v["timeline"].clone()) else { continue };
            out.push((UavId(uav as u32), step, detect, times));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_coordinator::runlog::ScoredTimes;

    fn record(step: u64, reports_us: Vec<(UavId, u64)>, scored_us: u64) -> StepRecord {
        let text = format!(
            r#"{{"step":{step},"j":1.0,"unique_objects":1,"detections":1,"members":[],"joined":[],"left":[],
               "missing":[],"uavs":[],"wait_ms":0,"compute_ms":0,"rejected":{{}}}}"#
        );
        let mut r: StepRecord = serde_json::from_str(&text).unwrap();
        r.timeline = Some(ScoredTimes { reports_us, scored_us, delta_bytes: 50 });
        r
    }

    fn frame(uav: u32, render_ms: f64, published_us: u64) -> FrameTimes {
        FrameTimes {
            uav: UavId(uav),
            render_ms,
            render_cpu_ms: render_ms,
            started_us: 0,
            encoded_us: 0,
            handed_over_us: 0,
            published_us,
            bytes: 1000,
        }
    }

    /// Two UAVs, one step every 10 ms (µs offsets within step k start at 10 000 · k).
    fn run(steps: u64) -> (Vec<StepTimes>, Vec<StepRecord>, Vec<AgentTiming>) {
        let (mut sim, mut records, mut agents) = (vec![], vec![], vec![]);
        for k in 0..steps {
            let t = 10_000 * k;
            sim.push(StepTimes {
                step: k,
                started_us: t,
                frames: vec![frame(0, 2.0, t + 2_000), frame(1, 2.5, t + 3_000)],
                commands: vec![(UavId(0), t + 8_000), (UavId(1), t + 8_500)],
                advanced_us: t + 8_600,
                state_bytes: 80,
                tick_bytes: 30,
            });
            records.push(record(k, vec![(UavId(0), t + 5_000), (UavId(1), t + 6_000)], t + 6_500));
            for (uav, frame_at) in [(0, t + 2_100), (1, t + 3_200)] {
                let a = AgentTimes {
                    frame_us: frame_at,
                    report_us: frame_at + 2_500,
                    delta_us: Some(t + 7_000),
                    command_us: Some(t + 7_400),
                    report_bytes: 200 + 100 * uav as usize,
                    command_bytes: 32,
                    received_bytes: 0,
                };
                agents.push((UavId(uav), k, 2.5, a));
            }
        }
        (sim, records, agents)
    }

    #[test]
    fn the_phases_come_from_the_three_timelines_and_the_path_adds_up_to_the_step() {
        let (sim, records, agents) = run(10);
        let p = phases(&sim, &records, &agents);
        // Steps 3..=8: step 9 has no next step to end it, and the first three warm up.
        assert_eq!(p.steps, 6);
        let c = p.critical_path;
        assert_eq!((c.frames_out, c.last_report, c.scoring, c.last_command, c.advance), (3.0, 3.0, 0.5, 2.0, 1.5));
        assert!((c.frames_out + c.last_report + c.scoring + c.last_command + c.advance - c.step).abs() < 1e-9);
        assert_eq!(c.step, 10.0);
        let u = p.per_uav;
        assert_eq!(u.frame_delivery, 0.2, "median of 0.1 and 0.2 ms, the upper one of an even count");
        assert_eq!(u.report_delivery, 0.4, "UAV 0: 4.6 → 5.0 ms; UAV 1: 5.7 → 6.0 ms");
        assert_eq!((u.delta_delivery, u.decision), (0.5, 0.4));
        assert_eq!(u.command_delivery, 1.1, "UAV 0: 7.4 → 8.0 ms; UAV 1: 7.4 → 8.5 ms");
        assert_eq!((u.render, u.detect), (2.5, 2.5));
        let b = p.bytes_per_step;
        assert_eq!((b.sim_to_agents, b.agents_to_coordinator, b.agents_to_sim), (2000.0, 500.0, 64.0));
        assert_eq!((b.sim_to_coordinator, b.sim_states, b.coordinator_to_agents), (30.0, 80.0, 50.0));
        assert_eq!(b.router_in, 2000.0 + 30.0 + 500.0 + 64.0 + 80.0 + 50.0);
        assert_eq!(b.router_out, 2000.0 + 30.0 + 500.0 + 64.0 + 3.0 * 50.0, "Δ to both members and the observer");
    }

    #[test]
    fn a_step_missing_from_any_timeline_is_left_out() {
        let (sim, mut records, mut agents) = run(10);
        records.retain(|r| r.step != 5);
        agents.retain(|a| a.1 != 6);
        let p = phases(&sim, &records, &agents);
        assert_eq!(p.steps, 5, "step 5 has no scoring moment; step 6's path needs no agent line");
        assert_eq!(phases(&[], &records, &agents), Phases::default());
    }
}
