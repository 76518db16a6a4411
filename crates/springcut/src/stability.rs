//! How large a time step a body takes before an explicit integrator blows up.
//!
//! The highest angular frequency of the lattice is bounded by Gershgorin's theorem on the
//! mass-weighted stiffness matrix: a particle's row holds its own block Σ k·uuᵀ and one −k·uuᵀ
//! per link, so ω_max² ≤ 2·Σ k / m over the links of the best-connected free particle (found
//! by walking the lattice: an interior particle of a large body, but only the one link of a
//! two-particle body, where the bound is exact). The axial dampers form a matrix of the same
//! shape, so the fastest damping rate is γ_max ≤ 2·Σ c / m.
//!
//! An elastic material weighs each link by its share of cells and each particle's mass by its
//! share of its 8 cells (`Lattice::link_weight`, `Lattice::mass_weight`), so the rows are
//! 2·Σ w·k / m_i over the free particles; its volume term per cell, ½κV₀(J − 1)², adds the
//! Gauss–Newton block κV₀·g gᵀ (g = ∂J/∂x at rest, |g_a| = √3/(4p)), whose Gershgorin rows are
//! 12·κV₀/(m·p²) for every particle (m an interior particle's mass): ω_max² ≤ the springs'
//! bound + 12κ/(ρp²), γ_max likewise with the dampers and `volume_damping`. The power
//! iteration runs on the same matrices (M^(-1/2)·K·M^(-1/2)). docs/materials.md derives it.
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
//!   without damping seed Verlet gains energy at every dt;
//! - XPBD: the links and the cells' volume term are compliant constraints, unconditionally
//!   stable; only the air drag its prediction applies explicitly bounds it (drag·dt ≤ 2).

use crate::body::BodyDesc;
use crate::lattice::{self, SLOTS};
use crate::params::Integrator;

/// The bounds for one body and one scheme, computed in f64 (a stiffness of 1e19 N/m squares
/// past what f32 holds) and rounded down to f32, so that a rounded bound is never above the
/// exact one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stability {
    /// Upper bound on the highest angular frequency, rad/s.
    pub omega_max: f32,
    /// Upper bound on the fastest damping rate, 1/s: the links' dampers plus the air drag.
    pub gamma_max: f32,
    /// The highest angular frequency refined by power iteration on the body's linearised
    /// stiffness at rest (a Rayleigh quotient: at most the true value, within about a percent
    /// after the iterations run); the bound itself for bodies over 200 000 particles (`POWER_LIMIT`).
    pub omega_estimate: f32,
    /// The fastest damping rate, refined the same way (drag included).
    pub gamma_estimate: f32,
    /// Largest stable time step by the estimates, rounded down to f32; 0 when no step is
    /// stable, or when the stable ones are all below the smallest normal f32
    /// ([`Stability::critical_seconds`] tells them apart).
    pub critical_dt: f32,
    /// The same limit in f64, unrounded: 0 only when no step at all is stable (seed Verlet or
    /// explicit Euler without any damping); infinite when every step is.
    pub critical_seconds: f64,
}

/// Largest body (particles) whose frequencies are refined by power iteration; each of its
/// [`POWER_ITERATIONS`] costs one pass over the links, like a force evaluation.
pub(crate) const POWER_LIMIT: usize = 200_000;
/// Power iterations per estimate.
pub(crate) const POWER_ITERATIONS: u32 = 60;

/// What the bounds read of one body: per-family link coefficients (stiffness or damping), the
/// volume term's coefficient (`volume_stiffness` or `volume_damping`), and whether links and
/// masses are weighed by their cells ([`crate::LatticeConstants::weighted`]).
#[derive(Clone, Copy)]
struct Coefficients {
    links: [f64; 3],
    volume: f64,
    weighted: bool,
}

/// A link's weight: its share of the cells around it when the body is weighed, else 1.
fn link_weight(l: &lattice::Lattice, c: glam::IVec3, k: usize, weighted: bool) -> f64 {
    if weighted { l.link_weight(c, k) as f64 } else { 1.0 }
}

/// A particle's mass relative to an interior one: its share of its 8 cells when weighed, else 1.
fn mass_weight(l: &lattice::Lattice, c: glam::IVec3, weighted: bool) -> f64 {
    if weighted { l.mass_weight(c) as f64 } else { 1.0 }
}

/// Corner `a` (bits x, y, z: 1 = high side) of a cell: its offset from the cell's minimum
/// corner, and the sign pattern of g_a = (s_x, s_y, s_z) / (4p), the gradient of J at rest.
fn cell_corner(a: usize) -> (glam::IVec3, glam::DVec3) {
    let bit = |b: usize| ((a >> b) & 1) as i32;
    let o = glam::IVec3::new(bit(0), bit(1), bit(2));
    (o, o.as_dvec3() * 2.0 - glam::DVec3::ONE)
}

/// The largest eigenvalue of W^(-1/2)·K·W^(-1/2), K the body's linearised stiffness (or damping)
/// matrix at rest: the links' Σ w·k·uuᵀ plus, with a volume term, every cell's Gauss–Newton
/// block V·g gᵀ (g = the gradient of J over its 8 corners, `coefficients.volume` = κV₀ or c_V),
/// and W the particles' mass weights ([`mass_weight`]); over the free particles (pins hold their
/// neighbours' ends). Divided by an interior particle's mass it is ω_max² (or γ_max). By power
/// iteration from the checkerboard pattern that the highest lattice modes resemble, in f64, the
/// iterate normalised every round, so that no weight a scene accepts overflows.
fn power_max(body: &BodyDesc, l: &lattice::Lattice, coefficients: Coefficients) -> f64 {
    use glam::{DVec3, IVec3};
    let Coefficients { links: weights, volume, weighted } = coefficients;
    let n = l.len();
    let free: Vec<bool> = (0..n).map(|i| !body.is_pinned(l, i)).collect();
    // 1/√(mass weight): 1 (exact) for an unweighted body.
    let scale: Vec<f64> = (0..n).map(|i| 1.0 / mass_weight(l, l.coord(i), weighted).sqrt()).collect();
    let links: Vec<(usize, usize, f64, DVec3)> = (0..n)
        .flat_map(|i| {
            let c = l.coord(i);
            // `neighbour`: a sparse (mesh) lattice links only where the link's midpoint is inside.
            lattice::OFFSETS.iter().enumerate().step_by(2).filter_map(move |(k, o)| {
                let o = IVec3::from_array(*o);
                l.neighbour(i, k).map(|j| {
                    let w = weights[lattice::family(k) as usize] * link_weight(l, c, k, weighted);
                    (i, j, w, o.as_dvec3().normalize())
                })
            })
        })
        .filter(|&(_, _, w, _)| w > 0.0)
        .collect();
    let p = body.spacing as f64;
    let cells: Vec<[usize; 8]> = if volume > 0.0 {
        let d = IVec3::new(l.dims[0] as i32, l.dims[1] as i32, l.dims[2] as i32);
        (0..n)
            .map(|i| l.coord(i))
            .filter(|m| (*m + IVec3::ONE).cmplt(d).all())
            // A sparse lattice's cells are those whose 8 corners it holds.
            .filter_map(|m| {
                let corners: [Option<usize>; 8] = std::array::from_fn(|a| l.find(m + cell_corner(a).0));
                corners.iter().all(Option::is_some).then(|| corners.map(|c| c.unwrap_or_default()))
            })
            .collect()
    } else {
        Vec::new()
    };
    let mut x: Vec<DVec3> = (0..n)
        .map(|i| {
            let c = l.coord(i);
            let sign = if (c.x + c.y + c.z) % 2 == 0 { 1.0 } else { -1.0 };
            let wobble = 1.0 + 0.1 * ((i * 7919) % 13) as f64 / 13.0;
            if free[i] { DVec3::new(sign, -sign, sign) * wobble } else { DVec3::ZERO }
        })
        .collect();
    let mut lambda = 0.0;
    for _ in 0..POWER_ITERATIONS {
        let norm = x.iter().map(|v| v.length_squared()).sum::<f64>().sqrt();
        if norm == 0.0 || !norm.is_finite() {
            return lambda;
        }
        x.iter_mut().for_each(|v| *v /= norm);
        // The displacement the mass-scaled iterate stands for: u = W^(-1/2)·x.
        let u: Vec<DVec3> = x.iter().zip(&scale).map(|(v, &s)| *v * s).collect();
        let mut y = vec![DVec3::ZERO; n];
        for &(i, j, w, dir) in &links {
            let f = w * dir.dot(u[i] - u[j]) * dir;
            y[i] += f;
            y[j] -= f;
        }
        for corners in &cells {
            let dj: f64 = (0..8).map(|a| cell_corner(a).1.dot(u[corners[a]])).sum::<f64>() / (4.0 * p);
            for (a, &i) in corners.iter().enumerate() {
                y[i] += volume * dj * cell_corner(a).1 / (4.0 * p);
            }
        }
        for ((yi, &f), &s) in y.iter_mut().zip(&free).zip(&scale) {
            *yi = if f { *yi * s } else { DVec3::ZERO };
        }
        lambda = x.iter().zip(&y).map(|(a, b)| a.dot(*b)).sum::<f64>().max(0.0);
        x = y;
    }
    lambda
}

/// The particles whose Gershgorin rows can be the largest: every one for a body the power
/// iteration refines (pinned ones skipped), else one per class of coordinates per axis (0, 1,
/// 2, n − 3, n − 2, n − 1 stand for all: a row depends only on which neighbours exist and on the
/// cell shares along the axes), pins ignored, which can only raise the bound.
fn row_candidates(body: &BodyDesc, l: &lattice::Lattice) -> Vec<usize> {
    // A sparse (mesh) lattice has no classes of coordinates: every row is a candidate (the walk
    // ends at its first interior particle, mesh bodies being unweighted).
    if l.len() <= POWER_LIMIT || l.as_sparse().is_some() {
        return (0..l.len()).filter(|&i| !body.is_pinned(l, i)).collect();
    }
    let per_axis = |a: usize| {
        let n = l.dims[a] as i64;
        let mut v: Vec<i32> =
            [0, 1, 2, n - 3, n - 2, n - 1].into_iter().filter(|&c| c >= 0 && c < n).map(|c| c as i32).collect();
        v.dedup();
        v.sort_unstable();
        v.dedup();
        v
    };
    let (xs, ys, zs) = (per_axis(0), per_axis(1), per_axis(2));
    let mut out = Vec::with_capacity(xs.len() * ys.len() * zs.len());
    for &z in &zs {
        for &y in &ys {
            for &x in &xs {
                out.push(l.index(glam::IVec3::new(x, y, z)));
            }
        }
    }
    out
}

/// Over the free particles: the largest Gershgorin row sum of the mass-weighted link matrix for
/// the stiffness and for the damping, Σ w·k / mass_weight and Σ w·c / mass_weight over the
/// particle's links (in units of an interior particle's mass; times 2 and divided by that mass
/// they bound ω_max² and γ_max). Every link damps, those of a family without stiffness too.
/// The walk ends at the first interior particle of an unweighted body, whose row is the largest.
fn best_rows(body: &BodyDesc, l: &lattice::Lattice, c: &crate::LatticeConstants) -> (f64, f64) {
    let (mut k_best, mut c_best) = (0.0f64, 0.0f64);
    for i in row_candidates(body, l) {
        let at = l.coord(i);
        let (mut k_sum, mut c_sum, mut links) = (0.0, 0.0, 0);
        for k in 0..SLOTS {
            if l.neighbour(i, k).is_some() {
                let f = lattice::family(k) as usize;
                let w = link_weight(l, at, k, c.weighted);
                k_sum += w * c.stiffness[f];
                c_sum += w * c.damping[f];
                links += 1;
            }
        }
        let m = mass_weight(l, at, c.weighted);
        if m <= 0.0 {
            continue; // a flat body (no cells on an axis): refused by validation, skipped here
        }
        k_best = k_best.max(k_sum / m);
        c_best = c_best.max(c_sum / m);
        if links == SLOTS as u32 && !c.weighted {
            break; // an interior particle: with every stiffness ≥ 0, nothing has more
        }
    }
    (k_best, c_best)
}

/// `x` as the largest f32 not above it (a bound rounded up could be unstable).
pub(crate) fn f32_at_most(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) > x && f > 0.0 { f32::from_bits(f.to_bits() - 1) } else { f }
}

/// `x` as the smallest f32 not below it (for upper bounds on rates).
fn f32_at_least(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x && f.is_finite() { f32::from_bits(f.to_bits() + 1) } else { f }
}

impl Stability {
    /// Bounds for `body` stepped with `integrator`, without air drag.
    pub fn of(body: &BodyDesc, integrator: Integrator) -> Self {
        Self::with_drag(body, integrator, 0.0)
    }

    /// Bounds for `body` stepped with `integrator` in air of linear drag `drag` (1/s): the
    /// drag's acceleration −drag·v adds `drag` to every mode's damping rate.
    pub fn with_drag(body: &BodyDesc, integrator: Integrator, drag: f32) -> Self {
        let drag = drag.max(0.0) as f64;
        let p = body.spacing as f64;
        let (constants, m, k_row, c_row, lattice) = match body.lattice() {
            Ok(l) => {
                let constants = body.constants(&l);
                let (k_row, c_row) = best_rows(body, &l, &constants);
                (constants, body.particle_mass(&l) as f64, k_row, c_row, Some(l))
            }
            // No lattice (an invalid size): the interior of an unbounded one.
            Err(_) => {
                let constants = body.material.constants(body.spacing, 1.0);
                let sum = |v: [f64; 3]| (0..SLOTS).map(|k| v[lattice::family(k) as usize]).sum::<f64>();
                let m = constants.particle_mass;
                (constants, m, sum(constants.stiffness), sum(constants.damping), None)
            }
        };
        // The volume term's Gauss–Newton rows: per cell κV₀·|g_a|·Σ_b|g_b| = 1.5·κV₀/p² over the
        // particle's cells, divided by its mass, whose weight is its cells / 8: 12·κV₀/(m·p²) for
        // every particle (m an interior one's). The same with c_V for the damping.
        let volume_row = |v: f64| if v > 0.0 { 12.0 * v / (m * p * p) } else { 0.0 };
        let omega_bound = (2.0 * k_row / m + volume_row(constants.volume_stiffness)).sqrt();
        let gamma_bound = 2.0 * c_row / m + volume_row(constants.volume_damping);
        let stiffness = Coefficients {
            links: constants.stiffness,
            volume: constants.volume_stiffness,
            weighted: constants.weighted,
        };
        let damping =
            Coefficients { links: constants.damping, volume: constants.volume_damping, weighted: constants.weighted };
        let refined = lattice.as_ref().filter(|l| l.len() <= POWER_LIMIT).map(|l| {
            let k = power_max(body, l, stiffness);
            let g = power_max(body, l, damping);
            ((k / m).sqrt().min(omega_bound), (g / m).min(gamma_bound))
        });
        let (omega, gamma_links) = refined.unwrap_or((omega_bound, gamma_bound));
        let gamma = gamma_links + drag;
        let critical = match integrator {
            Integrator::SymplecticEuler | Integrator::VelocityVerlet => {
                let d = gamma + (gamma * gamma + 4.0 * omega * omega).sqrt();
                if d > 0.0 { 4.0 / d } else { f64::INFINITY }
            }
            // The links and the cells' volume term (its Gauss–Newton blocks in the system) only
            // remove energy: no step is too large for them (accuracy is another matter).
            Integrator::ImplicitEuler => f64::INFINITY,
            // The links and the cells' volume term are constraints, but the prediction applies
            // the air drag explicitly, v·(1 − drag·dt): stable while drag·dt ≤ 2.
            Integrator::Xpbd => {
                if drag > 0.0 {
                    2.0 / drag
                } else {
                    f64::INFINITY
                }
            }
            Integrator::SeedVerlet | Integrator::ExplicitEuler => {
                // det = 1 − γdt + f·ω²dt²: f = ½ for seed Verlet, 1 for explicit Euler; per
                // mode dt ≤ γ/(f·ω²) with γ = (c/k)·ω² + drag, least at the fastest mode. Each
                // family (and the volume term) has its own ratio c/k; a mode's γ/ω² lies between
                // them, so the least ratio bounds every mode (for an elastic material all are
                // τ = η/E).
                let tau = (0..3)
                    .filter(|&f| constants.stiffness[f] > 0.0)
                    .map(|f| constants.damping[f] / constants.stiffness[f])
                    .chain(
                        (constants.volume_stiffness > 0.0)
                            .then(|| constants.volume_damping / constants.volume_stiffness),
                    )
                    .fold(f64::INFINITY, f64::min);
                let ratio = if integrator == Integrator::SeedVerlet { 2.0 } else { 1.0 };
                let by_ratio =
                    if tau.is_finite() && omega > 0.0 { ratio * (tau + drag / (omega * omega)) } else { f64::INFINITY };
                let by_rate = if gamma > 0.0 { 2.0 / gamma } else { f64::INFINITY };
                by_ratio.min(by_rate)
            }
        };
        let critical_dt = if critical.is_infinite() {
            f32::INFINITY
        } else {
            let dt = f32_at_most(critical);
            if dt < f32::MIN_POSITIVE { 0.0 } else { dt }
        };
        Self {
            omega_max: f32_at_least(omega_bound),
            gamma_max: f32_at_least(gamma_bound + drag),
            omega_estimate: f32_at_least(omega),
            gamma_estimate: f32_at_least(gamma),
            critical_dt,
            critical_seconds: critical,
        }
    }

    /// A time step safely under the limit (half of it), never above `current / 2` when the
    /// current one failed; 0 when no time step an f32 holds is stable.
    pub fn suggested_dt(&self, current: f32) -> f32 {
        let half = f32_at_most(0.5 * self.critical_seconds);
        if half >= f32::MIN_POSITIVE { half.min(0.5 * current) } else { 0.0 }
    }

    /// Why no step is stable, as advice that names what to change (`None` when one is).
    pub fn no_step_reason(&self, integrator: Integrator) -> Option<String> {
        if self.critical_seconds == 0.0 {
            Some(format!(
                "{integrator} without damping gains energy at every dt; give the material damping (`viscosity`, or \
                 `damping` in the lattice form) or the air drag, or use symplectic-euler or velocity-verlet"
            ))
        } else if self.suggested_dt(f32::MAX) == 0.0 {
            let others = if integrator == Integrator::Xpbd { "implicit-euler" } else { "xpbd or implicit-euler" };
            Some(format!(
                "{integrator} is stable only below dt = {:.3e} s, less than the smallest time step an f32 holds; \
                 lower the stiffness (youngs_modulus), damping (viscosity) or drag, raise the mass (density) or the \
                 spacing, or use {others}",
                self.critical_seconds
            ))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;

    #[test]
    fn cube_drop_material_is_stable_at_its_dt() {
        let springs = crate::material::Stiffness { structural: 2e4, shear: 2e4, bend: 1e4 };
        let body = BodyDesc::cuboid([0.9; 3], 0.1).unwrap().with_material(Material::custom(springs, 10.0));
        for i in [Integrator::SeedVerlet, Integrator::SymplecticEuler, Integrator::VelocityVerlet] {
            assert!(Stability::of(&body, i).critical_dt > 5e-4, "{i}");
        }
        // seed Verlet's limit is 2c/k = 2·10/2e4, explicit Euler's c/k.
        assert!((Stability::of(&body, Integrator::SeedVerlet).critical_dt - 1e-3).abs() < 1e-9);
        assert!((Stability::of(&body, Integrator::ExplicitEuler).critical_dt - 5e-4).abs() < 1e-9);
    }

    #[test]
    fn an_elastic_bound_is_the_closed_form_at_any_size() {
        // Every particle of a weighed cuboid has the same row: 2·(6·k_struct + 12·k_shear +
        // 6·k_bend)/(ρp³) = 31.5·μ/(ρp²), plus the volume term's 12·κ/(ρp²); the same for a body
        // the power iteration refines and for one too large for it (classes of coordinates).
        let m = Material::elastic(3.0e5, 0.4, 1200.0).with_viscosity(30.0);
        let e = *m.as_elastic().unwrap();
        let p = 0.01f64;
        let closed = ((31.5 * e.shear_modulus() + 12.0 * e.volume_modulus()) / (e.density as f64 * p * p)).sqrt();
        for cells in [4u32, 60] {
            let body = BodyDesc::cuboid([cells as f32 * 0.01; 3], 0.01).unwrap().with_material(m);
            let bound = Stability::of(&body, Integrator::SymplecticEuler).omega_max as f64;
            assert!((bound - closed).abs() <= 1e-5 * closed, "{cells} cells: {bound} vs {closed}");
        }
    }

    /// Found by the API fuzzer (seed 87): XPBD with `drag = 1e30` reported "dt < inf s", and
    /// `dt = "auto"` diverged at step 2, because its prediction applies the drag explicitly.
    #[test]
    fn xpbd_is_bounded_by_its_explicit_drag() {
        let body = BodyDesc::cuboid([0.3, 0.1, 0.1], 0.1).unwrap();
        assert_eq!(Stability::of(&body, Integrator::Xpbd).critical_dt, f32::INFINITY);
        for drag in [1e3f32, 1e30] {
            let s = Stability::with_drag(&body, Integrator::Xpbd, drag);
            assert!((s.critical_seconds - 2.0 / drag as f64).abs() <= 1e-12 * s.critical_seconds, "{drag}");
            assert!(s.suggested_dt(f32::MAX) as f64 * drag as f64 <= 1.0 + 1e-6, "{drag}");
        }
        // Implicit Euler takes the drag implicitly, 1/(1 + drag·dt): no bound.
        assert_eq!(Stability::with_drag(&body, Integrator::ImplicitEuler, 1e30).critical_dt, f32::INFINITY);
    }

    /// XPBD projects the cells' volume term as constraints (compliance 1/(κV₀)), so a stiff
    /// volume term (ν → 1/2) bounds its step no more than the links do: only the drag does.
    #[test]
    fn xpbd_is_not_bounded_by_the_volume_term() {
        let body = BodyDesc::cuboid([0.2; 3], 0.05)
            .unwrap()
            .with_material(Material::elastic(2.0e5, 0.49, 1100.0).with_viscosity(20.0));
        assert!(body.constants(&body.lattice().unwrap()).volume_stiffness > 0.0, "ν = 0.49 has a volume term");
        assert_eq!(Stability::of(&body, Integrator::Xpbd).critical_dt, f32::INFINITY);
        let s = Stability::with_drag(&body, Integrator::Xpbd, 10.0);
        assert!((s.critical_seconds - 0.2).abs() <= 1e-12, "2/drag: {}", s.critical_seconds);
        // The explicit schemes still see the volume term's modes.
        assert!(Stability::of(&body, Integrator::SymplecticEuler).critical_dt.is_finite());
    }

    #[test]
    fn undamped_single_spring_limit_is_two_over_omega() {
        // Two 1 kg particles and one 100 N/m spring: the only mode is ω² = 2k/m, and the
        // bound, walking the actual links, is exact.
        let mut body = BodyDesc::cuboid([0.1, 0.0, 0.0], 0.1).unwrap();
        body = body.with_material(Material::custom(
            crate::material::Stiffness { structural: 100.0, shear: 0.0, bend: 0.0 },
            0.0,
        ));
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
        body = body.with_material(Material::custom(
            crate::material::Stiffness { structural: 100.0, shear: 0.0, bend: 0.0 },
            2.0,
        ));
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
