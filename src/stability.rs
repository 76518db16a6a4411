//! How large a time step a body takes before an explicit integrator blows up.
//!
//! The highest angular frequency of the lattice is bounded by Gershgorin's theorem on the
//! mass-weighted stiffness matrix: a particle's row holds its own block Σ k·uuᵀ and one −k·uuᵀ
//! per link, so ω_max² ≤ 2·Σ k / m over the links of the best-connected particle. The axial
//! dampers form a matrix of the same shape, so the fastest damping rate is γ_max ≤ 2·Σ c / m.
//!
//! Per mode (ω, γ) the update matrices of the explicit schemes give:
//! - symplectic Euler: stable for dt ≤ 4 / (γ + √(γ² + 4ω²)), i.e. 2/ω when undamped;
//! - seed Verlet: its determinant is 1 − γ·dt + ½ω²·dt², so it is stable only while
//!   dt ≤ 2γ/ω² (and γ·dt ≤ 2). Axial damping is proportional to the stiffness within a
//!   family (γ/ω² = c/k), so the bound is 2c/k for the stiffest family, whatever the mode;
//!   without damping seed Verlet gains energy at every dt.

use crate::body::BodyDesc;
use crate::lattice::{self, SLOTS};
use crate::params::Integrator;

/// The bounds for one body and one scheme.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stability {
    /// Upper bound on the highest angular frequency, rad/s.
    pub omega_max: f32,
    /// Upper bound on the fastest damping rate, 1/s.
    pub gamma_max: f32,
    /// Largest stable time step by the bounds above; 0 when no step is stable.
    pub critical_dt: f32,
}

impl Stability {
    /// Bounds for `body` stepped with `integrator`.
    pub fn of(body: &BodyDesc, integrator: Integrator) -> Self {
        let m = body.lattice().map(|l| body.particle_mass(&l)).unwrap_or(1.0);
        let s = body.material.stiffness;
        let c = body.material.damping;
        let k_sum: f32 = (0..SLOTS).map(|k| s.of(lattice::family(k))).sum();
        let omega_max = (2.0 * k_sum / m).sqrt();
        let gamma_max = 2.0 * SLOTS as f32 * c / m;
        let critical_dt = match integrator {
            Integrator::SymplecticEuler => {
                4.0 / (gamma_max + (gamma_max * gamma_max + 4.0 * omega_max * omega_max).sqrt())
            }
            Integrator::SeedVerlet => {
                let k_max = s.structural.max(s.shear).max(s.bend);
                let by_ratio = if k_max > 0.0 { 2.0 * c / k_max } else { f32::INFINITY };
                let by_rate = if gamma_max > 0.0 { 2.0 / gamma_max } else { f32::INFINITY };
                let dt = by_ratio.min(by_rate);
                if dt.is_finite() { dt } else { 0.0 }
            }
        };
        Self { omega_max, gamma_max, critical_dt }
    }

    /// A time step safely under the limit (half of it), never above `current / 2` when the
    /// current one failed.
    pub fn suggested_dt(&self, current: f32) -> f32 {
        if self.critical_dt > 0.0 { (0.5 * self.critical_dt).min(0.5 * current) } else { 0.5 * current }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::Material;

    #[test]
    fn cube_drop_material_is_stable_at_its_dt() {
        let body = BodyDesc::cuboid([0.9; 3], 0.1).unwrap().with_material(Material::soft());
        for i in Integrator::ALL {
            assert!(Stability::of(&body, i).critical_dt > 5e-4, "{i}");
        }
        // seed Verlet's limit is 2c/k = 2·10/2e4.
        assert!((Stability::of(&body, Integrator::SeedVerlet).critical_dt - 1e-3).abs() < 1e-9);
    }

    #[test]
    fn undamped_single_spring_limit_is_two_over_omega() {
        // The bound for a 1D chain interior node is exact: ω_max = 2·√(k/m).
        let mut body = BodyDesc::cuboid([0.0; 3], 0.1).unwrap();
        body.material = Material::custom(crate::body::Stiffness { structural: 100.0, shear: 0.0, bend: 0.0 }, 0.0);
        let s = Stability::of(&body, Integrator::SymplecticEuler);
        // 6 structural slots of 100 N/m on a 1 kg particle: ω² ≤ 1200.
        assert!((s.omega_max - 1200f32.sqrt()).abs() < 1e-3);
        assert!((s.critical_dt - 2.0 / s.omega_max).abs() < 1e-6);
        assert_eq!(Stability::of(&body, Integrator::SeedVerlet).critical_dt, 0.0);
    }
}
