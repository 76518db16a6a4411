//! How large a time step a body takes before an explicit integrator blows up.
//!
//! The highest angular frequency of the lattice is bounded by Gershgorin's theorem on the
//! mass-weighted stiffness matrix: a particle's row holds its own block Σ k·uuᵀ and one −k·uuᵀ
//! per link, so ω_max² ≤ 2·Σ k / m over the links of the best-connected free particle (found
//! by walking the lattice: an interior particle of a large body, but only the one link of a
//! two-particle body, where the bound is exact). The axial dampers form a matrix of the same
//! shape, so the fastest damping rate is γ_max ≤ 2·Σ c / m.
//!
//! Per mode (ω, γ) the update matrices of the explicit schemes give:
//! - symplectic Euler: stable for dt ≤ 4 / (γ + √(γ² + 4ω²)), i.e. 2/ω when undamped;
//! - velocity Verlet: 2/ω undamped (the same leapfrog map); its damping acts through the
//!   half-step velocity, and the bound used is symplectic Euler's;
//! - explicit Euler: determinant 1 − γ·dt + ω²·dt², so dt ≤ γ/ω² = c/k (and γ·dt ≤ 2): half
//!   of seed Verlet's limit, and no stable step at all without damping;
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
        let s = body.material.stiffness;
        let c = body.material.damping;
        let (m, k_sum, links) = match body.lattice() {
            Ok(l) => {
                let (k_sum, links) = best_connected(body, &l);
                (body.particle_mass(&l), k_sum, links)
            }
            // No lattice (an invalid size): the interior of an unbounded one.
            Err(_) => (1.0, (0..SLOTS).map(|k| s.of(lattice::family(k))).sum(), SLOTS as u32),
        };
        let omega_max = (2.0 * k_sum / m).sqrt();
        let gamma_max = 2.0 * links as f32 * c / m;
        let critical_dt = match integrator {
            Integrator::SymplecticEuler | Integrator::VelocityVerlet => {
                4.0 / (gamma_max + (gamma_max * gamma_max + 4.0 * omega_max * omega_max).sqrt())
            }
            Integrator::SeedVerlet | Integrator::ExplicitEuler => {
                let k_max = s.structural.max(s.shear).max(s.bend);
                // det = 1 − γdt + f·ω²dt²: f = ½ for seed Verlet, 1 for explicit Euler.
                let ratio = if integrator == Integrator::SeedVerlet { 2.0 } else { 1.0 };
                let by_ratio = if k_max > 0.0 { ratio * c / k_max } else { f32::INFINITY };
                let by_rate = if gamma_max > 0.0 { 2.0 / gamma_max } else { f32::INFINITY };
                let dt = by_ratio.min(by_rate);
                if dt.is_finite() { dt } else { 0.0 }
            }
        };
        Self { omega_max, gamma_max, critical_dt }
    }
}

/// Over the free particles: the largest Σ k of a particle's links, and the most links.
fn best_connected(body: &BodyDesc, l: &lattice::Lattice) -> (f32, u32) {
    let s = body.material.stiffness;
    let (mut k_best, mut links_best) = (0.0f32, 0u32);
    for i in 0..l.len() {
        if body.is_pinned(l, i) {
            continue;
        }
        let c = l.coord(i);
        let (mut k_sum, mut links) = (0.0, 0);
        for (k, o) in lattice::OFFSETS.iter().enumerate() {
            if l.contains(c + glam::IVec3::from_array(*o)) {
                k_sum += s.of(lattice::family(k));
                links += 1;
            }
        }
        k_best = k_best.max(k_sum);
        links_best = links_best.max(links);
        if links == SLOTS as u32 {
            break; // an interior particle: with every stiffness ≥ 0, nothing has more
        }
    }
    (k_best, links_best)
}

impl Stability {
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
        for i in [Integrator::SeedVerlet, Integrator::SymplecticEuler, Integrator::VelocityVerlet] {
            assert!(Stability::of(&body, i).critical_dt > 5e-4, "{i}");
        }
        // seed Verlet's limit is 2c/k = 2·10/2e4, explicit Euler's c/k.
        assert!((Stability::of(&body, Integrator::SeedVerlet).critical_dt - 1e-3).abs() < 1e-9);
        assert!((Stability::of(&body, Integrator::ExplicitEuler).critical_dt - 5e-4).abs() < 1e-9);
    }

    #[test]
    fn undamped_single_spring_limit_is_two_over_omega() {
        // Two 1 kg particles and one 100 N/m spring: the only mode is ω² = 2k/m, and the
        // bound, walking the actual links, is exact.
        let mut body = BodyDesc::cuboid([0.1, 0.0, 0.0], 0.1).unwrap();
        body.material = Material::custom(crate::body::Stiffness { structural: 100.0, shear: 0.0, bend: 0.0 }, 0.0);
        let s = Stability::of(&body, Integrator::SymplecticEuler);
        assert!((s.omega_max - 200f32.sqrt()).abs() < 1e-4, "{}", s.omega_max);
        assert!((s.critical_dt - 2.0 / s.omega_max).abs() < 1e-6);
        assert_eq!(Stability::of(&body, Integrator::SeedVerlet).critical_dt, 0.0);
        // The interior of a larger body has all 24 links: 6 structural of 100 N/m.
        let big = BodyDesc { size: glam::Vec3::splat(0.4), ..body };
        assert!((Stability::of(&big, Integrator::SymplecticEuler).omega_max - 1200f32.sqrt()).abs() < 1e-3);
    }
}
