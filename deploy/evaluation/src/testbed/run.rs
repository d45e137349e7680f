//! One test-bed run: a method flies the swarm for the configured number of steps, J(k) recorded each step.

use super::world::World;
use convcao_agent::cao::perturb;
use convcao_agent::cao::signal::{SwarmSignal, footprint_ahead};
use convcao_agent::{Cao, CaoParams, ConstraintConfig, Constraints, ObstacleMap};
use convcao_proto::messages::Detection;
use convcao_proto::{MonitorPose, UavId};
use convcao_score::{ContributionConfig, UavStep, contributions};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How the swarm decides its next poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Every UAV stays at its start.
    Stay,
    /// Every UAV moves to a uniformly chosen valid candidate, drawn as Algorithm 2 draws them (m candidates,
    /// the same disc, α(k) and constraints).
    RandomWalk { params: CaoParams },
    /// Algorithms 1 + 2.
    ConvCao { params: CaoParams, contribution: ContributionConfig },
}

/// J(k) of a run and where the UAVs ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    pub j: Vec<f64>,
    pub trajectories: Vec<Vec<MonitorPose>>,
}

impl RunResult {
    /// Mean J over the last `n` steps.
    pub fn tail_mean(&self, n: usize) -> f64 {
        let tail = &self.j[self.j.len().saturating_sub(n)..];
        tail.iter().sum::<f64>() / tail.len().max(1) as f64
    }
}

/// Flies `method` in `world`. Deterministic: the same world and method give the same result.
pub fn run(world: &World, method: Method) -> RunResult {
    let n = world.config.uavs;
    let ids: Vec<UavId> = (0..n as u32).map(UavId).collect();
    let obstacles = ObstacleMap::new();
    let constraint_config = ConstraintConfig::default();
    let seed_of = |i: usize| world.method_seed ^ (0x9E37_79B9_7F4A_7C15u64.wrapping_mul(i as u64 + 1));
    let mut poses = world.starts.clone();
    let mut trajectories: Vec<Vec<MonitorPose>> = poses.iter().map(|p| vec![*p]).collect();
    let mut j = Vec::with_capacity(world.config.steps as usize);
    let (contribution_config, mut agents, mut walkers) = match method {
        Method::ConvCao { params, contribution } => (
            contribution,
            (0..n).map(|i| Cao::new(params, seed_of(i)).expect("valid parameters")).collect(),
            Vec::new(),
        ),
        Method::RandomWalk { .. } => (
            ContributionConfig::default(),
            Vec::new(),
            (0..n).map(|i| ChaCha8Rng::seed_from_u64(seed_of(i))).collect::<Vec<_>>(),
        ),
        Method::Stay => (ContributionConfig::default(), Vec::new(), Vec::new()),
    };
    let mut previous: Option<(Vec<MonitorPose>, Vec<Vec<Detection>>)> = None;
    for k in 0..world.config.steps {
        let detections: Vec<Vec<Detection>> = (0..n).map(|i| world.detect(i, &poses[i])).collect();
        let now = uav_steps(&ids, &poses, &detections);
        let before = previous.as_ref().map(|(p, d)| uav_steps(&ids, p, d)).unwrap_or_default();
        let scored = contributions(&now, &before, &contribution_config).expect("test-bed detections are valid");
        j.push(scored.report.j);
        let marginals: Vec<(UavId, f64)> = scored.contributions.iter().map(|c| (c.uav, c.marginal)).collect();

        let mut next = poses.clone();
        for i in 0..n {
            let others: Vec<MonitorPose> = (0..n).filter(|&o| o != i).map(|o| poses[o]).collect();
            let constraints = Constraints {
                config: constraint_config,
                area: &world.area,
                obstacles: &obstacles,
                altitude_m: World::altitude(i),
                others: &others,
            };
            next[i] = match method {
                Method::Stay => poses[i],
                Method::ConvCao { .. } => {
                    agents[i].observe(poses[i], scored.contributions[i].delta);
                    let ahead = footprint_ahead(World::altitude(i), world.camera.pitch_down());
                    agents[i].observe_swarm(SwarmSignal::of(ids[i], scored.report.j, &marginals, ahead));
                    agents[i].decide(poses[i], &constraints).target
                }
                Method::RandomWalk { params } => {
                    random_step(&mut walkers[i], &params, k, poses[i], &constraints).unwrap_or(poses[i])
                }
            };
        }
        previous = Some((poses, detections));
        poses = next;
        for (t, p) in trajectories.iter_mut().zip(&poses) {
            t.push(*p);
        }
    }
    RunResult { j, trajectories }
}

fn uav_steps<'a>(ids: &[UavId], poses: &[MonitorPose], detections: &'a [Vec<Detection>]) -> Vec<UavStep<'a>> {
    (0..ids.len()).map(|i| UavStep { uav: ids[i], pose: poses[i], detections: &detections[i] }).collect()
}

/// One random-walk step: m candidates as Algorithm 2 draws them, one valid one chosen uniformly.
fn random_step(
    rng: &mut ChaCha8Rng,
    params: &CaoParams,
    k: u64,
    current: MonitorPose,
    constraints: &Constraints<'_>,
) -> Option<MonitorPose> {
    let alpha = params.alpha.alpha(k);
    let (radius, yaw) = (params.step_m * alpha, params.yaw_step_rad * alpha);
    let valid: Vec<MonitorPose> = (0..params.candidates)
        .map(|_| perturb::draw(rng, params.sampling, radius, yaw))
        .map(|d| MonitorPose::new(current.x + d.dx, current.y + d.dy, current.yaw + d.dyaw))
        .filter(|c| constraints.check(&current, c, radius, yaw).is_ok())
        .collect();
    (!valid.is_empty()).then(|| valid[rng.random_range(0..valid.len())])
}
