//! The paper's semi-exhaustive baseline (its Fig. 5), run for real: at every step, [`CONFIGURATIONS`] random
//! swarm configurations within the same step bounds and constraints as Algorithm 2's candidates, each rendered
//! and detected at the same world time and scored with the same J; the swarm moves to the best. Centralised and
//! slow on purpose (every configuration costs one render and one detection per UAV): the yardstick, not a
//! method. (The authors' plotting script synthesised this curve instead of running it.)

use crate::fly::SharedDetector;
use anyhow::Context;
use convcao_agent::AgentNode;
use convcao_proto::MonitorPose;
use convcao_proto::messages::{Detection, PoseCommand};
use convcao_run_file::SwarmFile;
use convcao_score::{UavDetections, score};
use convcao_sim_server::lockstep::Lockstep as Sim;
use convcao_sim_server::traffic::Object;

/// Swarm configurations tried per step (the paper's 60).
pub const CONFIGURATIONS: usize = 60;

/// Chooses every UAV's next pose: the best of the configurations by measured J. A UAV without a valid
/// candidate keeps its pose in every configuration; a configuration with two UAVs closer than the minimum
/// separation is not tried. With no configuration to try, the swarm holds.
pub fn step(
    nodes: &mut [AgentNode<SharedDetector>],
    sim: &Sim,
    objects: &[Object],
    file: &SwarmFile,
) -> anyhow::Result<Vec<PoseCommand>> {
    let current: Vec<MonitorPose> =
        nodes.iter().map(|n| sim.state_of(n.uav()).map(|s| s.pose)).collect::<Option<_>>().context("a UAV left")?;
    let candidates: Vec<Vec<MonitorPose>> = nodes.iter_mut().map(|n| n.candidates(CONFIGURATIONS)).collect();
    let separation = file.constraints.min_separation_m;
    let mut best: Option<(f64, Vec<MonitorPose>)> = None;
    for c in 0..CONFIGURATIONS {
        let poses: Vec<MonitorPose> = candidates
            .iter()
            .zip(&current)
            .map(|(list, here)| if list.is_empty() { *here } else { list[c % list.len()] })
            .collect();
        let apart =
            poses.iter().enumerate().all(|(i, a)| poses[i + 1..].iter().all(|b| a.planar_distance(b) >= separation));
        if !apart {
            continue;
        }
        let mut seen: Vec<Vec<Detection>> = Vec::with_capacity(nodes.len());
        for (node, pose) in nodes.iter_mut().zip(&poses) {
            let frame = sim.frame_at(node.uav(), *pose, objects).context("a UAV left")?;
            seen.push(node.measure(&frame));
        }
        let views: Vec<UavDetections<'_>> =
            nodes.iter().zip(&seen).map(|(n, d)| UavDetections { uav: n.uav(), detections: d }).collect();
        let j = score(&views, &file.coordinator.score)?.j;
        if best.as_ref().is_none_or(|(b, _)| j > *b) {
            best = Some((j, poses));
        }
    }
    let targets = best.map_or(current, |(_, poses)| poses);
    Ok(nodes.iter_mut().zip(targets).filter_map(|(n, t)| n.command_to(t).map(|(command, _)| command)).collect())
}
