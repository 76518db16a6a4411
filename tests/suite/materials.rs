//! The presets span rigid to very soft: a 10³ cube resting on the floor under its own weight
//! keeps its height (rigid), barely sags (soft) or slumps (very soft).

use glam::Vec3;
use springcut::{Backend, BodyDesc, Integrator, Material, Scene, Simulation};

/// Height of the settled cube, as a fraction of its 0.9 m rest height.
fn settled_height(material: Material) -> f32 {
    let body = BodyDesc::cuboid([0.9; 3], 0.1).unwrap().with_material(material).with_origin(Vec3::new(1.55, 0.0, 1.55));
    let mut scene = Scene::new(body);
    scene.forces.drag = 0.5; // settle sooner; drag does not change the static sag
    scene.sim.integrator = Integrator::SymplecticEuler;
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    sim.step(6000).unwrap(); // 3 s
    let p = sim.positions().unwrap();
    let top = p.iter().map(|q| q.y).fold(f32::MIN, f32::max);
    let bottom = p.iter().map(|q| q.y).fold(f32::MAX, f32::min);
    (top - bottom) / 0.9
}

#[test]
fn presets_span_rigid_to_very_soft() {
    let rigid = settled_height(Material::rigid());
    let soft = settled_height(Material::soft());
    let very_soft = settled_height(Material::very_soft());
    assert!(rigid > 0.997, "rigid sags to {rigid}");
    assert!(soft < rigid && soft > 0.985, "soft: {soft}");
    assert!(very_soft < 0.9, "very soft keeps {very_soft} of its height");
}
