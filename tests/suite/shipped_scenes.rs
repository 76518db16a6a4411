//! The shipped scenes in both material forms: `silicone-beam` is physical and sags visibly,
//! `cube-drop` keeps its spring constants (the reference scene), `cut-demo` and `two-bodies`
//! use the physical presets and weigh their density.

use crate::common;

use springcut::{Backend, Mass, Material, Simulation, Stiffness};

#[test]
fn the_silicone_beam_is_physical_and_sags_visibly() {
    let scene = common::scene("silicone-beam.toml");
    let beam = &scene.bodies[0];
    let e = beam.material.as_elastic().expect("silicone-beam gives E, ν, ρ, η");
    assert_eq!(beam.material, Material::silicone(), "the scene spells out the silicone preset");
    assert!(e.poisson_ratio > 0.25, "ν {} uses the volume term", e.poisson_ratio);
    assert_eq!(beam.mass, Mass::FromDensity);
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let tip = |sim: &Simulation| {
        let x = sim.positions().unwrap();
        let l = beam.lattice().unwrap();
        // The free end face's particles (x = the last layer), their mean height.
        let end: Vec<f32> = (0..l.len()).filter(|&i| l.coord(i).x == l.dims[0] as i32 - 1).map(|i| x[i].y).collect();
        end.iter().sum::<f32>() / end.len() as f32
    };
    let start = tip(&sim);
    let dt = sim.sim_params().dt as f64;
    // A quarter of the beam's first period (ω₁ = 3.516·√(EI/(ρAL⁴)) ≈ 10 rad/s) is 0.15 s.
    sim.step((0.4 / dt).ceil() as u64).unwrap();
    let drop = start - tip(&sim);
    println!("dt {dt:.3e} s; tip dropped {drop} m in 0.4 s");
    // Euler–Bernoulli's static tip deflection is 0.15 m; by 0.4 s the tip has come most of the way.
    assert!(drop > 0.06 && drop < 0.4, "the tip dropped {drop} m");
}

#[test]
fn cube_drop_keeps_its_spring_constants() {
    let scene = common::scene("cube-drop.toml");
    let body = &scene.bodies[0];
    let expected = Material::custom(Stiffness { structural: 2e4, shear: 2e4, bend: 1e4 }, 10.0);
    assert_eq!(body.material, expected);
    assert_eq!(body.mass, Mass::PerParticle(1.0));
}

#[test]
fn the_demos_use_the_physical_presets_and_weigh_their_density() {
    let demo = common::scene("cut-demo.toml");
    assert_eq!(demo.bodies[0].material, Material::rigid());
    assert_eq!(demo.bodies[0].mass, Mass::FromDensity);
    let two = common::scene("two-bodies.toml");
    assert_eq!(two.bodies.iter().map(|b| b.material).collect::<Vec<_>>(), [Material::rigid(), Material::soft()]);
    for (body, volume) in two.bodies.iter().zip([0.8f64 * 0.8 * 0.8, 1.2 * 0.3 * 0.9]) {
        let l = body.lattice().unwrap();
        let mass: f64 = (0..l.len()).map(|i| body.particle_mass_at(&l, i) as f64).sum();
        assert!((mass - 1000.0 * volume).abs() < 1e-3 * mass, "{}: {mass} kg", body.name);
    }
}

/// `mesh-cut` is a mesh body (issue 15): the closed sphere of `meshes/sphere.obj`, voxelized to
/// within a few per cent of its volume, weighing ρ·N·p³, with the blade's plane through its
/// middle (particles on both sides).
#[test]
fn mesh_cut_is_a_closed_ball_the_blade_splits() {
    let scene = common::scene("mesh-cut.toml");
    let ball = &scene.bodies[0];
    assert!(ball.mesh.is_some());
    let r = ball.mesh_report().unwrap().unwrap();
    assert!(r.is_closed(), "{}", r.summary);
    let sphere = 4.0 / 3.0 * std::f64::consts::PI * 0.4f64.powi(3);
    assert!((r.summary.volume / sphere - 1.0).abs() < 0.02, "mesh volume {}", r.summary.volume);
    assert!(
        (r.voxel_volume / r.summary.volume - 1.0).abs() < 0.05,
        "voxels {} mesh {}",
        r.voxel_volume,
        r.summary.volume
    );
    let l = ball.lattice().unwrap();
    let rho = ball.material.as_elastic().unwrap().density as f64;
    let mass: f64 = (0..l.len()).map(|i| ball.particle_mass_at(&l, i) as f64).sum();
    assert!((mass / (rho * r.voxel_volume) - 1.0).abs() < 1e-5, "{mass} kg");
    let blade = scene.blades[0];
    let z: Vec<f32> = (0..l.len()).map(|i| ball.rest_position(&l, i).z).collect();
    let centre = blade.a().z;
    assert!(z.iter().any(|&z| z < centre) && z.iter().any(|&z| z > centre));
}
