//! The ridge λ of the estimator chosen per decision by generalised cross-validation (Golub, Heath & Wahba,
//! 1979) instead of fixed.
//!
//! With X the window's features without the constant (centred, so the constant is not penalised), y the
//! centred J_i samples and X = U S Vᵀ:
//!
//! ```text
//! θ(λ)   = V diag(s_j / (s_j² + λ)) Uᵀ y
//! df(λ)  = 1 + Σ_j s_j² / (s_j² + λ)                  — effective parameters, the constant included
//! GCV(λ) = RSS(λ) / (1 − df(λ)/n)²,  RSS(λ) = ‖y‖² − ‖Uᵀy‖² + Σ_j (λ/(s_j² + λ))² (Uᵀy)_j²
//! ```
//!
//! GCV approximates the leave-one-out error of the fit. Why: J_i is a noisy measurement, and a cubic in three
//! variables has 20 terms; with a fixed small λ the fit interpolates the noise while the window holds about as
//! many samples as terms (the first 15–25 decisions of a run), and its extrapolation then picks the candidates.
//! GCV shrinks the fit towards a flat one while the samples cannot support it, and lets it go as they can.

use nalgebra::{DMatrix, DVector};

/// λ / n tried: 10^−6 … 10^3 in half decades.
const GRID_EXPONENTS: std::ops::RangeInclusive<i32> = -12..=6;

/// The fit at the λ of least GCV: θ over the columns of `x` (centred features); the flat fit (θ = 0) when no
/// λ leaves a residual degree of freedom (a single sample); `None` if the SVD fails.
pub fn solve(x: DMatrix<f64>, y: &DVector<f64>) -> Option<DVector<f64>> {
    let (n, columns) = (x.nrows() as f64, x.ncols());
    let svd = x.svd(true, true);
    let (u, v_t) = (svd.u.as_ref()?, svd.v_t.as_ref()?);
    let s = &svd.singular_values;
    let z = u.tr_mul(y);
    let outside = (y.norm_squared() - z.norm_squared()).max(0.0);
    let gcv = |lambda: f64| {
        let (mut rss, mut df) = (outside, 1.0);
        for (sj, zj) in s.iter().zip(z.iter()) {
            let s2 = sj * sj;
            rss += (lambda / (s2 + lambda) * zj).powi(2);
            df += s2 / (s2 + lambda);
        }
        let room = 1.0 - df / n;
        (room > 1e-9).then(|| rss / (room * room))
    };
    let Some((lambda, _)) = GRID_EXPONENTS
        .map(|e| n * 10f64.powf(e as f64 / 2.0))
        .filter_map(|l| gcv(l).map(|g| (l, g)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
    else {
        return Some(DVector::zeros(columns));
    };
    let shrunk = DVector::from_iterator(s.len(), s.iter().zip(z.iter()).map(|(sj, zj)| sj / (sj * sj + lambda) * zj));
    let theta = v_t.tr_mul(&shrunk);
    theta.iter().all(|t| t.is_finite()).then_some(theta)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows of a fixed pseudo-random design, `p` columns.
    fn design(n: usize, p: usize) -> DMatrix<f64> {
        DMatrix::from_fn(n, p, |r, c| ((r + 1) as f64 * (c as f64 * 0.37 + 0.61)).sin())
    }

    #[test]
    fn noiseless_linear_data_is_fitted_without_shrinkage() {
        let x = design(40, 3);
        let truth = DVector::from_vec(vec![1.0, -2.0, 0.5]);
        let y = &x * &truth;
        let theta = solve(x, &y).expect("a fit");
        assert!((theta - truth).norm() < 1e-3);
    }

    #[test]
    fn pure_noise_is_shrunk_towards_flat() {
        // As many samples as terms: a fixed tiny ridge interpolates; GCV must not.
        let x = design(20, 19);
        let y = DVector::from_fn(20, |r, _| ((r * 31) as f64 * 1.7).cos());
        let interpolating = x.clone().svd(true, true).solve(&y, 1e-12).unwrap();
        let theta = solve(x, &y).expect("a fit");
        assert!(theta.norm() < 0.2 * interpolating.norm(), "{} vs {}", theta.norm(), interpolating.norm());
    }

    #[test]
    fn one_sample_gives_the_flat_fit() {
        let x = DMatrix::from_row_slice(1, 3, &[0.3, -0.1, 0.2]);
        let y = DVector::from_vec(vec![0.0]);
        assert!(solve(x, &y).is_some_and(|t| t.norm() < 1e-6));
    }
}
