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

/// XPBD with the cells' volume constraint (`xpbd_volume` after the link colours in each sweep)
/// on a nearly incompressible material (ν = 0.45): a pinned cuboid (cells found by coordinates)
/// and a falling mesh ball (cells found by links) in one scene, 60 steps of 1/240 s with 4
/// sweeps, the GPU against the CPU twin within the tolerance of the other XPBD comparisons.
#[test]
fn xpbd_with_the_volume_constraint_agrees_on_a_cuboid_and_a_mesh_body() {
    use glam::Vec3;
    use springcut::{BodyDesc, Face, Material, Pin, mesh::TriMesh};
    let material = Material::elastic(1.0e5, 0.45, 1000.0).with_viscosity(5.0);
    let block = BodyDesc::cuboid([0.3, 0.15, 0.15], 0.05)
        .unwrap()
        .with_origin(Vec3::new(0.5, 1.5, 0.5))
        .with_material(material)
        .with_pin(Pin::Face(Face::MinX));
    let ball = BodyDesc::from_mesh(&TriMesh::uv_sphere(0.2, 16, 24), "ball", 1.0, 0.05)
        .unwrap()
        .with_origin(Vec3::new(1.5, 0.3, 1.5))
        .with_material(material)
        .with_velocity(Vec3::new(0.0, -1.0, 0.0));
    let mut scene = Scene::new(block);
    scene.bodies.push(ball);
    scene.collision.enabled = false;
    scene.sim = springcut::SimParams {
        dt: 1.0 / 240.0,
        substeps: 1,
        integrator: Integrator::Xpbd,
        iterations: 4,
        sleep_speed: 0.0,
        ..springcut::SimParams::default()
    };
    let d = compare(&scene, 60, false);
    assert!(d < 1e-4, "max distance {d} m");
}
