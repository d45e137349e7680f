//! Algorithm 2 of the paper: the distributed decision of one UAV.
//!
//! Each step k, with Δ_i(k) from the coordinator for the pose x_i(k) the UAV measured at:
//!
//! 1. J_i(k) = J_i(k−1) + Δ_i(k)                       — the UAV's local objective ([`Cao::observe`]);
//! 2. Ĵ_i(x) = θᵀφ(x), φ a cubic polynomial            — see [`basis`];
//! 3. θ* = argmin Σ_{last T} (θᵀφ(x_i(ℓ)) − J_i(ℓ))²   — see [`estimator`];
//! 4. δx^(1..m): m random perturbations, planar offset in a disc of radius ρ and yaw change within ±ψ̄
//!    (see [`perturb`]);
//! 5. drop the candidates x_i(k) + α(k)·δx^(j) that break a constraint;
//! 6. j* = argmax_j Ĵ_i(x_i(k) + α(k)·δx^(j));
//! 7. x_i(k+1) = x_i(k) + α(k)·δx^(j*), or x_i(k) when no candidate is valid ([`Cao::decide`]).
//!
//! Beyond the paper, both off in [`CaoParams::paper`]: [`relocate`] sends a UAV that contributes nothing to the
//! least-watched ground, and [`redundancy`] marks down candidates that look where another UAV looks. Both read
//! only the coordinator's few numbers per step ([`signal`]).
//!
//! [`CaoParams::paper`] is the paper's: T = 30, m = 40, ρ = 3.5 m, ψ̄ = 10°, α(k) = 1.1 − k/300 (floored at 0.1), cubic φ.
//! [`CaoParams::authors_code`] gives what the authors' Python code does instead, for comparison.
//! Every random draw comes from the generator seeded in [`Cao::new`]: same seed, same decisions.

pub mod basis;
pub mod estimator;
pub mod gcv;
pub mod perturb;
pub mod redundancy;
pub mod relocate;
pub mod signal;
pub mod trust;

use crate::constraints::{Constraints, Violation};
use basis::{Basis, BasisConfig, Normalisation, YawEncoding};
use convcao_proto::MonitorPose;
use estimator::{Estimator, Ridge};
use perturb::{AlphaSchedule, DiscSampling};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use redundancy::RedundancyParams;
use relocate::{Ground, Relocation, RelocationParams, Verdict};
use serde::{Deserialize, Serialize};
use signal::SwarmSignal;
use std::collections::VecDeque;
use thiserror::Error;
use trust::{TrustRegion, TrustRegionParams};

/// Hyper-parameters of Algorithm 2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaoParams {
    /// T: samples in the estimator's window.
    pub window: usize,
    /// m: perturbations drawn per step.
    pub candidates: usize,
    /// ρ: radius of the planar perturbation disc at α = 1, metres.
    pub step_m: f64,
    /// ψ̄: largest yaw change at α = 1, radians.
    pub yaw_step_rad: f64,
    pub alpha: AlphaSchedule,
    pub sampling: DiscSampling,
    pub basis: BasisConfig,
    /// λ: ridge weight per sample; 0 for minimum-norm least squares. Unused with `ridge_selection = "gcv"`.
    pub ridge: f64,
    /// `fixed`: λ = `ridge`; `gcv`: λ chosen at every decision by generalised cross-validation ([`gcv`]).
    pub ridge_selection: RidgeSelection,
    /// Relocation of a UAV that contributes nothing ([`relocate`]).
    pub relocation: RelocationParams,
    /// The redundancy term of the choice rule ([`redundancy`]).
    pub redundancy: RedundancyParams,
    /// An adaptive step size in place of α(k) ([`trust`]).
    pub trust_region: TrustRegionParams,
    /// γ: sample ℓ of the window weighs γ^(k−ℓ) in the fit (1: every sample alike, the paper).
    pub forgetting: f64,
}

/// The paper's settings with a window of T = 60 samples instead of 30 and a stride of ρ = 5 m instead of 3.5:
/// - with the coordinator's default Δ (J_i is then UAV i's marginal contribution, measured with detection and
///   traffic noise at every step), twice the samples average the noise down; on development seeds 100–107 it
///   raised the mean final J over area #1 from 63.4 to 68.6 (T = 90: 68.9);
/// - the operational areas are 120–270 m across and the good poses in them far apart; on development seeds
///   100–115 the longer stride raised the mean final J over area #1 from 68.6 to 71.6 and over area #3 from
///   57.3 to 60.9, and left area #2 the same (99.6 → 97.6, within its seed-to-seed noise). ρ = 4.5 m and
///   m = 60 candidates did no better;
/// - the ridge λ chosen at every decision by generalised cross-validation ([`RidgeSelection::Gcv`]).
///
/// [`CaoParams::paper`] keeps the paper's.
impl Default for CaoParams {
    fn default() -> Self {
        Self {
            window: 60,
            step_m: 5.0,
            ridge_selection: RidgeSelection::Gcv,
            relocation: RelocationParams::default(),
            ..Self::paper()
        }
    }
}

/// How the estimator's ridge λ is set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RidgeSelection {
    /// `CaoParams::ridge`, as given (the paper's fit, with a numerical safeguard).
    Fixed,
    /// Generalised cross-validation at every decision: a fixed small λ lets the cubic interpolate the noise
    /// while the window holds about as many samples as φ has terms (J dips between steps 10 and 25 of a run).
    /// Measured in the city, 4 UAVs, 200 steps, mean final J against `Fixed`: development seeds (100–131 on
    /// area #3, 100–123 on #1 and #2) 59.19 → 62.34 / 67.53 → 77.02 / 95.03 → 100.63; the report's seeds 0–39
    /// 60.07 → 60.81 (#3, 21 of 40 better), 72.10 → 77.96 (#1, 29 of 40), 105.42 → 107.42 (#2, 23 of 40).
    /// The default since the paper suite was flown with it (results/REPORT.md).
    #[default]
    Gcv,
}

/// Why a parameter set was refused.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("algorithm parameter `{field}`: {reason}")]
pub struct ParamError {
    pub field: &'static str,
    pub reason: String,
}

impl CaoParams {
    /// The paper's settings (RA-L 2020, Sec. IV).
    pub fn paper() -> Self {
        Self {
            window: 30,
            candidates: 40,
            step_m: 3.5,
            yaw_step_rad: 10f64.to_radians(),
            alpha: AlphaSchedule::PAPER,
            sampling: DiscSampling::AreaUniform,
            basis: BasisConfig::default(),
            // With locally normalised features the ridge is only a numerical safeguard: on the test bed's
            // held-out seeds 100–199, λ from 1e-3 down to 1e-7 moved the result by < 0.03 of the optimum,
            // with lighter weights slightly ahead (a heavier ridge flattens the extrapolation that drives
            // the ascent).
            ridge: 1e-6,
            ridge_selection: RidgeSelection::Fixed,
            relocation: RelocationParams::OFF,
            redundancy: RedundancyParams::OFF,
            trust_region: TrustRegionParams::OFF,
            forgetting: 1.0,
        }
    }

    /// What the authors' published code does (docs/ALGORITHM.md, *What the authors' code does*): 70 candidates,
    /// radius-uniform offsets, yaw within ±5°·α, α = linspace(1, 0.1, steps), raw unnormalised features,
    /// raw yaw, unregularised minimum-norm least squares. (Δ undivided is the coordinator's side.)
    pub fn authors_code(steps: u64) -> Self {
        Self {
            window: 30,
            candidates: 70,
            step_m: 3.5,
            yaw_step_rad: 5f64.to_radians(),
            alpha: AlphaSchedule::Linear { from: 1.0, to: 0.1, steps },
            sampling: DiscSampling::RadiusUniform,
            basis: BasisConfig { degree: 3, yaw: YawEncoding::Raw, normalisation: Normalisation::Raw },
            ridge: 0.0,
            ridge_selection: RidgeSelection::Fixed,
            relocation: RelocationParams::OFF,
            redundancy: RedundancyParams::OFF,
            trust_region: TrustRegionParams::OFF,
            forgetting: 1.0,
        }
    }

    pub fn validate(&self) -> Result<(), ParamError> {
        let bad = |field, reason: String| Err(ParamError { field, reason });
        if !(1..=10_000).contains(&self.window) {
            return bad("window", format!("{} is outside 1..=10000", self.window));
        }
        if !(1..=100_000).contains(&self.candidates) {
            return bad("candidates", format!("{} is outside 1..=100000", self.candidates));
        }
        if !(self.step_m > 0.0 && self.step_m <= 1000.0) {
            return bad("step_m", format!("{} is not in (0, 1000] m", self.step_m));
        }
        if !(self.yaw_step_rad >= 0.0 && self.yaw_step_rad <= std::f64::consts::PI) {
            return bad("yaw_step_rad", format!("{} is not in [0, π]", self.yaw_step_rad));
        }
        if !(self.alpha.minimum() > 0.0 && self.alpha.alpha(0).is_finite() && self.alpha.alpha(0) <= 10.0) {
            return bad("alpha", format!("{:?} must stay within (0, 10]", self.alpha));
        }
        if !(1..=6).contains(&self.basis.degree) {
            return bad("basis.degree", format!("{} is outside 1..=6", self.basis.degree));
        }
        if !(self.ridge >= 0.0 && self.ridge.is_finite()) {
            return bad("ridge", format!("{} is not a finite non-negative number", self.ridge));
        }
        self.relocation.validate().or_else(|(field, reason)| bad(field, reason))?;
        self.redundancy.validate().or_else(|(field, reason)| bad(field, reason))?;
        self.trust_region.validate().or_else(|(field, reason)| bad(field, reason))?;
        if !(self.forgetting > 0.0 && self.forgetting <= 1.0) {
            return bad("forgetting", format!("{} is not in (0, 1]", self.forgetting));
        }
        Ok(())
    }
}

/// What one decision did.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// x_i(k+1).
    pub target: MonitorPose,
    /// True when no candidate was valid and the UAV holds its pose.
    pub held: bool,
    /// Ĵ_i(x_i(k+1)); Ĵ_i(x_i(k)) when holding.
    pub predicted: f64,
    /// α(k) used.
    pub alpha: f64,
    /// Candidates that passed every constraint.
    pub valid: usize,
    /// Candidates refused, by the first constraint they broke.
    pub rejected: Vec<(Violation, usize)>,
}

/// The state of Algorithm 2 on one UAV.
#[derive(Debug, Clone)]
pub struct Cao {
    params: CaoParams,
    rng: ChaCha8Rng,
    /// Decisions made so far: the k of α(k).
    k: u64,
    /// J_i of the latest sample.
    local_objective: f64,
    /// The last T samples (x_i(ℓ), J_i(ℓ)).
    window: VecDeque<(MonitorPose, f64)>,
    started: bool,
    /// The swarm signal of the latest observation, for the next decision.
    signal: Option<SwarmSignal>,
    relocation: Relocation,
    trust: TrustRegion,
}

impl Cao {
    pub fn new(params: CaoParams, seed: u64) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            params,
            rng: ChaCha8Rng::seed_from_u64(seed),
            k: 0,
            local_objective: 0.0,
            window: VecDeque::with_capacity(params.window + 1),
            started: false,
            signal: None,
            relocation: Relocation::new(params.relocation),
            trust: TrustRegion::new(params.trust_region),
        })
    }

    pub fn params(&self) -> &CaoParams {
        &self.params
    }

    /// Decisions made so far.
    pub fn step(&self) -> u64 {
        self.k
    }

    /// J_i after the latest observation.
    pub fn local_objective(&self) -> f64 {
        self.local_objective
    }

    /// Samples in the estimator's window.
    pub fn samples(&self) -> usize {
        self.window.len()
    }

    /// Line 1: records J_i(k) = J_i(k−1) + Δ_i(k) at the pose `pose` = x_i(k) the measurement was taken from.
    ///
    /// The first observation of a run has no Δ (the UAV has no previous step) and anchors J_i at 0: only
    /// differences of J_i matter to the argmax, and the constant is absorbed by θ's constant term. A missing or
    /// non-finite Δ later (a late or lost message) records nothing. Returns whether a sample was recorded.
    pub fn observe(&mut self, pose: MonitorPose, delta: Option<f64>) -> bool {
        if !pose.is_finite() {
            return false;
        }
        match delta {
            Some(d) if d.is_finite() && self.started => {
                self.local_objective += d;
                self.trust.outcome(d);
            }
            None if !self.started => self.local_objective = 0.0,
            _ => return false,
        }
        self.started = true;
        self.window.push_back((pose, self.local_objective));
        while self.window.len() > self.params.window {
            self.window.pop_front();
        }
        true
    }

    /// What the coordinator said about the swarm at the latest observation (`None`: nothing), for the next
    /// [`Cao::decide`]. Only the mechanisms beyond the paper read it.
    pub fn observe_swarm(&mut self, signal: Option<SwarmSignal>) {
        self.signal = signal;
    }

    /// Lines 2–7: fits Ĵ_i, draws m candidates around `current` = x_i(k), and returns the best valid one —
    /// unless the relocation rule sends the UAV elsewhere. With redundancy on, the best is that of
    /// Ĵ_i − the redundancy penalty.
    pub fn decide(&mut self, current: MonitorPose, constraints: &Constraints<'_>) -> Decision {
        let p = self.params;
        let signal = self.signal.take();
        let ground =
            Ground { area: constraints.area, margin_m: constraints.config.area_margin_m, others: constraints.others };
        match self.relocation.step(&current, signal.as_ref(), &ground, &mut self.rng) {
            Verdict::Search => {}
            Verdict::Leave(destination) => {
                // The samples of the crowded spot say nothing about where the UAV is going.
                self.window.clear();
                return self.head_for(destination, current, constraints);
            }
            Verdict::Travel(destination) => return self.head_for(destination, current, constraints),
            // A new search: α(k) from its start, so that the UAV can climb the new ground at full stride.
            Verdict::Arrive => {
                self.k = 0;
                self.trust.reset();
            }
        }
        let samples: Vec<(MonitorPose, f64)> = self.window.iter().copied().collect();
        let poses: Vec<MonitorPose> = samples.iter().map(|s| s.0).collect();
        let basis = Basis::new(&p.basis, current, &poses, p.step_m, p.yaw_step_rad.max(1e-3));
        let weights: Option<Vec<f64>> = (p.forgetting < 1.0).then(|| {
            let newest = samples.len().saturating_sub(1);
            (0..samples.len()).map(|l| p.forgetting.powi((newest - l) as i32)).collect()
        });
        let ridge = match p.ridge_selection {
            RidgeSelection::Fixed => Ridge::Fixed(p.ridge),
            RidgeSelection::Gcv => Ridge::Gcv,
        };
        let estimator = Estimator::fit_weighted(basis, &samples, weights.as_deref(), ridge);
        // The baselines that share `draw` keep α(k); only Algorithm 2's own choice follows the trust region.
        let drawn = if p.trust_region.enabled {
            self.k += 1;
            self.draw_at(self.trust.alpha, current, constraints, p.candidates)
        } else {
            self.draw(current, constraints, p.candidates)
        };
        let mut best: Option<(MonitorPose, f64)> = None;
        for &candidate in &drawn.valid {
            let value =
                estimator.predict(&candidate) - p.redundancy.penalty(&candidate, constraints.others, signal.as_ref());
            if value.is_finite() && best.is_none_or(|(_, b)| value > b) {
                best = Some((candidate, value));
            }
        }
        let (target, predicted, held) = match best {
            Some((c, v)) => (c, v, false),
            None => (current, estimator.predict(&current), true),
        };
        if p.trust_region.enabled {
            self.trust.promise((!held).then(|| estimator.predict(&target) - estimator.predict(&current)));
        }
        Decision { target, held, predicted, alpha: drawn.alpha, valid: drawn.valid.len(), rejected: drawn.rejected }
    }

    /// The random-walk baseline's rule: the same m candidates, drawn the same way within the same constraints,
    /// and one valid one taken uniformly at random instead of the estimator's best. Ĵ is not fitted.
    pub fn decide_uniformly(&mut self, current: MonitorPose, constraints: &Constraints<'_>) -> Decision {
        let drawn = self.draw(current, constraints, self.params.candidates);
        let pick = (!drawn.valid.is_empty()).then(|| drawn.valid[self.rng.random_range(0..drawn.valid.len())]);
        drawn.without_estimate(pick, current)
    }

    /// `count` perturbations of `current` at this step's α(k), the valid ones kept (for a search that chooses
    /// among them itself, as the semi-exhaustive baseline does). Counts as this agent's decision for α.
    pub fn candidates(
        &mut self,
        current: MonitorPose,
        constraints: &Constraints<'_>,
        count: usize,
    ) -> Vec<MonitorPose> {
        self.draw(current, constraints, count).valid
    }

    /// One step of an excursion: of m candidates at full stride α(0), the one nearest `destination`.
    fn head_for(&mut self, destination: [f64; 2], current: MonitorPose, constraints: &Constraints<'_>) -> Decision {
        /// Metres of progress a 1 rad turn away from the bearing is worth: the camera looks ahead where it can.
        const TURN_WEIGHT_M_PER_RAD: f64 = 5.0;
        let drawn = self.draw_at(self.params.alpha.alpha(0), current, constraints, self.params.candidates);
        let pick = relocate::toward(destination, &drawn.valid, TURN_WEIGHT_M_PER_RAD);
        drawn.without_estimate(pick, current)
    }

    /// Lines 4–5: draws `count` perturbations at α(k) (then k advances) and sorts them by the constraints.
    fn draw(&mut self, current: MonitorPose, constraints: &Constraints<'_>, count: usize) -> Drawn {
        let alpha = self.params.alpha.alpha(self.k);
        self.k += 1;
        self.draw_at(alpha, current, constraints, count)
    }

    /// `count` perturbations at `alpha`, sorted by the constraints.
    fn draw_at(&mut self, alpha: f64, current: MonitorPose, constraints: &Constraints<'_>, count: usize) -> Drawn {
        let p = self.params;
        let (radius, yaw_range) = (p.step_m * alpha, p.yaw_step_rad * alpha);
        let mut drawn = Drawn { alpha, valid: Vec::with_capacity(count), rejected: Vec::new() };
        for _ in 0..count {
            let d = perturb::draw(&mut self.rng, p.sampling, radius, yaw_range);
            let candidate = MonitorPose::new(current.x + d.dx, current.y + d.dy, current.yaw + d.dyaw);
            match constraints.check(&current, &candidate, radius, yaw_range) {
                Ok(()) => drawn.valid.push(candidate),
                Err(v) => match drawn.rejected.iter_mut().find(|(w, _)| *w == v) {
                    Some((_, n)) => *n += 1,
                    None => drawn.rejected.push((v, 1)),
                },
            }
        }
        drawn
    }
}

/// The candidates of one step.
struct Drawn {
    alpha: f64,
    valid: Vec<MonitorPose>,
    rejected: Vec<(Violation, usize)>,
}

impl Drawn {
    /// The decision for `pick`, chosen without the estimator (`None`: hold at `current`).
    fn without_estimate(self, pick: Option<MonitorPose>, current: MonitorPose) -> Decision {
        Decision {
            target: pick.unwrap_or(current),
            held: pick.is_none(),
            predicted: f64::NAN,
            alpha: self.alpha,
            valid: self.valid.len(),
            rejected: self.rejected,
        }
    }
}

#[cfg(test)]
mod tests;
