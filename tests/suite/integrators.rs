//! The four explicit integrators: GPU = CPU for each, convergence orders measured on the
//! analytic two-particle oscillator, velocity Verlet's energy drift, and the stability limits
//! each method's docs state.

use crate::common;

use common::engines;

use glam::Vec3;
use springcut::{
    Backend, BodyDesc, Forces, Integrator, Material, Room, Scene, SimParams, Simulation, Stability, Stiffness,
};

fn max_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter().zip(b).map(|(p, q)| p.distance(*q)).fold(0.0, f32::max)
}

#[test]
fn gpu_and_cpu_agree_for_every_integrator_through_the_bounce() {
    let ctx = require_gpu!();
    for integrator in Integrator::ALL {
        let mut scene = common::scene("cube-drop.toml");
        scene.sim.integrator = integrator;
        // Explicit Euler's limit on this material is c/k = 5e-4 s, the scene's dt: halve it.
        if integrator == Integrator::ExplicitEuler {
            scene.sim.dt = 2.5e-4;
        }
        let implicit = integrator == Integrator::ImplicitEuler;
        scene.sim.iterations = if implicit { 10 } else { 2 };
        // 1 s: the fall, the bounce and the settling; 0.4 s (through the landing) for XPBD and
        // implicit Euler, whose sweeps and CG iterations are many dispatches each.
        let heavy = implicit || integrator == Integrator::Xpbd;
        let steps = if heavy { 800 } else { (1.0 / scene.sim.dt) as u64 };
        let mut gpu = Simulation::builder().context(ctx.clone()).build(&scene).unwrap();
        let mut cpu = Simulation::new(&scene, Backend::Cpu).unwrap();
        gpu.step(steps).unwrap();
        cpu.step(steps).unwrap();
        let d = max_distance(&gpu.positions().unwrap(), &cpu.positions().unwrap());
        assert!(d < 1e-4, "{integrator}: max distance {d} m after {steps} steps");
        let dv = max_distance(&gpu.velocities().unwrap(), &cpu.velocities().unwrap());
        assert!(dv < 1e-3, "{integrator}: max velocity difference {dv} m/s");
        assert!(cpu.centroid().unwrap().y < 0.8, "{integrator}: the cube did not fall ({})", cpu.centroid().unwrap());
    }
}

/// Two 1 kg particles, one 100 N/m spring, no damping or gravity, stretched by `amplitude`
/// metres, near the origin (small f32 rounding). The separation is then
/// L₀ + amplitude·cos(ωt) with ω = √(2k/m).
fn oscillator(integrator: Integrator, dt: f32, damping: f32) -> Simulation {
    let stiffness = Stiffness { structural: 100.0, shear: 0.0, bend: 0.0 };
    let body = BodyDesc::cuboid([0.1, 0.0, 0.0], 0.1)
        .unwrap()
        .with_origin(Vec3::new(-0.05, 0.0, 0.0))
        .with_material(Material::custom(stiffness, damping));
    let scene = Scene {
        room: Room { min: Vec3::splat(-10.0), max: Vec3::splat(10.0), ..Room::default() },
        forces: Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 },
        sim: SimParams { dt, substeps: 1, integrator, iterations: 20, tolerance: 1e-7, ..SimParams::default() },
        ..Scene::new(body)
    };
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let mut p = sim.positions().unwrap();
    p[0].x -= 0.01;
    p[1].x += 0.01;
    sim.set_positions(&p).unwrap();
    sim
}

const OMEGA: f64 = 14.142135623730951; // √(2·100/1)

/// RMS error of the separation at t = 0.05, 0.10, …, 1.0 s against the analytic solution.
fn oscillator_error(integrator: Integrator, dt: f64) -> f64 {
    let mut sim = oscillator(integrator, dt as f32, 0.0);
    let per_sample = (0.05 / dt).round() as u64;
    let mut sum = 0.0;
    for n in 1..=20 {
        sim.step(per_sample).unwrap();
        let p = sim.positions().unwrap();
        let s = (p[1] - p[0]).length() as f64 - 0.1;
        let exact = 0.02 * (OMEGA * 0.05 * n as f64).cos();
        sum += (s - exact).powi(2);
    }
    (sum / 20.0).sqrt()
}

/// The log–log slope of the error over dt = 1/200 … 1/1600 s must match each method's order.
#[test]
fn convergence_orders_match_the_documented_ones() {
    let dts = [1.0 / 200.0, 1.0 / 400.0, 1.0 / 800.0, 1.0 / 1600.0];
    for integrator in Integrator::ALL {
        let errors: Vec<f64> = dts.iter().map(|&dt| oscillator_error(integrator, dt)).collect();
        // Least-squares slope of ln(error) on ln(dt).
        let (xs, ys): (Vec<f64>, Vec<f64>) = dts.iter().zip(&errors).map(|(d, e)| (d.ln(), e.ln())).unzip();
        let (mx, my) = (xs.iter().sum::<f64>() / 4.0, ys.iter().sum::<f64>() / 4.0);
        let slope = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>()
            / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
        let expected = integrator.order() as f64;
        assert!(
            (slope - expected).abs() < 0.25,
            "{integrator}: slope {slope:.2}, expected {expected}; errors {errors:?}"
        );
    }
}

/// A 5³ rigid cube, undamped, in free space, squeezed by 5 % and let go.
/// `dt_fraction` is of velocity Verlet's critical dt (explicit Euler has none undamped).
fn squeezed_cube(integrator: Integrator, dt_fraction: f32) -> (Simulation, f32) {
    let material = Material::rigid().with_viscosity(0.0);
    let body = BodyDesc::cuboid([0.4; 3], 0.1).unwrap().with_origin(Vec3::splat(-0.2)).with_material(material);
    let critical = Stability::of(&body, Integrator::VelocityVerlet).critical_dt;
    let dt = dt_fraction * critical;
    let scene = Scene {
        room: Room { min: Vec3::splat(-10.0), max: Vec3::splat(10.0), ..Room::default() },
        forces: Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 },
        sim: SimParams { dt, substeps: 1, integrator, iterations: 1, ..SimParams::default() },
        ..Scene::new(body)
    };
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let p: Vec<Vec3> = sim.positions().unwrap().iter().map(|p| *p * Vec3::new(0.95, 1.0, 1.0)).collect();
    sim.set_positions(&p).unwrap();
    (sim, dt)
}

#[test]
fn velocity_verlet_keeps_undamped_energy_within_one_percent_over_ten_thousand_steps() {
    let (mut sim, dt) = squeezed_cube(Integrator::VelocityVerlet, 0.1);
    let e0 = sim.energy().unwrap().total();
    assert!(e0 > 0.0);
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        sim.step(100).unwrap();
        worst = worst.max((sim.energy().unwrap().total() - e0).abs() / e0);
    }
    assert!(worst < 0.01, "energy drift {:.3}% at dt = {dt} s", worst * 100.0);
    // Against the same test for explicit Euler, which gains energy at any dt.
    let (mut euler, _) = squeezed_cube(Integrator::ExplicitEuler, 0.1);
    let blew_up = euler.step(10_000).is_err();
    assert!(blew_up || euler.energy().unwrap().total() > 1.01 * e0, "explicit Euler did not gain energy");
}

/// Undamped, the two-particle spring's exact limit is 2/ω for symplectic Euler and velocity
/// Verlet: just below it the energy stays bounded (near the limit it swings far above its
/// start, as the leapfrog's invariant ellipse flattens, but it does not grow), just above it
/// blows up and the watchdog reports a suggested dt under the limit.
#[test]
fn the_stability_limit_is_two_over_omega_for_the_leapfrog_schemes() {
    let limit = 2.0 / OMEGA;
    for integrator in [Integrator::SymplecticEuler, Integrator::VelocityVerlet] {
        let mut below = oscillator(integrator, (0.97 * limit) as f32, 0.0);
        let peak = |sim: &mut Simulation| {
            (0..1000)
                .map(|_| {
                    sim.step(1).unwrap();
                    sim.energy().unwrap().total()
                })
                .fold(0.0, f64::max)
        };
        let (first, second) = (peak(&mut below), peak(&mut below));
        assert!(
            second.is_finite() && second < 1.05 * first,
            "{integrator} at 0.97·2/ω: peak energy {first} then {second}"
        );
        let mut above = oscillator(integrator, (1.03 * limit) as f32, 0.0);
        let err = above.step(2000).unwrap_err();
        match err {
            springcut::Error::Diverged { suggested_dt, .. } => {
                assert!((suggested_dt as f64) < limit, "{integrator}: suggested {suggested_dt} s");
            }
            other => panic!("{integrator}: {other}"),
        }
        let predicted = Stability::of(above.scene().body(), integrator).critical_dt as f64;
        assert!((predicted - limit).abs() < 1e-3 * limit, "{integrator}: predicted {predicted} vs {limit}");
    }
}

/// XPBD and implicit Euler at a hundred times symplectic Euler's critical dt: the hanging,
/// swinging study cube
/// with the rigid material (so that this dt, 0.15 s, is a fall of about two lattice cells per
/// step) stays finite, in the room, its energy bounded (the first, far from converged, step
/// stretches it: 6.5 kJ from 3.8 kJ), and comes to rest. Its rest shape is not the physical
/// one at this dt (8 sweeps do not converge a 6-layer rigid cube: it hangs soft). Contacts
/// are another matter: the walls act after the solve, so a body that falls through several
/// cells in one step lands squashed; solving them inside the sweeps belongs with collisions.
#[test]
fn xpbd_and_implicit_euler_are_stable_far_beyond_the_explicit_limit() {
    for (integrator, iterations) in [(Integrator::Xpbd, 8), (Integrator::ImplicitEuler, 40)] {
        let mut scene = common::scene("study-cube.toml");
        // The old `rigid` springs in the lattice form (1 kg particles), for which the figures
        // above were measured: this test is about the solvers, not the material.
        let springs = springcut::Stiffness { structural: 1e5, shear: 1e5, bend: 5e4 };
        scene.bodies[0] = scene.bodies[0].clone().with_material(Material::custom(springs, 40.0));
        let critical = Stability::of(scene.body(), Integrator::SymplecticEuler).critical_dt;
        scene.sim = SimParams { dt: 100.0 * critical, substeps: 1, integrator, iterations, ..SimParams::default() };
        let (lo, hi) = (scene.room.min, scene.room.max);
        for mut sim in engines(&scene) {
            let start = sim.energy().unwrap().total();
            let steps = (3.0 / scene.sim.dt).ceil() as u64;
            let mut peak = 0.0f64;
            for _ in 0..steps {
                sim.step(1).unwrap();
                for p in sim.positions().unwrap() {
                    assert!(p.is_finite() && p.cmpge(lo).all() && p.cmple(hi).all(), "{integrator}: particle at {p}");
                }
                let e = sim.energy().unwrap().total();
                assert!(e < 2.0 * start, "{integrator}: energy {e} from {start} at dt = {} s", scene.sim.dt);
                peak = peak.max(sim.velocities().unwrap().iter().map(|v| v.length()).fold(0.0, f32::max) as f64);
            }
            let still = sim.velocities().unwrap().iter().map(|v| v.length()).fold(0.0, f32::max);
            assert!(still < 0.01, "{integrator}: after 3 s it still moves at {still} m/s (peak {peak})");
        }
    }
}

/// Implicit Euler reports its solve: with enough iterations the residual falls under the
/// tolerance; with too few it says how far it got.
#[test]
fn implicit_euler_reports_the_residual_it_reached() {
    let mut scene = common::scene("study-cube.toml");
    for (iterations, converged) in [(200, true), (2, false)] {
        scene.sim = SimParams {
            dt: 0.01,
            substeps: 1,
            integrator: Integrator::ImplicitEuler,
            iterations,
            tolerance: 1e-4,
            ..SimParams::default()
        };
        for mut sim in engines(&scene) {
            sim.step(3).unwrap();
            let report = sim.solver_report().unwrap().unwrap();
            assert!(report.iterations <= iterations, "{report:?}");
            if converged {
                assert!(report.relative_residual <= 1e-4, "{iterations} iterations: {report:?}");
            } else {
                assert!(report.relative_residual > 1e-4 && report.iterations == 2, "{report:?}");
            }
        }
    }
    scene.sim.integrator = Integrator::SymplecticEuler;
    assert!(Simulation::new(&scene, Backend::Cpu).unwrap().solver_report().unwrap().is_none());
}

/// A chain of five 1 kg particles hanging from its pinned top one by 1000 N/m springs: at rest
/// each link is stretched by the weight below it, 10·m·g/k = 0.0981 m in all. From two
/// Gauss–Seidel sweeps per step on, XPBD's rest stretch is within 0.5 % of that whatever the
/// iteration count (the multipliers accumulate, so the compliance sets the stiffness); one
/// sweep per step leaves the 4-link chain about 8 % soft (measured: 0.1060 m), because one
/// sweep does not carry the weight all the way up.
#[test]
fn xpbd_stiffness_does_not_depend_on_the_iteration_count() {
    let expected = 10.0 * 9.81 / 1000.0;
    let mut stretches = Vec::new();
    for iterations in [1, 2, 4, 16] {
        let stiffness = Stiffness { structural: 1000.0, shear: 0.0, bend: 0.0 };
        let body = BodyDesc::cuboid([0.0, 0.4, 0.0], 0.1)
            .unwrap()
            .with_origin(Vec3::new(1.0, 1.0, 1.0))
            .with_material(Material::custom(stiffness, 20.0))
            .with_pin(springcut::Pin::Face(springcut::Face::MaxY));
        let scene = Scene {
            room: Room { min: Vec3::ZERO, max: Vec3::splat(3.0), ..Room::default() },
            forces: Forces { gravity: Vec3::new(0.0, -9.81, 0.0), wind: Vec3::ZERO, drag: 0.5 },
            sim: SimParams {
                dt: 1.0 / 240.0,
                substeps: 4,
                integrator: Integrator::Xpbd,
                iterations,
                // Damped to rest, not frozen on the way: a scene that sleeps keeps the speeds
                // (up to the sleep speed) it fell asleep with.
                sleep_speed: 0.0,
                ..SimParams::default()
            },
            ..Scene::new(body)
        };
        // The GPU engine (equal to the CPU one, see above) only at 4 sweeps: each sweep is 24
        // dispatches, which a software adapter pays for one by one.
        let sims = if iterations == 4 { engines(&scene) } else { vec![Simulation::new(&scene, Backend::Cpu).unwrap()] };
        for mut sim in sims {
            sim.step(240 * 5).unwrap(); // 5 s: damped to rest
            let p = sim.positions().unwrap();
            let stretch = (p[4].y - p[0].y) as f64 - 0.4;
            let v = sim.velocities().unwrap().iter().map(|v| v.length()).fold(0.0, f32::max);
            assert!(v < 1e-3, "{iterations} iterations: still moving at {v} m/s");
            let tolerance = if iterations == 1 { 0.1 } else { 0.005 };
            assert!(
                (stretch - expected).abs() < tolerance * expected,
                "{iterations} iterations: stretch {stretch} vs {expected}"
            );
            if iterations > 1 {
                stretches.push(stretch);
            }
        }
    }
    let spread = stretches.iter().fold(0.0f64, |m, s| m.max((s - stretches[0]).abs()));
    assert!(spread < 0.005 * expected, "stretches {stretches:?}");
}

/// A small silicone ball (ν = 0.45, the shipped mesh at half the shipped ball's radius)
/// dropped on the floor: implicit Euler at dt = 1/60 s comes to rest with its centroid where
/// symplectic Euler's does at its own small step, on both engines. Before issue 27 the volume
/// term bound implicit Euler's step (the shipped ball diverged at step 9), and with it implicit,
/// the floor did: the solve drove the lower layers through the floor in one step and the
/// shipped ball ended flattened (centroid at 0.22–0.35 m instead of 0.37 m); the solve now holds a particle resting on a
/// wall on that axis (`wall_filter`). Held by the forces alone, the bottom layer was let go
/// every other step and the ball chattered at 0.15 m/s.
#[test]
fn implicit_euler_rests_a_silicone_ball_on_the_floor_at_a_sixtieth_of_a_second() {
    let mesh =
        springcut::mesh::TriMesh::read(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/sphere.obj")))
            .unwrap()
            .welded();
    let ball = BodyDesc::from_mesh(&mesh, "ball", 0.2, 0.05)
        .unwrap()
        .with_material(Material::silicone())
        .with_origin(Vec3::new(1.8, 0.05, 1.8));
    let mut scene = Scene::new(ball);
    scene.collision.enabled = false;
    scene.sim.sleep_speed = 0.0;
    let height = |sim: &Simulation| {
        let x = sim.positions().unwrap();
        x.iter().map(|p| p.y).sum::<f32>() / x.len() as f32
    };
    // The reference: symplectic Euler at its stable step, 3 s.
    let mut reference = scene.clone();
    reference.sim.integrator = Integrator::SymplecticEuler;
    reference.sim.dt = 0.5 * Stability::of(&reference.bodies[0], Integrator::SymplecticEuler).critical_dt;
    let mut sim = Simulation::new(&reference, Backend::Cpu).unwrap();
    sim.step((3.0 / reference.sim.dt) as u64).unwrap();
    let want = height(&sim);
    let mut big = scene.clone();
    big.sim.integrator = Integrator::ImplicitEuler;
    big.sim.dt = 1.0 / 60.0;
    big.sim.iterations = 40;
    for mut sim in engines(&big) {
        let engine = sim.engine_choice().engine;
        sim.step(180).unwrap();
        let got = height(&sim);
        let speed = sim.velocities().unwrap().iter().map(|v| v.length()).fold(0.0, f32::max);
        eprintln!("{engine:?}: centroid {got} m, symplectic Euler's {want} m, fastest particle {speed} m/s");
        // Measured: within 1 µm of it, every particle under 1e-5 m/s (CPU engine).
        assert!((got - want).abs() < 0.002 * 0.2, "{engine:?}: centroid at {got} m, {want} m at the small step");
        assert!(speed < 1e-3, "{engine:?}: still moving at {speed} m/s");
    }
}
