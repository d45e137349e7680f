//! Candidate perturbations δx_i^(j) (Algorithm 2, line 4) and the step schedule α(k).

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How a planar offset is drawn in the disc of radius ρ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DiscSampling {
    /// Uniform over the disc's area: r = ρ√U. Every patch of the reachable disc is equally likely.
    AreaUniform,
    /// Uniform in the radius, r = ρU (the authors' code): crowds candidates near the current position.
    RadiusUniform,
}

/// α(k), the step-size schedule that scales both the disc radius and the yaw range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum AlphaSchedule {
    /// α(k) = max(start − k/period, floor); the paper: 1.1 − k/300, floored here at 0.1 for long runs.
    Paper { start: f64, period: f64, floor: f64 },
    /// α(k) = from + (to − from)·min(k, steps − 1)/(steps − 1) (the authors' code: linspace(1, 0.1, steps)).
    Linear { from: f64, to: f64, steps: u64 },
    /// A constant α.
    Constant { value: f64 },
}

impl AlphaSchedule {
    pub const PAPER: AlphaSchedule = AlphaSchedule::Paper { start: 1.1, period: 300.0, floor: 0.1 };

    pub fn alpha(&self, k: u64) -> f64 {
        match *self {
            AlphaSchedule::Paper { start, period, floor } => (start - k as f64 / period).max(floor),
            AlphaSchedule::Linear { from, to, steps } => {
                let last = steps.saturating_sub(1).max(1);
                from + (to - from) * k.min(last) as f64 / last as f64
            }
            AlphaSchedule::Constant { value } => value,
        }
    }

    /// Smallest α the schedule ever gives; must be positive for the algorithm to keep moving.
    pub fn minimum(&self) -> f64 {
        match *self {
            AlphaSchedule::Paper { floor, .. } => floor,
            AlphaSchedule::Linear { from, to, .. } => from.min(to),
            AlphaSchedule::Constant { value } => value,
        }
    }
}

/// A planar offset and a yaw change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Perturbation {
    pub dx: f64,
    pub dy: f64,
    pub dyaw: f64,
}

/// Draws one perturbation in the disc of radius `radius` with a yaw change uniform in ±`yaw_range`.
pub fn draw(rng: &mut impl Rng, sampling: DiscSampling, radius: f64, yaw_range: f64) -> Perturbation {
    let u: f64 = rng.random();
    let r = match sampling {
        DiscSampling::AreaUniform => radius * u.sqrt(),
        DiscSampling::RadiusUniform => radius * u,
    };
    let theta = rng.random_range(-PI..PI);
    let dyaw = if yaw_range > 0.0 { rng.random_range(-yaw_range..=yaw_range) } else { 0.0 };
    Perturbation { dx: r * theta.cos(), dy: r * theta.sin(), dyaw }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn paper_schedule() {
        let a = AlphaSchedule::PAPER;
        assert!((a.alpha(0) - 1.1).abs() < 1e-12);
        assert!((a.alpha(150) - 0.6).abs() < 1e-12);
        assert!((a.alpha(300) - 0.1).abs() < 1e-12);
        assert_eq!(a.alpha(10_000), 0.1);
        let l = AlphaSchedule::Linear { from: 1.0, to: 0.1, steps: 301 };
        assert_eq!(l.alpha(0), 1.0);
        assert!((l.alpha(300) - 0.1).abs() < 1e-12 && l.alpha(900) == l.alpha(300));
        assert!((l.alpha(150) - 0.55).abs() < 1e-12);
    }

    /// Area-uniform: the fraction of draws within radius r·ρ is r²; radius-uniform: r.
    #[test]
    fn disc_sampling_is_area_uniform() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 200_000;
        for (sampling, expect) in [(DiscSampling::AreaUniform, 0.25), (DiscSampling::RadiusUniform, 0.5)] {
            let mut inner = 0;
            let mut quadrant = [0usize; 4];
            for _ in 0..n {
                let p = draw(&mut rng, sampling, 2.0, 0.1);
                let r = p.dx.hypot(p.dy);
                assert!(r <= 2.0 + 1e-12 && p.dyaw.abs() <= 0.1);
                inner += usize::from(r < 1.0);
                quadrant[usize::from(p.dx > 0.0) * 2 + usize::from(p.dy > 0.0)] += 1;
            }
            let frac = inner as f64 / n as f64;
            assert!((frac - expect).abs() < 0.005, "{sampling:?}: {frac}");
            for q in quadrant {
                assert!((q as f64 / n as f64 - 0.25).abs() < 0.005);
            }
        }
    }

    #[test]
    fn same_seed_same_draws() {
        let mut a = ChaCha8Rng::seed_from_u64(1);
        let mut b = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..100 {
            assert_eq!(
                draw(&mut a, DiscSampling::AreaUniform, 3.5, 0.17),
                draw(&mut b, DiscSampling::AreaUniform, 3.5, 0.17)
            );
        }
    }
}
