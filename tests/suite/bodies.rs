//! Several bodies in one simulation: each its own lattice, material and origin, stepped in the
//! same passes and dispatches, and each moving exactly as it would alone.

use crate::common;

use glam::Vec3;
use springcut::{Backend, BodyDesc, Integrator, Material, Scene, Simulation};

fn max_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter().zip(b).map(|(p, q)| p.distance(*q)).fold(0.0, f32::max)
}

/// A stiff block and a soft, finer slab, apart from each other and from the walls, with a
/// fixed dt both are stable at, so that each can also be simulated alone at the same step.
fn pair(integrator: Integrator) -> Scene {
    let mut scene = common::scene("two-bodies.toml");
    scene.sim.integrator = integrator;
    scene.sim.auto_accuracy = None;
    scene.sim.substeps = 1;
    // Explicit schemes at half the tighter bound of the two bodies; XPBD and implicit Euler at
    // the large steps they are for (at 1e-4 s a float32 position-based step cannot resolve a
    // fall: its velocity is a difference of positions, quantised to an ulp per step).
    let bound = scene.stability(integrator).critical_dt;
    scene.sim.dt = if bound.is_finite() { 0.5 * bound } else { 1.0 / 600.0 };
    scene.sim.sleep_speed = 0.0;
    scene.bodies[1].velocity = Vec3::new(-0.3, 0.0, 0.2);
    scene
}

/// Steps of about 0.1 s.
fn steps(scene: &Scene) -> u64 {
    (0.1 / scene.sim.dt).round() as u64
}

fn alone(scene: &Scene, body: usize) -> Scene {
    Scene { bodies: vec![scene.bodies[body].clone()], ..scene.clone() }
}

#[test]
fn shipped_scene_lays_out_two_bodies() {
    let scene = common::scene("two-bodies.toml");
    let layout = scene.layout().unwrap();
    let sizes: Vec<usize> = layout.spans().iter().map(|s| s.lattice.len()).collect();
    assert_eq!(sizes, [9 * 9 * 9, 17 * 5 * 13]);
    assert_eq!(layout.spans()[1].base, 729);
    let sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    assert_eq!(sim.particle_count(), 729 + 1105);
    assert_eq!(sim.piece_count(), 2, "each intact body is one piece");
    assert_eq!(sim.body_of(728).unwrap(), 0);
    assert_eq!(sim.body_of(729).unwrap(), 1);
    // dt = "auto" follows the more demanding body: the pair gets the shorter of their steps.
    let own = |b| {
        let one = alone(&scene, b);
        one.resolved_params().unwrap().dt
    };
    assert_eq!(scene.sim.dt, own(0).min(own(1)));
    assert_ne!(own(0), own(1), "the bodies ask for different steps");
    let pieces = sim.pieces().unwrap();
    assert_eq!(pieces.iter().map(|p| p.label).collect::<Vec<_>>(), [0, 729]);
}

/// On the CPU engine each body of the pair moves exactly as it does alone: nothing links two
/// bodies, and each particle's arithmetic is its own body's.
#[test]
fn each_body_moves_as_it_would_alone() {
    for integrator in [Integrator::SymplecticEuler, Integrator::Xpbd, Integrator::ImplicitEuler] {
        let mut scene = pair(integrator);
        // Implicit Euler solves all bodies in one conjugate-gradient system whose step sizes
        // are global, so the bodies agree with their solo runs to the solver's tolerance; the
        // other schemes are exact.
        let tolerance = if integrator == Integrator::ImplicitEuler {
            scene.sim.iterations = 200;
            scene.sim.tolerance = 1e-6;
            1e-4
        } else {
            1e-6
        };
        let mut both = Simulation::new(&scene, Backend::Cpu).unwrap();
        both.step(steps(&scene)).unwrap();
        let x = both.positions().unwrap();
        for body in 0..2 {
            let mut one = Simulation::new(&alone(&scene, body), Backend::Cpu).unwrap();
            one.step(steps(&scene)).unwrap();
            let range = both.layout().spans()[body].range();
            let d = max_distance(&x[range], &one.positions().unwrap());
            assert!(d < tolerance, "{integrator}: body {body} is {d} m from where it goes alone");
        }
        // And the slab flew: its centroid follows the ballistic path (drag of 0.1/s moves it
        // by well under a millimetre in this time).
        let slab = &x[both.layout().spans()[1].range()];
        let centroid = slab.iter().copied().sum::<Vec3>() / slab.len() as f32;
        let start = alone(&scene, 1);
        let c0 = Simulation::new(&start, Backend::Cpu).unwrap().centroid().unwrap();
        let t = steps(&scene) as f32 * scene.sim.dt;
        // Stepped gravity adds g·dt·t/2 to the continuous fall (under a millimetre here).
        let expected = c0 + scene.bodies[1].velocity * t + 0.5 * scene.forces.gravity * t * (t + scene.sim.dt);
        assert!(centroid.distance(expected) < 2e-3, "{integrator}: slab centroid {centroid}, ballistic {expected}");
    }
}

/// The GPU engine steps both bodies in the same dispatches and agrees with its CPU twin, for an
/// explicit scheme (slot offsets per body), XPBD (colours in each body's own coordinates) and
/// implicit Euler.
#[test]
fn gpu_agrees_with_cpu_on_two_bodies() {
    let ctx = require_gpu!();
    for integrator in [Integrator::SymplecticEuler, Integrator::SeedVerlet, Integrator::Xpbd, Integrator::ImplicitEuler]
    {
        let scene = pair(integrator);
        let mut gpu = Simulation::builder().context(ctx.clone()).build(&scene).unwrap();
        let mut cpu = Simulation::new(&scene, Backend::Cpu).unwrap();
        gpu.step(steps(&scene) / 3).unwrap();
        cpu.step(steps(&scene) / 3).unwrap();
        let d = max_distance(&gpu.positions().unwrap(), &cpu.positions().unwrap());
        assert!(d < 1e-4, "{integrator}: GPU and CPU {d} m apart");
        let e = (gpu.energy().unwrap().total() - cpu.energy().unwrap().total()).abs();
        assert!(e < 1e-3 * cpu.energy().unwrap().total().abs(), "{integrator}: energies differ by {e} J");
    }
}

/// Energy adds up over bodies of different particle masses: the pair's energy at rest is the
/// sum of each body's alone.
#[test]
fn energy_is_the_sum_of_the_bodies() {
    let scene = pair(Integrator::SymplecticEuler);
    let both = Simulation::new(&scene, Backend::Cpu).unwrap().energy().unwrap();
    let sum: f64 =
        (0..2).map(|b| Simulation::new(&alone(&scene, b), Backend::Cpu).unwrap().energy().unwrap().total()).sum();
    assert!((both.total() - sum).abs() < 1e-9 * sum.abs().max(1.0), "{} vs {sum}", both.total());
    assert!(both.kinetic > 0.0, "the slab was launched");
}

/// A blade through both bodies cuts each into two, on both engines, and the labels name each
/// piece by its smallest particle.
#[test]
fn one_blade_cuts_both_bodies() {
    let mut scene = pair(Integrator::SymplecticEuler);
    // Lift the block so a horizontal blade at y = 0.93 m crosses both bodies.
    scene.bodies[0].origin.y = 0.6;
    // Between the lattice planes of both bodies (the block's at 0.9 and 1.0 m, the slab's at
    // 0.875 and 0.95 m), so each body splits in two along a plane of links.
    let blade =
        springcut::Blade::new(Vec3::new(0.5, 0.93, 1.0), Vec3::new(3.6, 0.93, 1.0), Vec3::new(0.5, 0.93, 2.5), 2.0)
            .unwrap();
    for mut sim in common::engines(&scene) {
        let report = sim.cut(&blade, springcut::CutMode::Discrete).unwrap();
        assert_eq!(report.pieces, 4, "{:?}", sim.engine_choice().engine);
        let layout = sim.layout().clone();
        for piece in sim.pieces().unwrap() {
            let body = layout.body_of(piece.particles[0] as usize);
            assert!(piece.particles.iter().all(|&i| layout.body_of(i as usize) == body), "a piece stays in its body");
            assert_eq!(piece.label, piece.particles[0]);
        }
    }
}

#[test]
fn bodies_that_overlap_are_refused() {
    let mut scene = pair(Integrator::SymplecticEuler);
    scene.bodies[1].origin = scene.bodies[0].origin + Vec3::splat(0.4);
    let e = scene.validate().unwrap_err().to_string();
    assert!(e.contains("body[1].origin") && e.contains("body[0]"), "{e}");

    let cube = BodyDesc::cuboid([0.1; 3], 0.1).unwrap().with_material(Material::rigid());
    let mut many = Scene::new(cube.clone());
    many.room.max = Vec3::new(40.0, 4.0, 4.0);
    many.bodies =
        (0..17).map(|n| cube.clone().with_origin(Vec3::new(0.5 + 2.0 * n as f32 * 0.1 * 1.5, 1.0, 1.0))).collect();
    let e = many.validate().unwrap_err().to_string();
    assert!(e.contains("17 bodies") && e.contains("16"), "{e}");
    many.bodies.truncate(16);
    many.validate().unwrap();
}
