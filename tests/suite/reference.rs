//! The f64 reference on an elastic body (weighted links and masses, the volume term with its
//! Kelvin–Voigt damping): its forces are the gradient of its energy, and the CPU engine, an
//! independent implementation of the same model in f32, follows it.

use glam::{DVec3, Vec3};
use springcut::reference::{Reference, max_distance};
use springcut::{Backend, BodyDesc, Face, Integrator, Material, Pin, Scene, SimParams, Simulation};

/// A ν = 0.45 block of 4×3×3 cells hanging from its top face, given a push sideways.
fn elastic_scene(viscosity: f32, gravity: f32) -> Scene {
    let body = BodyDesc::cuboid([0.2, 0.15, 0.15], 0.05)
        .unwrap()
        .with_material(Material::elastic(2.0e5, 0.45, 1100.0).with_viscosity(viscosity))
        .with_origin(Vec3::new(1.9, 1.9, 1.9))
        .with_pin(Pin::Face(Face::MaxY))
        .with_velocity(Vec3::new(0.3, 0.0, 0.1));
    let mut scene = Scene::new(body);
    scene.collision.enabled = false;
    scene.forces.gravity = Vec3::new(0.0, -gravity, 0.0);
    scene.forces.drag = 0.0;
    scene
}

#[test]
fn the_references_elastic_forces_are_the_gradient_of_its_energy() {
    let scene = elastic_scene(0.0, 0.0);
    let reference = Reference::new(&scene).unwrap();
    let l = scene.body().lattice().unwrap();
    // A deformed state: every free particle moved by a few percent of the spacing.
    let x: Vec<DVec3> = (0..l.len())
        .map(|i| {
            let rest = scene.body().rest_position(&l, i).as_dvec3();
            let t = i as f64;
            if scene.body().is_pinned(&l, i) {
                rest
            } else {
                rest + 0.002 * DVec3::new((1.3 * t).sin(), (2.1 * t).cos(), (0.7 * t + 1.0).sin())
            }
        })
        .collect();
    let v = vec![DVec3::ZERO; l.len()];
    let a = reference.accelerations(&x, &v);
    let h = 1e-7;
    for i in (0..l.len()).filter(|&i| !scene.body().is_pinned(&l, i)) {
        let m = scene.body().particle_mass_at(&l, i) as f64;
        for axis in 0..3 {
            let mut plus = x.clone();
            let mut minus = x.clone();
            plus[i][axis] += h;
            minus[i][axis] -= h;
            let force = -(reference.energy(&plus, &v) - reference.energy(&minus, &v)) / (2.0 * h);
            let got = a[i][axis] * m;
            assert!(
                (got - force).abs() <= 1e-5 * force.abs().max(1.0),
                "particle {i} axis {axis}: {got} vs −∂E/∂x = {force}"
            );
        }
    }
}

#[test]
fn the_cpu_engine_follows_the_elastic_reference() {
    let scene = elastic_scene(20.0, 9.81);
    let times: Vec<f64> = (1..=4).map(|i| 0.02 * i as f64).collect();
    let reference = Reference::new(&scene).unwrap();
    let converged = reference.converged(1e-4, &times, 0.2, 6).unwrap();
    let check = reference.run(converged.dt / 2.0, &times).unwrap();
    assert!(max_distance(&converged, &check) < 1e-6 * 0.2, "halving dt again moves it");
    let mut s = scene.clone();
    s.sim = SimParams {
        dt: 5e-5,
        substeps: 1,
        integrator: Integrator::VelocityVerlet,
        sleep_speed: 0.0,
        ..SimParams::default()
    };
    let mut sim = Simulation::new(&s, Backend::Cpu).unwrap();
    let (mut worst, mut moved): (f64, f64) = (0.0, 0.0);
    for x_ref in &converged.positions {
        sim.step(400).unwrap();
        for (i, (a, b)) in sim.positions().unwrap().iter().zip(x_ref).enumerate() {
            worst = worst.max(a.as_dvec3().distance(*b));
            moved = moved.max(b.distance(converged.positions[0][i]));
        }
    }
    eprintln!("engine vs reference: {worst:.3e} m, the block moved {moved:.3e} m");
    assert!(moved > 1e-3, "the block barely moved ({moved} m): the check would be empty");
    assert!(worst < 5e-5 * 0.2, "engine vs reference: {worst} m (the block moved {moved} m)");
}
