//! An adaptive step size: a trust region per agent in place of the fixed α(k) schedule.
//!
//! After each decision the agent knows what its estimator promised, g = Ĵ_i(x(k+1)) − Ĵ_i(x(k)), and at the
//! next observation what it got, Δ_i(k+1) = J_i(k+1) − J_i(k) (the undivided Δ). With r = Δ/g:
//!
//! ```text
//! α ← min(α·grow, α_max)   when r ≥ ¼  (the model is right: reach further)
//! α ← max(α·shrink, α_min) when r < 0   (it promised a gain and J_i fell: stay closer to the samples)
//! α ← α_max                when |g| is negligible (flat Ĵ_i: nothing to trust, search widely)
//! ```
//!
//! α then scales the disc and the yaw range exactly as α(k) does.

use serde::{Deserialize, Serialize};

/// The `[algorithm.trust_region]` section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrustRegionParams {
    pub enabled: bool,
    pub grow: f64,
    pub shrink: f64,
    pub min_alpha: f64,
    pub max_alpha: f64,
    /// |g| below this (in J units) counts as a flat estimator.
    pub flat_gain: f64,
}

impl TrustRegionParams {
    /// Off: α(k) from the schedule.
    pub const OFF: TrustRegionParams =
        TrustRegionParams { enabled: false, grow: 1.25, shrink: 0.7, min_alpha: 0.2, max_alpha: 1.1, flat_gain: 1e-3 };

    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if !(self.grow >= 1.0 && self.grow <= 10.0) {
            return Err(("trust_region.grow", format!("{} is not in [1, 10]", self.grow)));
        }
        if !(self.shrink > 0.0 && self.shrink <= 1.0) {
            return Err(("trust_region.shrink", format!("{} is not in (0, 1]", self.shrink)));
        }
        if !(self.min_alpha > 0.0 && self.min_alpha <= self.max_alpha && self.max_alpha <= 10.0) {
            let (lo, hi) = (self.min_alpha, self.max_alpha);
            return Err(("trust_region.min_alpha", format!("need 0 < min_alpha {lo} ≤ max_alpha {hi} ≤ 10")));
        }
        if !(self.flat_gain >= 0.0 && self.flat_gain.is_finite()) {
            return Err(("trust_region.flat_gain", format!("{} is not a finite non-negative number", self.flat_gain)));
        }
        Ok(())
    }
}

impl Default for TrustRegionParams {
    fn default() -> Self {
        Self::OFF
    }
}

/// The trust region of one agent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrustRegion {
    pub params: TrustRegionParams,
    pub alpha: f64,
    /// The gain the last decision was promised, until its outcome is observed.
    promised: Option<f64>,
}

impl TrustRegion {
    pub fn new(params: TrustRegionParams) -> Self {
        Self { params, alpha: params.max_alpha, promised: None }
    }

    /// The last decision promised `gain` (`None`: it did not use the estimator).
    pub fn promise(&mut self, gain: Option<f64>) {
        self.promised = gain.filter(|g| g.is_finite());
    }

    /// What the decision got: Δ_i of the observation that followed it.
    pub fn outcome(&mut self, delta: f64) {
        let p = self.params;
        let Some(g) = self.promised.take() else { return };
        if !delta.is_finite() {
            return;
        }
        if g.abs() <= p.flat_gain {
            self.alpha = p.max_alpha;
        } else if delta / g >= 0.25 {
            self.alpha = (self.alpha * p.grow).min(p.max_alpha);
        } else if delta / g < 0.0 {
            self.alpha = (self.alpha * p.shrink).max(p.min_alpha);
        }
    }

    /// Back to full stride (a new search).
    pub fn reset(&mut self) {
        *self = Self::new(self.params);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_region_grows_when_the_model_is_right_shrinks_when_wrong_and_opens_when_flat() {
        let mut t = TrustRegion::new(TrustRegionParams { enabled: true, ..TrustRegionParams::OFF });
        assert_eq!(t.alpha, 1.1);
        t.promise(Some(1.0));
        t.outcome(-0.5);
        assert!((t.alpha - 0.77).abs() < 1e-12);
        t.promise(Some(1.0));
        t.outcome(0.5);
        assert!((t.alpha - 0.9625).abs() < 1e-12);
        t.outcome(-3.0); // no promise pending: nothing learnt
        assert!((t.alpha - 0.9625).abs() < 1e-12);
        for _ in 0..20 {
            t.promise(Some(1.0));
            t.outcome(-1.0);
        }
        assert_eq!(t.alpha, 0.2, "floored");
        t.promise(Some(0.0));
        t.outcome(1.0);
        assert_eq!(t.alpha, 1.1, "flat estimator: full stride");
    }
}
