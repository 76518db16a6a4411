//! The stability bound of an elastic body (weighted links and masses, the volume term) against
//! the truth: the highest frequency of a tiny body from a dense eigen solve of its M⁻¹K built
//! here from the model's definition (docs/materials.md), and simulations on the CPU engine just
//! under and over the critical step.

use glam::{DVec3, IVec3};
use springcut::lattice::OFFSETS;
use springcut::{BodyDesc, Face, Integrator, Material, Pin, Stability};

/// The symmetric matrix's eigenvalues by cyclic Jacobi rotations (to 1e-13 of its norm).
fn eigenvalues(mut a: Vec<Vec<f64>>) -> Vec<f64> {
    let n = a.len();
    let norm = a.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off.sqrt() <= 1e-13 * norm {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if a[p][q].abs() <= 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
            }
        }
    }
    (0..n).map(|i| a[i][i]).collect()
}

/// ω_max of `body` from a dense eigen solve of M^(-1/2)·K·M^(-1/2) on its free particles: K =
/// Σ over links of w·k·uuᵀ (w the link's share of cells) + Σ over cells of κV₀·g gᵀ (the
/// volume term's Gauss–Newton Hessian at rest, g_a = (±1, ±1, ±1)/(4p)), M = ρp³ × each
/// particle's share of its cells.
fn dense_omega_max(body: &BodyDesc) -> f64 {
    let l = body.lattice().unwrap();
    let c = body.constants(&l);
    let p = body.spacing as f64;
    let n = l.len();
    let free: Vec<usize> = (0..n).filter(|&i| !body.is_pinned(&l, i)).collect();
    let slot = |i: usize| free.iter().position(|&f| f == i);
    let mut k = vec![vec![0.0f64; 3 * free.len()]; 3 * free.len()];
    // Adds coefficient·a·bᵀ to the (i, j) block.
    let mut add = |i: usize, j: usize, coefficient: f64, a: DVec3, b: DVec3| {
        if let (Some(si), Some(sj)) = (slot(i), slot(j)) {
            for r in 0..3 {
                for s in 0..3 {
                    k[3 * si + r][3 * sj + s] += coefficient * a[r] * b[s];
                }
            }
        }
    };
    for i in 0..n {
        let at = l.coord(i);
        for (slot_k, o) in OFFSETS.iter().enumerate().step_by(2) {
            let to = at + IVec3::from_array(*o);
            if !l.contains(to) {
                continue;
            }
            let family = springcut::lattice::family(slot_k) as usize;
            let w = c.stiffness[family] * l.link_weight(at, slot_k) as f64;
            let u = IVec3::from_array(*o).as_dvec3().normalize();
            let j = l.index(to);
            add(i, i, w, u, u);
            add(j, j, w, u, u);
            add(i, j, -w, u, u);
            add(j, i, -w, u, u);
        }
    }
    let dims = IVec3::new(l.dims[0] as i32, l.dims[1] as i32, l.dims[2] as i32);
    for i in 0..n {
        let m = l.coord(i);
        if !(m + IVec3::ONE).cmplt(dims).all() {
            continue;
        }
        let corners: Vec<(usize, DVec3)> = (0..8)
            .map(|a| {
                let o = IVec3::new(a & 1, (a >> 1) & 1, (a >> 2) & 1);
                (l.index(m + o), (o.as_dvec3() * 2.0 - DVec3::ONE) / (4.0 * p))
            })
            .collect();
        for &(a, ga) in &corners {
            for &(b, gb) in &corners {
                add(a, b, c.volume_stiffness, ga, gb);
            }
        }
    }
    let mass: Vec<f64> = free.iter().map(|&i| c.particle_mass * l.mass_weight(l.coord(i)) as f64).collect();
    for r in 0..k.len() {
        for s in 0..k.len() {
            k[r][s] /= (mass[r / 3] * mass[s / 3]).sqrt();
        }
    }
    eigenvalues(k).into_iter().fold(0.0, f64::max).sqrt()
}

fn elastic_cube(cells: u32, p: f32) -> BodyDesc {
    BodyDesc::cuboid([cells as f32 * p; 3], p)
        .unwrap()
        .with_material(Material::elastic(2.0e5, 0.45, 1100.0).with_viscosity(20.0))
}

#[test]
fn the_elastic_bound_holds_and_the_estimate_finds_the_true_highest_frequency() {
    for (name, body) in [
        ("free 3×3×3", elastic_cube(2, 0.05)),
        ("3×3×3 pinned at the bottom", elastic_cube(2, 0.05).with_pin(Pin::Face(Face::MinY))),
        ("free 4×3×3", BodyDesc { size: glam::Vec3::new(0.15, 0.1, 0.1), ..elastic_cube(2, 0.05) }),
    ] {
        let truth = dense_omega_max(&body);
        let s = Stability::of(&body, Integrator::SymplecticEuler);
        let (bound, estimate) = (s.omega_max as f64, s.omega_estimate as f64);
        eprintln!("{name}: bound {bound:.2} ≥ true {truth:.2} ≥ estimate {estimate:.2} rad/s");
        assert!(bound >= truth * (1.0 - 1e-6), "{name}: the bound {bound} is below the true ω_max {truth}");
        // A Rayleigh quotient: never above the truth (up to f32 rounding up), and close to it.
        assert!(estimate <= truth * (1.0 + 1e-6), "{name}: the estimate {estimate} exceeds the true ω_max {truth}");
        assert!(estimate >= 0.98 * truth, "{name}: the estimate {estimate} misses the true ω_max {truth}");
        // The bound is not loose by orders of magnitude either.
        assert!(bound <= 2.0 * truth, "{name}: the bound {bound} is far above the true ω_max {truth}");
    }
}

#[test]
fn an_elastic_body_without_its_volume_term_or_weights_would_be_underestimated() {
    // The same ν = 0.45 cube as springs alone (ν = 1/4, no volume term) has a lower ω_max: the
    // bound must include the volume term to cover the body.
    let body = elastic_cube(2, 0.05);
    let e = *body.material.as_elastic().unwrap();
    let springs_only = body.clone().with_material(Material::Elastic(springcut::Elastic { poisson_ratio: 0.25, ..e }));
    let truth = dense_omega_max(&body);
    assert!(dense_omega_max(&springs_only) < 0.9 * truth, "the volume term raises ω_max");
    let s = Stability::of(&body, Integrator::SymplecticEuler);
    assert!(s.omega_estimate as f64 >= 0.98 * truth && s.omega_max as f64 >= truth);
}

#[test]
fn seed_verlet_on_an_elastic_body_is_bounded_by_twice_tau() {
    // Kelvin–Voigt: c/k = η/E for every family and for the volume term, so seed Verlet's limit
    // is 2η/E (unless γ·dt ≤ 2 binds first).
    let body = elastic_cube(4, 0.05);
    let e = *body.material.as_elastic().unwrap();
    let tau = e.viscosity as f64 / e.youngs_modulus as f64;
    let s = Stability::of(&body, Integrator::SeedVerlet);
    let expected = (2.0 * tau).min(2.0 / s.gamma_estimate as f64);
    assert!((s.critical_seconds - expected).abs() <= 1e-9 * expected, "{} vs {expected}", s.critical_seconds);
}

/// A ν = 0.45 cube hanging from its pinned top face under gravity, on the CPU engine (springs
/// weighed, per-particle masses, the volume term), stepped `steps` times at `dt` with
/// symplectic Euler: the largest distance of a particle from its start, or `None` when the
/// run diverged (the watchdog's verdict, or positions past 1 m).
fn hanging_cube_run(dt: f32, steps: u64) -> Option<f32> {
    hanging_cube_run_with(Integrator::SymplecticEuler, dt, steps)
}

fn hanging_cube_run_with(integrator: Integrator, dt: f32, steps: u64) -> Option<f32> {
    let body = elastic_cube(4, 0.05).with_origin(glam::Vec3::new(1.9, 1.9, 1.9)).with_pin(Pin::Face(Face::MaxY));
    let mut scene = springcut::Scene::new(body);
    scene.collision.enabled = false;
    scene.sim.integrator = integrator;
    scene.sim.dt = dt;
    scene.sim.sleep_speed = 0.0;
    let mut sim = springcut::Simulation::new(&scene, springcut::Backend::Cpu).unwrap();
    let start = sim.positions().unwrap();
    for _ in 0..steps / 100 {
        if sim.step(100).is_err() {
            return None;
        }
        let moved = sim.positions().unwrap().iter().zip(&start).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
        if !moved.is_finite() || moved >= 1.0 {
            return None;
        }
    }
    Some(sim.positions().unwrap().iter().zip(&start).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max))
}

#[test]
fn an_elastic_body_is_stable_under_the_critical_step_and_diverges_just_over_it() {
    let body = elastic_cube(4, 0.05).with_pin(Pin::Face(Face::MaxY));
    let s = Stability::of(&body, Integrator::SymplecticEuler);
    // 0.9 × the critical step (from the power-iteration estimates) stays bounded: the cube sags
    // by ρgL²/(2E) ≈ 1 mm at the bottom and rings down.
    let safe = hanging_cube_run(0.9 * s.critical_dt, 3000).expect("0.9 × the critical dt must not diverge");
    assert!(safe < 0.01, "0.9 × critical: moved {safe} m");
    // 1.15 × it diverges: the estimate finds the true limit within a few percent (measured on
    // this cube: bounded at 1.02 ×, diverged at 1.1 ×).
    assert!(hanging_cube_run(1.15 * s.critical_dt, 3000).is_none(), "1.15 × the critical dt must diverge");
    // The step the Gershgorin bound alone allows (ω_max, γ_max) is safe, and about 1.5 × too
    // cautious here: 1.5 × it is still (barely) stable, so the bound is not what picks dt.
    let (w, g) = (s.omega_max as f64, s.gamma_max as f64);
    let by_bound = 4.0 / (g + (g * g + 4.0 * w * w).sqrt());
    assert!(by_bound <= s.critical_seconds, "the bound's step {by_bound} is under the critical {}", s.critical_seconds);
    assert!(hanging_cube_run(by_bound as f32, 3000).is_some(), "the bound's step must be stable");
}

/// Neither XPBD (the cells' volume term as constraints) nor implicit Euler (its Gauss–Newton
/// blocks in the system) is bound by the volume term any more: no bound from it, and the
/// hanging cube is stable at a whole frame per step, 40 × symplectic Euler's critical step and
/// more. (Before issue 27 both had the explicit volume term's bound, and implicit Euler
/// diverged at 1.5 × it.)
#[test]
fn neither_xpbd_nor_implicit_euler_is_bounded_by_the_volume_term() {
    let body = elastic_cube(4, 0.05).with_pin(Pin::Face(Face::MaxY));
    let explicit = Stability::of(&body, Integrator::SymplecticEuler).critical_dt;
    assert!(explicit < 1.0 / 600.0, "symplectic Euler's critical dt {explicit} s");
    for (integrator, most) in [(Integrator::Xpbd, 0.05), (Integrator::ImplicitEuler, 0.01)] {
        assert_eq!(Stability::of(&body, integrator).critical_dt, f32::INFINITY, "{integrator}");
        let moved = hanging_cube_run_with(integrator, 1.0 / 60.0, 300).expect("1/60 s must not diverge");
        assert!(moved < most, "{integrator} at 1/60 s: moved {moved} m");
    }
}
