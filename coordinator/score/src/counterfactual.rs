//! Algorithm 1 of the paper: every UAV's contribution Δ_i(k) to the swarm's score.
//!
//! With J(k) the score of all current detections and J_cf,i(k) the score with UAV i's detections of step k
//! replaced by its detections of step k−1 (everyone else's stay at k; no extra flight is needed):
//!
//! ```text
//! Δ_i(k) = (J(k) − J_cf,i(k)) / max(‖W·(x_i(k) − x_i(k−1))‖, ε)      (paper, Algorithm 1 line 3)
//! Δ_i(k) =  J(k) − J_cf,i(k)                                          (the authors' code)
//! ```
//!
//! Moving traffic biases J − J_cf,i: an object that UAV i saw at k−1 and another UAV sees at k has moved
//! since, so i's stale detection no longer matches and J_cf,i counts the object twice; Δ_i then drifts
//! negative wherever views overlap on traffic. [`Counterfactual::MarginalDifference`] avoids the stale match by
//! comparing same-time scores only — i's marginal contribution m_i(k) = J(k) − J_−i(k) (J with i left out)
//! against m_i(k−1) — and replaces J − J_cf,i by m_i(k) − m_i(k−1). With static objects the two agree
//! whenever i's two views touch the same objects; the run file chooses (`[coordinator] counterfactual`), and the
//! paper suite flies both (`docs/EXPERIMENTS.md`).
//!
//! W weights metres against radians: ‖W·Δx‖² = Δx² + Δy² + (w_ψ·Δψ)², Δψ wrapped to (−π, π].
//! The n counterfactuals reuse the scored scene (see `Scene::replacement_loss`): each costs work in
//! proportion to the objects UAV i touches, not a full re-scoring.

use crate::{Scene, ScoreConfig, ScoreError, ScoreReport, UavDetections};
use convcao_proto::messages::Detection;
use convcao_proto::{MonitorPose, UavId};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// How the difference J − J_cf,i becomes Δ_i.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum DeltaMode {
    /// The paper: divided by the weighted step norm, guarded below by ε.
    NormDivided {
        /// w_ψ, metres per radian. 20 m/rad makes a full 10° yaw step weigh like a full 3.5 m step.
        yaw_weight_m_per_rad: f64,
        /// ε, weighted metres.
        epsilon: f64,
    },
    /// The authors' code: the plain difference.
    Undivided,
}

impl DeltaMode {
    pub const PAPER: DeltaMode = DeltaMode::NormDivided { yaw_weight_m_per_rad: 20.0, epsilon: 0.05 };

    /// ‖W·(to − from)‖ for this mode's weight (the paper's weight when undivided, for reporting).
    pub fn step_norm(&self, from: &MonitorPose, to: &MonitorPose) -> f64 {
        let w = match *self {
            DeltaMode::NormDivided { yaw_weight_m_per_rad, .. } => yaw_weight_m_per_rad,
            DeltaMode::Undivided => 20.0,
        };
        let (dx, dy, dpsi) = (to.x - from.x, to.y - from.y, to.yaw_difference(from));
        (dx * dx + dy * dy + (w * dpsi) * (w * dpsi)).sqrt()
    }

    /// Δ_i from the difference J − J_cf,i (or m_i(k) − m_i(k−1)) and the step norm.
    pub(crate) fn delta(&self, difference: f64, norm: f64) -> f64 {
        match *self {
            DeltaMode::NormDivided { epsilon, .. } => difference / norm.max(epsilon),
            DeltaMode::Undivided => difference,
        }
    }
}

/// Which counterfactual the difference is taken against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Counterfactual {
    /// The paper: J(k) − J_cf,i(k), i's detections of k−1 in place of its detections of k.
    #[default]
    PreviousDetections,
    /// m_i(k) − m_i(k−1) with m_i = J − J_−i: same-time scores only, unbiased by moving objects.
    MarginalDifference,
}

/// Parameters of Algorithm 1 (the `[coordinator]` section of the run's file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContributionConfig {
    pub score: ScoreConfig,
    pub delta: DeltaMode,
    pub counterfactual: Counterfactual,
}

/// The project's default is not the paper's form. Over the city with moving traffic the paper's
/// Δ_i = (J − J_cf,i)/max(‖W·Δx_i‖, ε) fed J_i a random walk: J_cf,i double-counts what moved, dividing by a
/// near-zero step multiplies that noise by up to 1/ε = 20, and J_i, a running sum of noisy terms, drifts with
/// every step. The marginal difference undivided, Δ_i(k) = m_i(k) − m_i(k−1) with m_i = J − J_−i, telescopes:
/// J_i(k) = m_i(k) + const, UAV i's own marginal contribution measured at its current pose, so nothing
/// accumulates. Measured on development seeds 100–107, 4 UAVs, 200 steps (mean final J, area #1 / #2 / #3):
/// paper form 51.5 / 90.1 / 35.3, this form with the paper's T = 30 63.4 / – / –, with T = 60 (see
/// `CaoParams`) 68.6 / 104.4 / 43.0. [`ContributionConfig::paper`] keeps the paper's form.
impl Default for ContributionConfig {
    fn default() -> Self {
        Self {
            score: ScoreConfig::default(),
            delta: DeltaMode::Undivided,
            counterfactual: Counterfactual::MarginalDifference,
        }
    }
}

impl ContributionConfig {
    /// Refuses a radius or an ε out of range (they would fail every step, or make Δ NaN): the field, relative
    /// to the section, and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let range = |field: &'static str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err((field, format!("{v} is outside {lo}..={hi}")))
            }
        };
        range("score.match_radius_m", self.score.match_radius_m, 0.01, 100.0)?;
        if let DeltaMode::NormDivided { yaw_weight_m_per_rad, epsilon } = self.delta {
            range("delta.yaw_weight_m_per_rad", yaw_weight_m_per_rad, 0.0, 1e4)?;
            // ε = 0 divides a zero step by zero.
            range("delta.epsilon", epsilon, 1e-6, 1e3)?;
        }
        Ok(())
    }

    /// The paper's Algorithm 1: i's previous detections as the counterfactual, Δ divided by the step norm.
    pub fn paper() -> Self {
        Self {
            score: ScoreConfig::default(),
            delta: DeltaMode::PAPER,
            counterfactual: Counterfactual::PreviousDetections,
        }
    }
}

/// What one UAV reported for one step: x_i(k) and y_i(k).
#[derive(Debug, Clone, Copy)]
pub struct UavStep<'a> {
    pub uav: UavId,
    pub pose: MonitorPose,
    pub detections: &'a [Detection],
}

/// Algorithm 1's output for one UAV.
#[derive(Debug, Clone, PartialEq)]
pub struct UavContribution {
    pub uav: UavId,
    /// J_cf,i(k) (J with i's detections of k−1 in place of those of k; without a previous step, J with UAV i
    /// left out), where Δ_i is taken against it. With [`Counterfactual::MarginalDifference`] Δ_i does not use
    /// it and it is not computed: it was the costliest of three counterfactual scorings per UAV, half of
    /// Algorithm 1's time (BENCHMARKS.md).
    pub counterfactual_j: Option<f64>,
    /// ‖W·(x_i(k) − x_i(k−1))‖, when UAV i has a previous step.
    pub step_norm: Option<f64>,
    /// Δ_i(k), when UAV i has a previous step.
    pub delta: Option<f64>,
    /// m_i(k) = J(k) − J_−i(k): what the swarm would lose without UAV i's detections of step k. Agents use it
    /// to tell a UAV that contributes nothing (another UAV sees all it sees, better) from one that does.
    pub marginal: f64,
}

/// J(k) and every Δ_i(k).
#[derive(Debug, Clone, PartialEq)]
pub struct StepScore {
    pub report: ScoreReport,
    /// One entry per current UAV, in increasing id order.
    pub contributions: Vec<UavContribution>,
}

/// Runs Algorithm 1 on the current and previous steps. UAVs only in `previous` (they left) are ignored;
/// UAVs only in `current` (they joined) get no Δ.
pub fn contributions(
    current: &[UavStep<'_>],
    previous: &[UavStep<'_>],
    config: &ContributionConfig,
) -> Result<StepScore, ScoreError> {
    let views: Vec<UavDetections<'_>> =
        current.iter().map(|u| UavDetections { uav: u.uav, detections: u.detections }).collect();
    let scene = Scene::new(&views, &config.score)?;
    let before: HashMap<UavId, &UavStep<'_>> = previous.iter().map(|u| (u.uav, u)).collect();
    let previous_scene = match config.counterfactual {
        Counterfactual::MarginalDifference if !previous.is_empty() => {
            let views: Vec<UavDetections<'_>> =
                previous.iter().map(|u| UavDetections { uav: u.uav, detections: u.detections }).collect();
            Some(Scene::new(&views, &config.score)?)
        }
        _ => None,
    };
    let j = scene.report().j;
    let mut out: Vec<UavContribution> = Vec::with_capacity(current.len());
    for now in current {
        let prev = before.get(&now.uav);
        let step_norm = prev.map(|p| config.delta.step_norm(&p.pose, &now.pose));
        let marginal = scene.replacement_loss(now.uav, &[])?;
        let (difference, counterfactual_j) = match (&previous_scene, prev) {
            // m_i(k) − m_i(k−1); m_i = the loss of leaving i out.
            (Some(earlier), Some(_)) => (marginal - earlier.replacement_loss(now.uav, &[])?, None),
            // J − J_cf,i; with nothing to put in i's place, that is m_i.
            _ => {
                let loss = match prev {
                    Some(p) => scene.replacement_loss(now.uav, p.detections)?,
                    None => marginal,
                };
                (loss, Some(j - loss))
            }
        };
        out.push(UavContribution {
            uav: now.uav,
            counterfactual_j,
            step_norm,
            delta: step_norm.map(|norm| config.delta.delta(difference, norm)),
            marginal,
        });
    }
    out.sort_by_key(|c| c.uav);
    Ok(StepScore { report: scene.report().clone(), contributions: out })
}

/// One step as the run log keeps it: J(k), its unique objects and detections, and per UAV Δ_i(k), m_i(k) and
/// the own score s_i(k).
#[derive(Debug, Clone, PartialEq)]
pub struct ScoredStep {
    pub j: f64,
    pub unique_objects: usize,
    pub detections: usize,
    /// One entry per current UAV, in increasing id order.
    pub uavs: Vec<UavScore>,
}

/// What Algorithm 1 gives one UAV for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavScore {
    pub uav: UavId,
    /// Δ_i(k), when UAV i has a previous step.
    pub delta: Option<f64>,
    /// m_i(k) = J(k) − J_−i(k).
    pub marginal: f64,
    /// s_i(k): the confidence of the objects UAV i sees best (see [`ScoreReport::own_scores`]).
    pub own_score: f64,
}

/// Algorithm 1 over one step's measurements and the previous step's: what the coordinator logs and sends.
/// The coordinator's lockstep and the replay of a run log both score through here.
pub fn score_step(
    current: &[UavStep<'_>],
    previous: &[UavStep<'_>],
    config: &ContributionConfig,
) -> Result<ScoredStep, ScoreError> {
    let StepScore { report, contributions } = contributions(current, previous, config)?;
    let uavs = contributions
        .iter()
        .map(|c| UavScore {
            uav: c.uav,
            delta: c.delta,
            marginal: c.marginal,
            own_score: report.own_scores.iter().find(|(id, _)| *id == c.uav).map_or(0.0, |(_, s)| *s),
        })
        .collect();
    Ok(ScoredStep { j: report.j, unique_objects: report.unique_objects, detections: report.detections, uavs })
}
