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
    /// The highest angular frequency refined by power iteration on the body's linearised
    /// stiffness at rest (a Rayleigh quotient: at most the true value, within about a percent
    /// after the iterations run); the bound itself for bodies over 200 000 particles (`POWER_LIMIT`).
    pub omega_estimate: f32,
    /// The fastest damping rate, refined the same way.
    pub gamma_estimate: f32,
    /// Largest stable time step by the estimates; 0 when no step is stable.
    pub critical_dt: f32,
}

/// Largest body (particles) whose frequencies are refined by power iteration; each of its
/// [`POWER_ITERATIONS`] costs one pass over the links, like a force evaluation.
pub(crate) const POWER_LIMIT: usize = 200_000;
/// Power iterations per estimate.
pub(crate) const POWER_ITERATIONS: u32 = 60;

/// The largest eigenvalue of the linearised link matrix Σ w·uuᵀ (weights per family) at rest,
/// over the free particles (pins hold their neighbours' ends), by power iteration from the
/// checkerboard pattern that the highest lattice modes resemble.
fn power_max(body: &BodyDesc, l: &lattice::Lattice, weights: [f32; 3]) -> f32 {
    use glam::{IVec3, Vec3};
    let n = l.len();
    let free: Vec<bool> = (0..n).map(|i| !body.is_pinned(l, i)).collect();
    let links: Vec<(usize, usize, f32, Vec3)> = (0..n)
        .flat_map(|i| {
            let c = l.coord(i);
            lattice::OFFSETS.iter().enumerate().step_by(2).filter_map(move |(k, o)| {
                let o = IVec3::from_array(*o);
                l.contains(c + o).then(|| {
                    let w = weights[match lattice::family(k) {
                        lattice::Family::Structural => 0,
                        lattice::Family::Shear => 1,
                        lattice::Family::Bend => 2,
                    }];
                    (i, l.index(c + o), w, o.as_vec3().normalize())
                })
            })
        })
        .filter(|&(_, _, w, _)| w > 0.0)
        .collect();
    let mut x: Vec<Vec3> = (0..n)
        .map(|i| {
            let c = l.coord(i);
            let sign = if (c.x + c.y + c.z) % 2 == 0 { 1.0 } else { -1.0 };
            let wobble = 1.0 + 0.1 * ((i * 7919) % 13) as f32 / 13.0;
            if free[i] { Vec3::new(sign, -sign, sign) * wobble } else { Vec3::ZERO }
        })
        .collect();
    let mut lambda = 0.0;
    for _ in 0..POWER_ITERATIONS {
        let norm = x.iter().map(|v| v.length_squared()).sum::<f32>().sqrt();
        if norm == 0.0 {
            return 0.0;
        }
        x.iter_mut().for_each(|v| *v /= norm);
        let mut y = vec![Vec3::ZERO; n];
        for &(i, j, w, u) in &links {
            let f = w * u.dot(x[i] - x[j]) * u;
            y[i] += f;
            y[j] -= f;
        }
        for (yi, &f) in y.iter_mut().zip(&free) {
            if !f {
                *yi = Vec3::ZERO;
            }
        }
        lambda = x.iter().zip(&y).map(|(a, b)| a.dot(*b)).sum::<f32>();
        x = y;
    }
    lambda.max(0.0)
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
        let refined = body.lattice().ok().filter(|l| l.len() <= POWER_LIMIT).map(|l| {
            let k = power_max(body, &l, [s.structural, s.shear, s.bend]);
            let g = power_max(body, &l, [c; 3]);
            ((k / m).sqrt().min(omega_max), (g / m).min(gamma_max))
        });
        let (omega_estimate, gamma_estimate) = refined.unwrap_or((omega_max, gamma_max));
        let bound = (omega_max, gamma_max);
        let (omega_max, gamma_max) = (omega_estimate, gamma_estimate);
        let critical_dt = match integrator {
            Integrator::SymplecticEuler | Integrator::VelocityVerlet => {
                4.0 / (gamma_max + (gamma_max * gamma_max + 4.0 * omega_max * omega_max).sqrt())
            }
            // Only removes energy: no step is too large for stability (accuracy is another matter).
            Integrator::Xpbd | Integrator::ImplicitEuler => f32::INFINITY,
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
        Self { omega_max: bound.0, gamma_max: bound.1, omega_estimate, gamma_estimate, critical_dt }
    }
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

    #[test]
    fn power_iteration_finds_the_free_chains_highest_mode() {
        // N = 10 particles in a free-free chain: ω_j² = 4(k/m)·sin²(jπ/2N), j < N.
        let mut body = BodyDesc::cuboid([0.9, 0.0, 0.0], 0.1).unwrap();
        body.material = Material::custom(crate::body::Stiffness { structural: 100.0, shear: 0.0, bend: 0.0 }, 2.0);
        let exact = (4.0f32 * 100.0).sqrt() * (9.0 * std::f32::consts::PI / 20.0).sin();
        let s = Stability::of(&body, Integrator::SymplecticEuler);
        assert!((s.omega_estimate - exact).abs() < 0.01 * exact, "{} vs {exact}", s.omega_estimate);
        assert!(s.omega_estimate <= s.omega_max + 1e-4, "the bound holds");
        // Every link damps, the zero-stiffness bend links (second neighbours) too: the damping
        // matrix is c·(L₁ + L₂). Its top eigenvalue from the dense 10×10 matrix, by a long f64
        // power iteration on the shifted matrix (all eigenvalues ≥ 0, so no sign trouble).
        let n = 10;
        let mut dense = vec![vec![0.0f64; n]; n];
        for i in 0..n {
            for j in [i + 1, i + 2] {
                if j < n {
                    dense[i][i] += 2.0;
                    dense[j][j] += 2.0;
                    dense[i][j] -= 2.0;
                    dense[j][i] -= 2.0;
                }
            }
        }
        let mut v: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 1.0 } else { -0.7 }).collect();
        let mut gamma = 0.0;
        for _ in 0..5000 {
            let w: Vec<f64> = (0..n).map(|i| (0..n).map(|j| dense[i][j] * v[j]).sum()).collect();
            let norm = w.iter().map(|x| x * x).sum::<f64>().sqrt();
            gamma = (0..n).map(|i| w[i] * v[i]).sum::<f64>() / v.iter().map(|x| x * x).sum::<f64>();
            v = w.iter().map(|x| x / norm).collect();
        }
        let gamma = gamma as f32;
        assert!((s.gamma_estimate - gamma).abs() < 0.01 * gamma, "{} vs {gamma}", s.gamma_estimate);
    }
}
