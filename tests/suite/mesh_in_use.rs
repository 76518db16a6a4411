//! What a user does with a mesh body besides stepping it: dragging it, removing a cut piece,
//! drawing it (strain colours, spring lines) and running the shipped mesh scene from the
//! command line. The engines are checked against each other in `tests/suite/mesh_bodies.rs`.

use crate::common;

use glam::{Vec2, Vec3};
use springcut::interaction::{Camera, Drag};
use springcut::mesh::TriMesh;
use springcut::render::{Image, Renderer, View};
use springcut::{Blade, BodyDesc, CutMode, Forces, Integrator, Material, Scene, SimParams, Simulation, Stiffness};

const P: f32 = 0.05;
const VIEWPORT: Vec2 = Vec2::new(320.0, 240.0);

/// A floating (no gravity) body of the lattice form's springs at the automatic dt.
fn floating(body: BodyDesc) -> Scene {
    let body = body.with_material(Material::custom(Stiffness { structural: 2e4, shear: 2e4, bend: 1e4 }, 10.0));
    let mut scene = Scene::new(body);
    scene.forces = Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 };
    scene.sim = SimParams { integrator: Integrator::SymplecticEuler, sleep_speed: 0.0, ..SimParams::default() };
    scene.sim.auto_accuracy = Some(0.1);
    Scene { sim: scene.resolved_params().unwrap(), ..scene }
}

/// A sphere of radius 4p centred at (1.2, 1.2, 1.2).
fn sphere() -> BodyDesc {
    BodyDesc::from_mesh(&TriMesh::uv_sphere(4.0 * P, 16, 24), "sphere", 1.0, P).unwrap().with_origin(Vec3::splat(1.0))
}

/// A torus lying flat (its hole along y), centred at (1.28, 1.08, 1.28).
fn torus() -> BodyDesc {
    BodyDesc::from_mesh(&TriMesh::torus(4.0 * P, 1.6 * P, 32, 12), "torus", 1.0, P)
        .unwrap()
        .with_origin(Vec3::splat(1.0))
}

fn centre_of(sim: &Simulation) -> Vec3 {
    sim.centroid().unwrap()
}

/// Grabbing the sphere's front particle and moving the cursor right pulls the whole ball right
/// (not up or down), on both engines, and the grabbed particle lags behind the cursor.
#[test]
fn dragging_a_mesh_body_pulls_it_the_way_the_cursor_moves() {
    let scene = floating(sphere());
    for mut sim in common::engines(&scene) {
        let engine = sim.engine_choice().engine;
        let c = centre_of(&sim);
        let camera = Camera { yaw: 0.0, pitch: 0.0, ..Camera::looking_at(c, 2.0) };
        // Down a row of particles (at 1 + (k + ½)p), not between rows where the ray misses them.
        let grab = camera.project(Vec3::new(1.225, 1.225, 1.2), VIEWPORT).unwrap();
        let drag = Drag::begin(&sim, &camera, grab, VIEWPORT, 200.0).unwrap().expect("the centre ray hits the ball");
        let target = drag.update(&mut sim, &camera, grab + Vec2::new(60.0, 0.0), VIEWPORT).unwrap();
        sim.step((0.5 / scene.sim.dt) as u64).unwrap();
        let moved = centre_of(&sim) - c;
        eprintln!("{engine:?}: target {target}, centroid moved {moved}");
        assert!(moved.x > 0.01, "{engine:?}: the ball moved {moved}");
        assert!(moved.x > 5.0 * moved.y.abs(), "{engine:?}: it moved up or down, not right: {moved}");
        let p = sim.positions().unwrap()[drag.particle as usize];
        assert!(p.x < target.x, "{engine:?}: the grabbed particle {p} overtook the cursor {target}");
        drag.end(&mut sim).unwrap();
    }
}

/// Cut a floating sphere in two, remove the top piece: the bottom one is all that is left and
/// keeps its particles; both engines then step the same (the removed particles link to nothing).
#[test]
fn removing_a_cut_piece_of_a_mesh_body_leaves_the_other() {
    let mut scene = floating(sphere());
    scene.forces.gravity = Vec3::new(0.0, -9.81, 0.0);
    let y = 1.0 + 4.0 * P;
    let blade = Blade::new(Vec3::new(0.9, y, 0.9), Vec3::new(1.6, y, 0.9), Vec3::new(0.9, y, 1.6), 0.7).unwrap();
    let mut sims = common::engines(&scene);
    for sim in &mut sims {
        let engine = sim.engine_choice().engine;
        let rest = sim.positions().unwrap();
        let below = rest.iter().filter(|x| x.y < y).count();
        assert_eq!(sim.cut(&blade, CutMode::Discrete).unwrap().pieces, 2, "{engine:?}");
        let top = sim.pieces().unwrap().into_iter().find(|p| p.centroid.y > y).expect("a piece above the blade");
        let removed = sim.remove_piece(top.label).unwrap();
        assert_eq!(removed, rest.len() - below, "{engine:?}: the top piece's particles");
        let left = sim.pieces().unwrap();
        assert_eq!(left.len(), 1, "{engine:?}");
        assert_eq!(left[0].particles.len(), below, "{engine:?}: the bottom piece is whole");
        assert!(left[0].particles.iter().all(|&i| rest[i as usize].y < y), "{engine:?}");
        assert!(!sim.is_active(top.particles[0]).unwrap(), "{engine:?}");
        sim.step(200).unwrap();
        // The removed piece stays where it was (nothing moves it), the other falls.
        assert_eq!(sim.positions().unwrap()[top.particles[0] as usize], rest[top.particles[0] as usize]);
        assert!(sim.pieces().unwrap()[0].centroid.y < left[0].centroid.y - 1e-3, "{engine:?}: it falls");
    }
    if let [gpu, cpu] = &sims[..] {
        let (a, b) = (gpu.positions().unwrap(), cpu.positions().unwrap());
        let d = a.iter().zip(&b).map(|(p, q)| p.distance(*q)).fold(0.0, f32::max);
        assert!(d < 1e-4, "the engines differ by {d} m after the removal");
    }
}

fn gpu_sim(scene: &Scene) -> Option<Simulation> {
    let ctx = common::gpu()?;
    Some(Simulation::builder().context(ctx).build(scene).unwrap())
}

/// The background: the most common colour.
fn background(img: &Image) -> [u8; 4] {
    let mut counts = std::collections::HashMap::<[u8; 4], usize>::new();
    for y in 0..img.height {
        for x in 0..img.width {
            *counts.entry(img.pixel(x, y)).or_default() += 1;
        }
    }
    counts.into_iter().max_by_key(|&(_, n)| n).unwrap().0
}

fn mean_body_colour(img: &Image) -> [f32; 3] {
    let bg = background(img);
    let body: Vec<[u8; 4]> = img.rgba.chunks(4).map(|p| [p[0], p[1], p[2], p[3]]).filter(|p| *p != bg).collect();
    let mut sum = [0.0f32; 3];
    for p in &body {
        for c in 0..3 {
            sum[c] += p[c] as f32;
        }
    }
    sum.map(|s| s / body.len() as f32)
}

/// A sphere's strain colours are blue at rest and red stretched by 15 %: the render pass finds
/// every particle's links through the segment table.
#[test]
fn a_mesh_body_shows_its_strain_colours() {
    let Some(mut sim) = gpu_sim(&floating(sphere())) else { return };
    let mut renderer = Renderer::for_simulation(&sim, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    let camera = Camera::looking_at(centre_of(&sim), 1.5);
    let view = View { strain: true, room: false, ..View::particles(camera, [VIEWPORT.x as u32, VIEWPORT.y as u32]) };
    let rest = mean_body_colour(&renderer.render_image(&sim, &view).unwrap());
    assert!(rest[2] > rest[0] && rest[2] > rest[1], "unstrained should be blue: {rest:?}");
    let c = centre_of(&sim);
    let stretched: Vec<Vec3> = sim.positions().unwrap().iter().map(|p| c + (*p - c) * 1.15).collect();
    sim.set_positions(&stretched).unwrap();
    let hot = mean_body_colour(&renderer.render_image(&sim, &view).unwrap());
    assert!(hot[0] > hot[1] && hot[0] > hot[2], "15 % strain should be red: {hot:?}");
}

/// Seen from above, a torus's spring lines fill the ring but none crosses the hole: the pixel
/// over the hole's centre stays background with springs drawn, while the ring's pixels change.
#[test]
fn a_torus_draws_its_springs_along_the_ring_and_none_across_the_hole() {
    let Some(sim) = gpu_sim(&floating(torus())) else { return };
    let mut renderer = Renderer::for_simulation(&sim, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    let c = centre_of(&sim);
    // Straight down the hole's axis (pitch just short of vertical).
    let camera = Camera { yaw: 0.0, pitch: 1.5, ..Camera::looking_at(c, 1.5) };
    let plain = View { room: false, ..View::particles(camera, [VIEWPORT.x as u32, VIEWPORT.y as u32]) };
    let lines = View { springs: true, ..plain.clone() };
    let (a, b) = (renderer.render_image(&sim, &plain).unwrap(), renderer.render_image(&sim, &lines).unwrap());
    let changed = a.rgba.chunks(4).zip(b.rgba.chunks(4)).filter(|(p, q)| p != q).count();
    assert!(changed > 200, "springs changed only {changed} pixels");
    let hole = camera.project(c, VIEWPORT).unwrap();
    // The hole is 2 × (4 − 1.6)p = 0.24 m across; the pixels within 0.05 m of its centre.
    let ring_edge = camera.project(c + Vec3::new(0.05, 0.0, 0.0), VIEWPORT).unwrap();
    let r = (ring_edge - hole).length();
    assert!(r > 3.0, "the hole is {r} px in radius: too small to test");
    let bg = background(&b);
    for dy in -(r as i32)..=(r as i32) {
        for dx in -(r as i32)..=(r as i32) {
            if ((dx * dx + dy * dy) as f32) < r * r {
                let (x, y) = ((hole.x as i32 + dx) as u32, (hole.y as i32 + dy) as u32);
                assert_eq!(b.pixel(x, y), bg, "a spring line crosses the hole at pixel ({x}, {y})");
            }
        }
    }
}
