//! φ: the regressor vector of the linear-in-the-parameters estimator Ĵ_i(x) = θᵀφ(x).
//!
//! φ holds every monomial of total degree ≤ `degree` in the encoded pose variables, constant first. The pose
//! is encoded relative to a reference pose (the UAV's current one), so the features are O(1) and the least
//! squares stay well conditioned:
//!
//! - [`Normalisation::Local`]: ξ = (x − x_ref)/s, η = (y − y_ref)/s, with s the RMS distance of the window's
//!   samples from the reference (at least one full step);
//! - [`Normalisation::Raw`]: metres and radians as they are (the authors' code).
//!
//! Yaw, an angle, cannot enter a polynomial as a raw number without a jump at ±π:
//!
//! - [`YawEncoding::Relative`]: ω = wrap(ψ − ψ_ref)/s_ψ, whose only jump sits opposite the current heading,
//!   where a window of recent samples has nothing;
//! - [`YawEncoding::SinCos`]: (cos ψ, sin ψ), continuous everywhere, at the price of more terms;
//! - [`YawEncoding::Raw`]: ψ in (−π, π] (the authors' code; jumps at ±π).

use convcao_proto::{MonitorPose, wrap_angle};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum YawEncoding {
    Relative,
    SinCos,
    Raw,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Normalisation {
    Local,
    Raw,
}

/// The shape of φ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BasisConfig {
    /// Polynomial degree (the paper: 3).
    pub degree: u32,
    pub yaw: YawEncoding,
    pub normalisation: Normalisation,
}

impl Default for BasisConfig {
    fn default() -> Self {
        Self { degree: 3, yaw: YawEncoding::Relative, normalisation: Normalisation::Local }
    }
}

/// φ fixed for one decision: the monomials and the reference frame of the encoding.
#[derive(Debug, Clone)]
pub struct Basis {
    yaw: YawEncoding,
    reference: MonitorPose,
    scale_m: f64,
    scale_rad: f64,
    /// Exponents of each monomial, one per encoded variable.
    monomials: Vec<Vec<u32>>,
}

impl Basis {
    /// Builds φ for samples `window` around `reference`; `min_scale_m` and `min_scale_rad` floor the local scales
    /// (use one full step).
    pub fn new(
        config: &BasisConfig,
        reference: MonitorPose,
        window: &[MonitorPose],
        min_scale_m: f64,
        min_scale_rad: f64,
    ) -> Self {
        let vars = match config.yaw {
            YawEncoding::SinCos => 4,
            _ => 3,
        };
        let (scale_m, scale_rad, reference) = match config.normalisation {
            Normalisation::Raw => (1.0, 1.0, MonitorPose::default()),
            Normalisation::Local => {
                let n = window.len().max(1) as f64;
                let rms_m =
                    (window.iter().map(|p| (p.x - reference.x).powi(2) + (p.y - reference.y).powi(2)).sum::<f64>() / n)
                        .sqrt();
                let rms_rad = (window.iter().map(|p| p.yaw_difference(&reference).powi(2)).sum::<f64>() / n).sqrt();
                (rms_m.max(min_scale_m), rms_rad.max(min_scale_rad), reference)
            }
        };
        Self { yaw: config.yaw, reference, scale_m, scale_rad, monomials: monomials(vars, config.degree) }
    }

    /// Number of terms of φ.
    pub fn len(&self) -> usize {
        self.monomials.len()
    }

    pub fn is_empty(&self) -> bool {
        self.monomials.is_empty()
    }

    /// The encoded pose variables.
    fn encode(&self, p: &MonitorPose) -> [f64; 4] {
        let (xi, eta) = ((p.x - self.reference.x) / self.scale_m, (p.y - self.reference.y) / self.scale_m);
        match self.yaw {
            YawEncoding::Relative => [xi, eta, wrap_angle(p.yaw - self.reference.yaw) / self.scale_rad, 0.0],
            YawEncoding::SinCos => [xi, eta, p.yaw.cos(), p.yaw.sin()],
            YawEncoding::Raw => [xi, eta, wrap_angle(p.yaw), 0.0],
        }
    }

    /// Writes φ(p) into `out` (length [`Basis::len`]).
    pub fn eval_into(&self, p: &MonitorPose, out: &mut [f64]) {
        let v = self.encode(p);
        for (o, exps) in out.iter_mut().zip(&self.monomials) {
            *o = exps.iter().zip(v).map(|(&e, x)| x.powi(e as i32)).product();
        }
    }

    pub fn eval(&self, p: &MonitorPose) -> Vec<f64> {
        let mut out = vec![0.0; self.len()];
        self.eval_into(p, &mut out);
        out
    }
}

/// Exponent vectors of all monomials of total degree ≤ `degree` in `vars` variables, by degree, then
/// lexicographically (the constant first).
fn monomials(vars: usize, degree: u32) -> Vec<Vec<u32>> {
    let mut out = Vec::new();
    for total in 0..=degree {
        let mut current = vec![0; vars];
        fill(&mut current, 0, total, &mut out);
    }
    out
}

fn fill(current: &mut Vec<u32>, at: usize, left: u32, out: &mut Vec<Vec<u32>>) {
    if at == current.len() - 1 {
        current[at] = left;
        out.push(current.clone());
        return;
    }
    for e in (0..=left).rev() {
        current[at] = e;
        fill(current, at + 1, left - e, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_in_three_variables_has_twenty_terms_and_in_four_thirty_five() {
        assert_eq!(monomials(3, 3).len(), 20);
        assert_eq!(monomials(4, 3).len(), 35);
        assert_eq!(monomials(3, 3)[0], vec![0, 0, 0]);
        assert_eq!(monomials(3, 1), vec![vec![0, 0, 0], vec![1, 0, 0], vec![0, 1, 0], vec![0, 0, 1]]);
    }

    #[test]
    fn relative_yaw_has_no_jump_across_pi() {
        let config = BasisConfig { degree: 1, ..Default::default() };
        let reference = MonitorPose::new(0.0, 0.0, 179f64.to_radians());
        let b = Basis::new(&config, reference, &[], 1.0, 1.0);
        let just_below = b.eval(&MonitorPose::new(0.0, 0.0, 178f64.to_radians()))[3];
        let just_above = b.eval(&MonitorPose::new(0.0, 0.0, -179f64.to_radians()))[3]; // = 181°
        assert!((just_below + 1f64.to_radians()).abs() < 1e-12);
        assert!((just_above - 2f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn sin_cos_encoding_is_continuous_across_pi() {
        let config = BasisConfig { yaw: YawEncoding::SinCos, ..Default::default() };
        let b = Basis::new(&config, MonitorPose::default(), &[], 1.0, 1.0);
        let a = b.eval(&MonitorPose::new(1.0, 2.0, std::f64::consts::PI - 1e-9));
        let c = b.eval(&MonitorPose::new(1.0, 2.0, -std::f64::consts::PI + 1e-9));
        assert!(a.iter().zip(&c).all(|(x, y)| (x - y).abs() < 1e-6));
    }

    #[test]
    fn local_scale_is_floored_by_one_step() {
        let config = BasisConfig { degree: 1, ..Default::default() };
        let reference = MonitorPose::new(10.0, 10.0, 0.0);
        let b = Basis::new(&config, reference, &[reference], 3.5, 0.2);
        assert_eq!(b.eval(&MonitorPose::new(13.5, 10.0, 0.2)), vec![1.0, 1.0, 0.0, 1.0]);
    }
}
