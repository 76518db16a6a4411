//! The elastic model on both engines: weighted links and masses and the lattice cells' volume
//! term (`volume_forces`). The forces are the gradient of the energy the diagnostic sums
//! independently (`energy.rs`), an undamped body conserves that energy, the two engines agree,
//! a cut switches the cells it breaks off, and a body weighs its density times its volume.

use crate::common;

use common::engines;

use glam::Vec3;
use springcut::{
    Backend, Blade, BodyDesc, Collision, CutMode, Face, Forces, Integrator, Mass, Material, Pin, Room, Scene,
    SimParams, Simulation, Stiffness,
};

const E: f32 = 1.0e5;
const RHO: f32 = 1000.0;
const P: f32 = 0.1;

/// An elastic body of `size` at spacing 0.1 m (E = 100 kPa, ρ = 1000 kg/m³, no viscosity) in a
/// large room, without gravity, contacts or sleeping.
fn elastic_scene(size: [f32; 3], nu: f32, integrator: Integrator, dt: f32) -> Scene {
    let body = BodyDesc::cuboid(size, P)
        .unwrap()
        .with_origin(Vec3::new(1.5, 1.5, 1.5))
        .with_material(Material::elastic(E, nu, RHO));
    Scene {
        room: Room { min: Vec3::splat(-10.0), max: Vec3::splat(10.0), ..Room::default() },
        forces: Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 },
        collision: Collision { enabled: false, ..Collision::default() },
        sim: SimParams { dt, substeps: 1, integrator, iterations: 1, sleep_speed: 0.0, ..SimParams::default() },
        ..Scene::new(body)
    }
}

/// Share of particle `c`'s 8 cells inside a lattice of `dims` (1, 1/2, 1/4, 1/8), written out
/// here rather than taken from the crate.
fn mass_share(c: glam::IVec3, dims: [u32; 3]) -> f64 {
    (0..3).map(|a| if c[a] == 0 || c[a] == dims[a] as i32 - 1 { 0.5 } else { 1.0 }).product()
}

/// A small deterministic generator (xorshift), uniform in [−1, 1).
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) as f32
    }
}

/// The accelerations the engine computes at the current state: one symplectic-Euler step from
/// rest gives v = a·dt.
fn accelerations(sim: &mut Simulation) -> Vec<Vec3> {
    let dt = sim.sim_params().dt;
    let x = sim.positions().unwrap();
    sim.set_velocities(&vec![Vec3::ZERO; x.len()]).unwrap();
    sim.step(1).unwrap();
    let a = sim.velocities().unwrap().iter().map(|v| *v / dt).collect();
    sim.set_positions(&x).unwrap();
    a
}

/// Moves every particle by up to a fifth of the spacing (deterministically) and checks the
/// engine's accelerations against −∇E/m, E the diagnostic's elastic energy (springs and volume
/// term, `energy.rs`), by central differences per particle and axis.
fn assert_forces_are_minus_the_energy_gradient(sim: &mut Simulation) {
    let engine = sim.engine_choice().engine;
    let lattice = sim.layout().spans()[0].lattice.clone();
    let mut noise = Noise(0x9e3779b97f4a7c15);
    let x0: Vec<Vec3> = sim
        .positions()
        .unwrap()
        .iter()
        .map(|x| *x + Vec3::new(noise.next(), noise.next(), noise.next()) * 0.02)
        .collect();
    sim.set_positions(&x0).unwrap();
    let a = accelerations(sim);
    let full_mass = (RHO * P * P * P) as f64;
    let (mut worst, mut largest) = (0.0f64, 0.0f64);
    for i in 0..x0.len() {
        let m = full_mass * mass_share(lattice.coord(i), lattice.dims);
        for axis in 0..3 {
            // Central differences of the f64 energy, over the step the f32 positions really take.
            let (mut xp, mut xm) = (x0.clone(), x0.clone());
            xp[i][axis] += 1e-4;
            xm[i][axis] -= 1e-4;
            let h = xp[i][axis] as f64 - xm[i][axis] as f64;
            sim.set_positions(&xp).unwrap();
            let ep = sim.energy().unwrap().elastic;
            sim.set_positions(&xm).unwrap();
            let em = sim.energy().unwrap().elastic;
            let expected = -(ep - em) / h / m;
            worst = worst.max((a[i][axis] as f64 - expected).abs());
            largest = largest.max(expected.abs());
        }
    }
    sim.set_positions(&x0).unwrap();
    eprintln!("{engine:?}: largest acceleration {largest:.4e} m/s², worst difference {worst:.3e}");
    assert!(largest > 10.0, "{engine:?}: the deformation loads the body ({largest})");
    assert!(worst < 1e-4 * largest, "{engine:?}: forces differ from −∇E/m by {worst:e} (largest {largest:e})");
}

#[test]
fn volume_and_spring_forces_are_minus_the_gradient_of_the_energy() {
    // 4 × 3 × 3 particles, 12 cells.
    let scene = elastic_scene([0.3, 0.2, 0.2], 0.45, Integrator::SymplecticEuler, 1e-5);
    for mut sim in engines(&scene) {
        assert_forces_are_minus_the_energy_gradient(&mut sim);
    }
}

#[test]
fn the_volume_term_changes_the_forces_of_a_squeezed_body() {
    // ν = 0.45 and ν = 0.25 with the same shear modulus have the same springs: only the volume
    // term tells them apart, and it resists the squeeze.
    let mu = E as f64 / (2.0 * 1.45);
    let springs_only = (2.0 * mu * 1.25) as f32;
    let squeeze = |sim: &Simulation| -> Vec<Vec3> {
        let c = sim.centroid().unwrap();
        sim.positions().unwrap().iter().map(|x| c + (*x - c) * Vec3::new(1.0, 0.95, 1.0)).collect()
    };
    let mut with =
        Simulation::new(&elastic_scene([0.2; 3], 0.45, Integrator::SymplecticEuler, 1e-5), Backend::Cpu).unwrap();
    let mut scene = elastic_scene([0.2; 3], 0.25, Integrator::SymplecticEuler, 1e-5);
    scene.bodies[0] = scene.bodies[0].clone().with_material(Material::elastic(springs_only, 0.25, RHO));
    let mut without = Simulation::new(&scene, Backend::Cpu).unwrap();
    let x = squeeze(&with);
    with.set_positions(&x).unwrap();
    without.set_positions(&x).unwrap();
    let (a, b) = (accelerations(&mut with), accelerations(&mut without));
    // The top layer (y = 2) is pushed up harder with the volume term.
    let top: Vec<usize> = (0..x.len()).filter(|&i| with.layout().spans()[0].lattice.coord(i).y == 2).collect();
    for &i in &top {
        assert!(a[i].y > b[i].y + 1.0, "particle {i}: {} vs {}", a[i].y, b[i].y);
    }
}

/// The engines' accelerations from a force on every particle: m = F·dt / v after one step.
fn engine_masses(sim: &mut Simulation) -> Vec<f64> {
    let n = sim.particle_count();
    let dt = sim.sim_params().dt as f64;
    for i in 0..n {
        sim.set_external_force(i as u32, Vec3::new(0.0, 10.0, 0.0)).unwrap();
    }
    sim.step(1).unwrap();
    let v = sim.velocities().unwrap();
    sim.clear_external_forces();
    v.iter().map(|v| 10.0 * dt / v.y as f64).collect()
}

#[test]
fn an_elastic_body_weighs_its_density_times_its_volume_on_both_engines() {
    let size = [0.3, 0.2, 0.4];
    let scene = elastic_scene(size, 0.45, Integrator::SymplecticEuler, 1e-5);
    let expected = RHO as f64 * size.iter().map(|&s| s as f64).product::<f64>();
    for mut sim in engines(&scene) {
        let m = engine_masses(&mut sim);
        let total: f64 = m.iter().sum();
        let engine = sim.engine_choice().engine;
        assert!((total / expected - 1.0).abs() < 1e-4, "{engine:?}: {total} kg, expected {expected} kg");
        // Corners carry 1/8 of an interior particle, faces 1/2.
        let lattice = sim.layout().spans()[0].lattice.clone();
        for (i, &mi) in m.iter().enumerate() {
            let want = (RHO * P * P * P) as f64 * mass_share(lattice.coord(i), lattice.dims);
            assert!((mi / want - 1.0).abs() < 1e-3, "{engine:?}: particle {i} weighs {mi} kg, expected {want}");
        }
    }
}

/// The largest |E(t) − E(0)| over 0.2 s of an undamped ν = 0.45 cube released from a 10 %
/// squeeze, stepped by velocity Verlet at `dt`, with E(0); per engine.
fn energy_drift(dt: f32) -> Vec<(String, f64, f64)> {
    let scene = elastic_scene([0.3; 3], 0.45, Integrator::VelocityVerlet, dt);
    let steps = (0.01 / dt as f64).round() as u64;
    let mut out = Vec::new();
    for mut sim in engines(&scene) {
        let c = sim.centroid().unwrap();
        let x: Vec<Vec3> = sim.positions().unwrap().iter().map(|x| c + (*x - c) * Vec3::new(1.0, 0.9, 1.0)).collect();
        sim.set_positions(&x).unwrap();
        let e0 = sim.energy().unwrap();
        let (mut drift, mut least_elastic) = (0.0f64, f64::INFINITY);
        for _ in 0..20 {
            sim.step(steps).unwrap();
            let e = sim.energy().unwrap();
            drift = drift.max((e.total() - e0.total()).abs());
            least_elastic = least_elastic.min(e.elastic);
        }
        let engine = format!("{:?}", sim.engine_choice().engine);
        assert!(least_elastic < 0.5 * e0.elastic, "{engine}: the body oscillates ({least_elastic} of {})", e0.elastic);
        out.push((engine, drift, e0.total()));
    }
    out
}

#[test]
fn an_undamped_squeezed_body_conserves_energy_with_velocity_verlet() {
    // ω_max² ≤ (2·15.75·μ + 12·κ)/(ρp²): dt_crit = 2/ω_max ≈ 3 ms, well above these steps.
    // Velocity Verlet's energy error is bounded and of second order in dt: conservative forces
    // (the gradient of the energy summed) show it by a small drift that falls by about 4 when
    // dt halves; a force that is not the gradient would drift at any dt.
    // (Below 1e-4 s the f32 rounding of the positions, about 1e-4 of E here, takes over.)
    let (coarse, fine) = (energy_drift(4e-4), energy_drift(2e-4));
    for ((engine, d1, e0), (_, d2, _)) in coarse.iter().zip(&fine) {
        eprintln!("{engine}: E0 {e0:.6e} J, largest drift {d1:.3e} J at dt 4e-4 s, {d2:.3e} J at 2e-4 s");
        assert!(*d2 < 2e-3 * e0, "{engine}: energy drifted by {d2} J of {e0}");
        assert!(d1 / d2 > 3.0, "{engine}: second order: {d1} J at dt, {d2} J at dt/2");
    }
}

#[test]
fn a_pinned_elastic_block_agrees_on_both_engines() {
    // Every scheme reads the weights and the volume term: explicit (seed Verlet), XPBD
    // (compliance 1/(w·k)) and implicit Euler (w·k and w·c in its matrix).
    for (integrator, iterations) in [(Integrator::SeedVerlet, 1), (Integrator::Xpbd, 4), (Integrator::ImplicitEuler, 8)]
    {
        let mut scene = elastic_scene([0.4, 0.2, 0.2], 0.45, integrator, 2e-4);
        scene.sim.iterations = iterations;
        scene.forces.gravity = Vec3::new(0.0, -9.81, 0.0);
        let material = Material::elastic(E, 0.45, RHO).with_viscosity(5.0);
        scene.bodies[0] = scene.bodies[0].clone().with_material(material).with_pin(Pin::Face(Face::MinX));
        let ctx = require_gpu!();
        let mut gpu = Simulation::builder().context(ctx).build(&scene).unwrap();
        let mut cpu = Simulation::new(&scene, Backend::Cpu).unwrap();
        gpu.step(200).unwrap();
        cpu.step(200).unwrap();
        let (a, b) = (gpu.positions().unwrap(), cpu.positions().unwrap());
        let d = a.iter().zip(&b).map(|(p, q)| p.distance(*q)).fold(0.0, f32::max);
        let sag = cpu.centroid().unwrap().y - 1.6;
        eprintln!("{integrator}: max distance after 200 steps {d:e} m; centroid sag {sag} m");
        assert!(sag < -1e-4, "{integrator}: the block sags under gravity ({sag} m)");
        assert!(d < 1e-5, "{integrator}: max distance {d} m");
    }
}

/// The contact response once used the body's interior inverse mass for every particle, so a
/// weighted body's lighter face particles took too small a share of an impulse from another
/// body: momentum was not conserved. A lattice cube (1 kg per particle) hits an elastic one
/// (face particles ½ kg) face on, in free space.
#[test]
fn contacts_of_light_boundary_particles_conserve_momentum() {
    let stiffness = Stiffness { structural: 2.0e4, shear: 2.0e4, bend: 5.0e3 };
    let hammer = BodyDesc::cuboid([0.2; 3], P)
        .unwrap()
        .with_origin(Vec3::new(1.0, 1.5, 1.5))
        .with_material(Material::custom(stiffness, 0.0))
        .with_mass(Mass::PerParticle(1.0))
        .with_velocity(Vec3::new(1.0, 0.0, 0.0));
    let mut scene = elastic_scene([0.2; 3], 0.45, Integrator::VelocityVerlet, 2e-4);
    scene.bodies[0] = scene.bodies[0].clone().with_origin(Vec3::new(1.35, 1.5, 1.5));
    scene.bodies.insert(0, hammer);
    scene.collision.enabled = true;
    for mut sim in engines(&scene) {
        let spans = sim.layout().spans().to_vec();
        let mass = |i: usize| {
            let s = spans.iter().find(|s| s.range().contains(&i)).unwrap();
            if s.base == 0 {
                1.0
            } else {
                (RHO * P * P * P) as f64 * mass_share(s.lattice.coord(i - s.base), s.lattice.dims)
            }
        };
        let momentum = |sim: &Simulation| {
            let v = sim.velocities().unwrap();
            (0..v.len()).map(|i| v[i].as_dvec3() * mass(i)).fold(glam::DVec3::ZERO, |a, b| a + b)
        };
        let before = momentum(&sim);
        sim.step(750).unwrap();
        let after = momentum(&sim);
        let target: f64 = spans[1].range().map(|i| sim.velocities().unwrap()[i].x as f64 * mass(i)).sum();
        let engine = sim.engine_choice().engine;
        eprintln!("{engine:?}: momentum {before} -> {after}; the target took {target}");
        assert!(target > 0.2 * before.x, "{engine:?}: the cubes collided ({target} of {})", before.x);
        assert!((after - before).length() < 1e-3 * before.length(), "{engine:?}: {before} -> {after}");
    }
}

/// A blade through the plane x = 1.65 across the whole 0.4 × 0.2 × 0.2 block at (1.5, 1.5, 1.5):
/// it breaks every link crossing it, so the 2 × 2 cells between x = 1.6 and 1.7.
fn cut_at_x(sim: &mut Simulation) -> u32 {
    let a = Vec3::new(1.65, 1.45, 1.45);
    let blade = Blade::new(a, a + Vec3::new(0.0, 0.0, 0.3), a + Vec3::new(0.0, 1.0, 0.0), 0.3).unwrap();
    let report = sim.cut(&blade, CutMode::Discrete).unwrap();
    assert_eq!(report.pieces, 2);
    report.links_cut
}

#[test]
fn a_cut_switches_off_the_volume_term_of_the_cells_it_breaks() {
    // ν = 0.45 against ν = 0.25 with the same shear modulus: the same springs, so the energies
    // differ by the volume term alone, ½·κV₀·(J − 1)² per intact cell; J = s³ for positions
    // scaled by s. 16 cells, 4 of them cut.
    let mu = E as f64 / (2.0 * 1.45);
    let nu = 0.45f64;
    let kappa = E as f64 * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)) - mu;
    let cell = kappa * (P as f64).powi(3) * 0.5 * (0.95f64.powi(3) - 1.0).powi(2);
    let springs_only = Material::elastic((2.0 * mu * 1.25) as f32, 0.25, RHO);
    let with = elastic_scene([0.4, 0.2, 0.2], 0.45, Integrator::SymplecticEuler, 2e-4);
    let mut without = with.clone();
    without.bodies[0] = without.bodies[0].clone().with_material(springs_only);
    for (mut a, mut b) in engines(&with).into_iter().zip(engines(&without)) {
        let engine = a.engine_choice().engine;
        let scaled: Vec<Vec3> =
            a.positions().unwrap().iter().map(|x| Vec3::splat(1.5) + (*x - Vec3::splat(1.5)) * 0.95).collect();
        let volume = |a: &mut Simulation, b: &mut Simulation| {
            a.set_positions(&scaled).unwrap();
            b.set_positions(&scaled).unwrap();
            a.energy().unwrap().elastic - b.energy().unwrap().elastic
        };
        let intact = volume(&mut a, &mut b);
        assert!((intact / (16.0 * cell) - 1.0).abs() < 1e-4, "{engine:?}: {intact} J, expected 16 × {cell}");
        assert_eq!(cut_at_x(&mut a), cut_at_x(&mut b));
        let cut = volume(&mut a, &mut b);
        assert!((cut / (12.0 * cell) - 1.0).abs() < 1e-4, "{engine:?}: {cut} J after the cut, expected 12 × {cell}");
        // And the kernels leave the cut cells out as the energy does.
        assert_forces_are_minus_the_energy_gradient(&mut a);
    }
}

#[test]
fn a_cut_elastic_block_pinned_at_one_end_drops_its_free_part() {
    let mut scene = elastic_scene([0.4, 0.2, 0.2], 0.45, Integrator::SeedVerlet, 2e-4);
    scene.forces.gravity = Vec3::new(0.0, -9.81, 0.0);
    scene.bodies[0] = scene.bodies[0].clone().with_pin(Pin::Face(Face::MinX));
    for mut sim in engines(&scene) {
        let engine = sim.engine_choice().engine;
        cut_at_x(&mut sim);
        sim.step(1500).unwrap(); // 0.3 s: a free fall of 0.44 m
        let x = sim.positions().unwrap();
        let lattice = sim.layout().spans()[0].lattice.clone();
        let drop = |near: bool| {
            let part: Vec<f32> =
                (0..x.len()).filter(|&i| (lattice.coord(i).x <= 1) == near).map(|i| 1.6 - x[i].y).collect();
            part.iter().sum::<f32>() / part.len() as f32
        };
        let (held, free) = (drop(true), drop(false));
        eprintln!("{engine:?}: the pinned part dropped {held} m, the cut-off part {free} m");
        assert!(held < 0.02, "{engine:?}: the pinned part hangs on ({held} m)");
        assert!(free > 0.4, "{engine:?}: the cut-off part falls freely ({free} m)");
    }
}

#[test]
fn the_profile_times_volume_forces_only_when_a_body_has_a_volume_term() {
    for (nu, listed) in [(0.45, true), (0.25, false)] {
        let scene = elastic_scene([0.2; 3], nu, Integrator::SymplecticEuler, 1e-4);
        for sim in engines(&scene) {
            let engine = sim.engine_choice().engine;
            let names: Vec<&str> = sim.profile(1).unwrap().into_iter().map(|(n, _)| n).collect();
            assert_eq!(names.contains(&"volume_forces"), listed, "{engine:?}, ν = {nu}: {names:?}");
            assert!(names.contains(&"spring_forces"), "{engine:?}: {names:?}");
        }
    }
}

/// XPBD (compliance 1/(w·k)) and implicit Euler (masses, w·k and w·c in its matrix) against
/// an explicit step: from rest at a deformed state, one step of any scheme moves each particle
/// by dt²·a to first order (the schemes differ by O((ω·dt)²), here ω_max·dt ≈ 0.07), a (the
/// explicit accelerations) being −∇E/m by the gradient test. A link or mass left unweighted
/// would move the boundary particles by a different O(1) amount.
#[test]
fn xpbd_and_implicit_euler_steps_follow_the_weighted_forces() {
    let dt = 1e-4;
    let mut noise = Noise(0x2545f4914f6cdd1d);
    let base = elastic_scene([0.2; 3], 0.45, Integrator::SymplecticEuler, dt);
    let x0: Vec<Vec3> = Simulation::new(&base, Backend::Cpu)
        .unwrap()
        .positions()
        .unwrap()
        .iter()
        .map(|x| *x - Vec3::splat(1.5) + Vec3::new(noise.next(), noise.next(), noise.next()) * 0.01)
        .collect();
    let moved = |integrator: Integrator, iterations: u32| -> Vec<Vec<Vec3>> {
        let mut scene = elastic_scene([0.2; 3], 0.45, integrator, dt);
        scene.sim.iterations = iterations;
        scene.sim.tolerance = 1e-7;
        scene.bodies[0].origin = Vec3::ZERO; // near the origin: f32 keeps the small moves
        engines(&scene)
            .into_iter()
            .map(|mut sim| {
                sim.set_positions(&x0).unwrap();
                sim.step(1).unwrap();
                sim.positions().unwrap().iter().zip(&x0).map(|(x, x0)| *x - *x0).collect()
            })
            .collect()
    };
    let explicit = moved(Integrator::SymplecticEuler, 1);
    for (integrator, iterations) in [(Integrator::Xpbd, 20), (Integrator::ImplicitEuler, 50)] {
        for (engine, (d, e)) in moved(integrator, iterations).iter().zip(&explicit).enumerate() {
            let largest = e.iter().map(|v| v.length()).fold(0.0, f32::max);
            let worst = d.iter().zip(e).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
            eprintln!("{integrator} (engine {engine}): largest move {largest:e} m, worst difference {worst:e} m");
            assert!(largest > 1e-6, "the deformation moves the particles ({largest} m)");
            assert!(worst < 0.03 * largest, "{integrator} (engine {engine}): {worst} m off the explicit {largest} m");
        }
    }
}

/// Implicit Euler's matrix must hold the weighted link stiffness: with dt far beyond every
/// period (ω_min·dt ≫ 1) one step from rest is one Newton step towards the equilibrium of the
/// pinned, randomly deformed block, which removes nearly all of its elastic energy when the
/// matrix is the forces' Jacobian. (Measured: 0.2 % left; 10 % with the links unweighted.)
/// At ν = 0.45 the volume term's Gauss–Newton blocks are in the matrix too (before issue 27
/// it was explicit, and this step diverged).
#[test]
fn a_long_implicit_euler_step_is_a_newton_step_to_equilibrium() {
    for nu in [0.25, 0.45] {
        newton_step(nu);
    }
}

fn newton_step(nu: f32) {
    let mut scene = elastic_scene([0.4, 0.2, 0.2], nu, Integrator::ImplicitEuler, 1.0);
    scene.sim.iterations = 300;
    scene.sim.tolerance = 1e-6;
    scene.bodies[0] = scene.bodies[0].clone().with_pin(Pin::Face(Face::MinX));
    for mut sim in engines(&scene) {
        let engine = sim.engine_choice().engine;
        let lattice = sim.layout().spans()[0].lattice.clone();
        let mut noise = Noise(7);
        let x: Vec<Vec3> = sim
            .positions()
            .unwrap()
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let d = Vec3::new(noise.next(), noise.next(), noise.next()) * 0.005;
                if lattice.coord(i).x == 0 { *x } else { *x + d }
            })
            .collect();
        sim.set_positions(&x).unwrap();
        let before = sim.energy().unwrap().elastic;
        sim.step(1).unwrap();
        let after = sim.energy().unwrap().elastic;
        eprintln!("{engine:?}, ν {nu}: elastic energy {before:e} J -> {after:e} J");
        assert!(after < 0.01 * before, "{engine:?}, ν {nu}: {after} J of {before} J left after the step");
    }
}
