//! The GPU engine against its CPU twin, particle by particle.

use crate::common;

use springcut::{Backend, Integrator, Scene, Simulation};

fn max_distance(a: &[glam::Vec3], b: &[glam::Vec3]) -> f32 {
    a.iter().zip(b).map(|(p, q)| p.distance(*q)).fold(0.0, f32::max)
}

fn compare(scene: &Scene, steps: u64, checked: bool) -> f32 {
    let Some(ctx) = common::gpu() else { return 0.0 };
    let mut gpu = Simulation::builder().context(ctx).checked_shaders(checked).build(scene).unwrap();
    let mut cpu = Simulation::new(scene, Backend::Cpu).unwrap();
    gpu.step(steps).unwrap();
    cpu.step(steps).unwrap();
    let d = max_distance(&gpu.positions().unwrap(), &cpu.positions().unwrap());
    eprintln!(
        "{} on {}: max distance after {steps} steps {d:e} m, centroid {}",
        scene.sim.integrator,
        gpu.adapter_info().unwrap().name,
        cpu.centroid().unwrap()
    );
    d
}

fn cube_drop(integrator: Integrator) -> Scene {
    let mut scene = common::scene("cube-drop.toml");
    scene.sim.integrator = integrator;
    scene
}

#[test]
fn cube_drop_agrees_after_2000_steps_seed_verlet() {
    let scene = cube_drop(Integrator::SeedVerlet);
    // The cube reaches the floor at about 0.32 s: 2000 steps (1 s) include the bounce.
    let d = compare(&scene, 2000, false);
    assert!(d < 1e-4, "max distance {d} m");
}

#[test]
fn cube_drop_agrees_after_2000_steps_symplectic_euler() {
    let d = compare(&cube_drop(Integrator::SymplecticEuler), 2000, false);
    assert!(d < 1e-4, "max distance {d} m");
}

#[test]
fn checked_shaders_give_the_same_answer() {
    let scene = cube_drop(Integrator::SeedVerlet);
    let d = compare(&scene, 300, true);
    assert!(d < 1e-5, "max distance {d} m");
}
