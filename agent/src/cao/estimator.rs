//! The least-squares step of Algorithm 2 (lines 2–3):
//!
//! ```text
//! θ* = argmin_θ (1/T) Σ_{ℓ=k−T+1..k} (θᵀφ(x_i(ℓ)) − J_i(ℓ))² + λ ‖θ_{1..}‖²
//! ```
//!
//! Ridge λ > 0 (the constant term is not penalised) keeps the fit defined while the window has fewer samples
//! than φ has terms, and tame where the samples lie along a path; it is solved by Cholesky. λ = 0 gives the
//! minimum-norm least-squares solution by SVD, as the authors' code does.
//!
//! [`Estimator::fit_weighted`] weighs sample ℓ by w_ℓ (the recency weights γ^(k−ℓ) of
//! `CaoParams::forgetting`): Σ w_ℓ (θᵀφ(x_i(ℓ)) − J_i(ℓ))², so that samples taken before the traffic moved
//! on count less.

use super::basis::Basis;
use super::gcv;
use convcao_proto::MonitorPose;
use nalgebra::{DMatrix, DVector};

/// The ridge λ of the fit (`CaoParams::ridge_selection` and `ridge` say which).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ridge {
    /// λ per sample, fixed; 0 for minimum-norm least squares.
    Fixed(f64),
    /// Chosen per fit by generalised cross-validation ([`gcv`]).
    Gcv,
}

/// Ĵ_i(x) = θ*ᵀφ(x) + mean(J_i) over the window.
#[derive(Debug, Clone)]
pub struct Estimator {
    basis: Basis,
    theta: DVector<f64>,
    offset: f64,
}

impl Estimator {
    /// Fits θ to `samples` (pose, J_i). An empty window gives the zero estimator.
    pub fn fit(basis: Basis, samples: &[(MonitorPose, f64)], ridge: f64) -> Self {
        Self::fit_weighted(basis, samples, None, Ridge::Fixed(ridge))
    }

    /// [`Estimator::fit`] with sample `ℓ` weighted by `weights[ℓ]` (positive; all 1 when `None`).
    pub fn fit_weighted(basis: Basis, samples: &[(MonitorPose, f64)], weights: Option<&[f64]>, ridge: Ridge) -> Self {
        let (n, p) = (samples.len(), basis.len());
        if n == 0 {
            return Self { theta: DVector::zeros(p), basis, offset: 0.0 };
        }
        let w = |r: usize| weights.and_then(|w| w.get(r)).copied().unwrap_or(1.0);
        let total: f64 = (0..n).map(w).sum();
        // Centring the targets keeps the unpenalised constant small; it is added back in `predict`.
        let offset = samples.iter().enumerate().map(|(r, s)| w(r) * s.1).sum::<f64>() / total;
        let mut phi = DMatrix::zeros(n, p);
        let mut row = vec![0.0; p];
        for (r, (pose, _)) in samples.iter().enumerate() {
            basis.eval_into(pose, &mut row);
            let sw = w(r).sqrt();
            row.iter_mut().for_each(|v| *v *= sw);
            phi.row_mut(r).copy_from_slice(&row);
        }
        // Weighted least squares is ordinary least squares on rows scaled by √w; the ridge is scaled by the
        // weights' sum instead of n.
        let y = DVector::from_iterator(n, samples.iter().enumerate().map(|(r, s)| w(r).sqrt() * (s.1 - offset)));
        let n = total;
        let theta = match ridge {
            Ridge::Fixed(ridge) if ridge > 0.0 => ridge_solve(&phi, &y, n * ridge),
            Ridge::Fixed(_) => None,
            Ridge::Gcv => gcv_solve(&phi, &y, &(0..samples.len()).map(w).collect::<Vec<_>>()),
        }
        .unwrap_or_else(|| min_norm_solve(phi, &y));
        Self { basis, theta, offset }
    }

    /// Ĵ_i at `pose`.
    pub fn predict(&self, pose: &MonitorPose) -> f64 {
        let mut row = vec![0.0; self.basis.len()];
        self.basis.eval_into(pose, &mut row);
        self.offset + row.iter().zip(self.theta.iter()).map(|(a, b)| a * b).sum::<f64>()
    }

    pub fn theta(&self) -> &[f64] {
        self.theta.as_slice()
    }
}

fn ridge_solve(phi: &DMatrix<f64>, y: &DVector<f64>, lambda: f64) -> Option<DVector<f64>> {
    let mut normal = phi.tr_mul(phi);
    for i in 1..normal.nrows() {
        normal[(i, i)] += lambda;
    }
    // A tiny jitter on the constant keeps the system positive definite when every sample is the same pose.
    normal[(0, 0)] += 1e-12 * lambda.max(1.0);
    let rhs = phi.tr_mul(y);
    normal.cholesky().map(|c| c.solve(&rhs)).filter(|t| t.iter().all(|v| v.is_finite()))
}

/// The GCV fit with the constant (column 0 of `phi`, rows scaled by √w) left unpenalised: the other columns are
/// centred on their weighted means, fitted, and the constant takes up the means.
fn gcv_solve(phi: &DMatrix<f64>, y: &DVector<f64>, weights: &[f64]) -> Option<DVector<f64>> {
    let (n, p) = phi.shape();
    if p < 2 {
        return None;
    }
    let total: f64 = weights.iter().sum();
    let sqrt_w: Vec<f64> = weights.iter().map(|w| w.sqrt()).collect();
    // phi's rows are √w·φ: the weighted mean of φ_j is Σ √w·(√w·φ_j) / Σ w.
    let means: Vec<f64> = (1..p).map(|c| (0..n).map(|r| sqrt_w[r] * phi[(r, c)]).sum::<f64>() / total).collect();
    let centred = DMatrix::from_fn(n, p - 1, |r, c| phi[(r, c + 1)] - sqrt_w[r] * means[c]);
    let slopes = gcv::solve(centred, y)?;
    let constant = -slopes.iter().zip(&means).map(|(t, m)| t * m).sum::<f64>();
    Some(DVector::from_iterator(p, std::iter::once(constant).chain(slopes.iter().copied())))
}

fn min_norm_solve(phi: DMatrix<f64>, y: &DVector<f64>) -> DVector<f64> {
    let p = phi.ncols();
    let svd = phi.svd(true, true);
    let tol = svd.singular_values.max() * 1e-12 * p.max(1) as f64;
    svd.solve(y, tol).unwrap_or_else(|_| DVector::zeros(p))
}

#[cfg(test)]
mod tests {
    use super::super::basis::{BasisConfig, Normalisation};
    use super::*;

    /// Any cubic in (x, y, yaw offset) is recovered exactly from enough generic samples.
    #[test]
    fn recovers_a_cubic_exactly() {
        let truth = |p: &MonitorPose| {
            let (x, y, w) = (p.x - 3.0, p.y + 1.0, p.yaw - 0.2);
            1.5 - 0.3 * x + 0.02 * y * y * x + 0.7 * w * w * w - 0.1 * x * y * w + 0.05 * y * y * y
        };
        let reference = MonitorPose::new(3.0, -1.0, 0.2);
        let samples: Vec<(MonitorPose, f64)> = (0..40)
            .map(|i| {
                let t = i as f64;
                let p = MonitorPose::new(
                    3.0 + 4.0 * (1.3 * t).sin(),
                    -1.0 + 4.0 * (0.7 * t).cos(),
                    0.2 + 0.5 * (2.1 * t).sin(),
                );
                (p, truth(&p))
            })
            .collect();
        let poses: Vec<_> = samples.iter().map(|s| s.0).collect();
        for ridge in [0.0, 1e-10] {
            let basis = Basis::new(&BasisConfig::default(), reference, &poses, 1.0, 0.1);
            let est = Estimator::fit(basis, &samples, ridge);
            for i in 0..25 {
                let t = i as f64 * 0.37;
                let p = MonitorPose::new(3.0 + 3.0 * t.cos(), -1.0 + 2.0 * t.sin(), 0.2 + 0.4 * (3.0 * t).cos());
                assert!(
                    (est.predict(&p) - truth(&p)).abs() < 1e-6,
                    "ridge {ridge}: {} vs {}",
                    est.predict(&p),
                    truth(&p)
                );
            }
        }
    }

    #[test]
    fn raw_features_with_min_norm_match_the_authors_fit() {
        // Linear truth in raw metres: min-norm least squares must reproduce it even with huge cubic terms.
        let config = BasisConfig { normalisation: Normalisation::Raw, ..Default::default() };
        let truth = |p: &MonitorPose| 2.0 + 0.1 * p.x - 0.05 * p.y;
        let samples: Vec<_> = (0..30)
            .map(|i| {
                let p = MonitorPose::new(
                    40.0 + (i as f64 * 1.1).sin() * 5.0,
                    -20.0 + (i as f64 * 0.9).cos() * 5.0,
                    0.1 * i as f64 - 1.5,
                );
                (p, truth(&p))
            })
            .collect();
        let basis = Basis::new(&config, MonitorPose::default(), &[], 1.0, 1.0);
        let est = Estimator::fit(basis, &samples, 0.0);
        let p = MonitorPose::new(42.0, -18.0, 0.3);
        assert!((est.predict(&p) - truth(&p)).abs() < 1e-4, "{}", est.predict(&p));
    }

    #[test]
    fn few_samples_give_a_finite_estimate() {
        let reference = MonitorPose::new(1.0, 1.0, 0.0);
        let samples = vec![(reference, 3.0), (MonitorPose::new(2.0, 1.0, 0.1), 4.0)];
        let basis = Basis::new(&BasisConfig::default(), reference, &[reference], 3.5, 0.17);
        let est = Estimator::fit(basis, &samples, 1e-3);
        let v = est.predict(&MonitorPose::new(3.0, 1.0, 0.2));
        assert!(v.is_finite() && v > 3.5, "extrapolates the slope upwards: {v}");
        let empty = Estimator::fit(Basis::new(&BasisConfig::default(), reference, &[], 1.0, 1.0), &[], 1e-3);
        assert_eq!(empty.predict(&reference), 0.0);
    }
}
