//! Interaction with synthetic clicks: picking (GPU = CPU), selection, dragging and the
//! three-click blade editor, without a window.

use crate::common;

use common::engines;

use glam::{Vec2, Vec3};
use springcut::interaction::{BladeEditor, BladePoint, Camera, Drag, Ray, click_point, click_select};
use springcut::{Backend, BodyDesc, Forces, Scene, Simulation};

const VIEWPORT: Vec2 = Vec2::new(800.0, 600.0);

/// A 5³ cube floating in mid-air (no gravity), centred at (2, 2, 2).
fn floating_cube() -> Scene {
    let body = BodyDesc::cuboid([0.4; 3], 0.1).unwrap().with_origin(Vec3::splat(1.8));
    Scene { forces: Forces { gravity: Vec3::ZERO, ..Forces::default() }, ..Scene::new(body) }
}

/// Looking at the cube's centre from +z (straight on, so the front face is z = 2.2).
fn front_camera() -> Camera {
    Camera { yaw: 0.0, pitch: 0.0, ..Camera::looking_at(Vec3::splat(2.0), 3.0) }
}

#[test]
fn clicking_a_particle_selects_it_and_clicking_again_deselects_it() {
    let cam = front_camera();
    for mut sim in engines(&floating_cube()) {
        // The front-face particle at (2.0, 2.0, 2.2) is lattice (2, 2, 4): index 2 + 5·(2 + 5·4).
        let pixel = cam.project(Vec3::new(2.0, 2.0, 2.2), VIEWPORT).unwrap();
        let picked = click_select(&mut sim, &cam, pixel, VIEWPORT).unwrap();
        assert_eq!(picked, Some(112));
        assert_eq!(sim.selected(), vec![112]);
        assert_eq!(click_select(&mut sim, &cam, pixel, VIEWPORT).unwrap(), Some(112));
        assert!(sim.selected().is_empty(), "second click deselects");
        // A click in empty space changes nothing.
        click_select(&mut sim, &cam, pixel, VIEWPORT).unwrap();
        assert_eq!(click_select(&mut sim, &cam, Vec2::new(5.0, 5.0), VIEWPORT).unwrap(), None);
        assert_eq!(sim.selected(), vec![112]);
    }
}

#[test]
fn gpu_and_cpu_pick_the_same_particle() {
    let ctx = require_gpu!();
    let mut scene = floating_cube();
    scene.forces.gravity = Vec3::new(0.0, -9.81, 0.0);
    let mut gpu = Simulation::builder().context(ctx).build(&scene).unwrap();
    let mut cpu = Simulation::new(&scene, Backend::Cpu).unwrap();
    gpu.step(300).unwrap(); // falling and deforming a little
    cpu.step(300).unwrap();
    let cam = Camera { yaw: 0.7, pitch: 0.4, ..Camera::looking_at(cpu.centroid().unwrap(), 2.5) };
    let mut hits = 0;
    for y in (0..600).step_by(40) {
        for x in (0..800).step_by(40) {
            let ray = cam.ray(Vec2::new(x as f32, y as f32), VIEWPORT);
            let (g, c) = (gpu.pick(&ray).unwrap(), cpu.pick(&ray).unwrap());
            assert_eq!(g.map(|h| h.particle), c.map(|h| h.particle), "pixel ({x}, {y})");
            hits += c.is_some() as u32;
        }
    }
    assert!(hits > 10, "the grid of rays hit the cube only {hits} times");
}

/// Many workgroups' worth of particles, and ties: with a pick radius of 2.5 p a ray that starts
/// inside the body starts inside dozens of spheres (distance 0), whose indices span several
/// GPU threads' and workgroups' ranges; both engines must return the smallest.
#[test]
fn gpu_and_cpu_agree_on_a_large_body_and_on_ties() {
    let ctx = require_gpu!();
    let body = BodyDesc::cuboid([1.5; 3], 0.1).unwrap().with_origin(Vec3::splat(1.0)); // 16³
    let scene = Scene { forces: Forces { gravity: Vec3::ZERO, ..Forces::default() }, ..Scene::new(body) };
    let mut gpu = Simulation::builder().context(ctx).build(&scene).unwrap();
    let mut cpu = Simulation::new(&scene, Backend::Cpu).unwrap();
    for sim in [&mut gpu, &mut cpu] {
        sim.set_pick_radius(0.25).unwrap();
    }
    let mut zero_hits = 0;
    for k in 0..40 {
        let t = k as f32 * 0.37;
        let origin = Vec3::new(1.0 + (t.sin() * 0.5 + 0.5) * 1.5, 1.2 + (k % 7) as f32 * 0.2, 1.05 + k as f32 * 0.035);
        let ray = Ray::new(origin, Vec3::new(t.cos(), 0.3, t.sin()));
        let (g, c) = (gpu.pick(&ray).unwrap().unwrap(), cpu.pick(&ray).unwrap().unwrap());
        assert_eq!(g.particle, c.particle, "ray {k}");
        assert_eq!(g.distance, c.distance, "ray {k}");
        zero_hits += (c.distance == 0.0) as u32;
        // The tie rule, checked by brute force: the smallest index among the nearest.
        let nearest = (0..cpu.positions().unwrap().len())
            .filter(|&i| ray.hit_sphere(cpu.positions().unwrap()[i], 0.25) == Some(c.distance))
            .min()
            .unwrap();
        assert_eq!(c.particle as usize, nearest, "ray {k}");
    }
    assert!(zero_hits > 30, "only {zero_hits} rays started inside a sphere");
}

#[test]
fn pick_finds_the_nearest_sphere_along_the_ray() {
    let sim = Simulation::new(&floating_cube(), Backend::Cpu).unwrap();
    // Straight down the x axis through the middle row: the first particle met is x = 1.8.
    let ray = Ray::new(Vec3::new(0.0, 2.0, 2.0), Vec3::X);
    let hit = sim.pick(&ray).unwrap().unwrap();
    assert_eq!(sim.positions().unwrap()[hit.particle as usize], Vec3::new(1.8, 2.0, 2.0));
    assert!((hit.distance - (1.8 - 0.05)).abs() < 1e-5, "{}", hit.distance);
    assert!(sim.pick(&Ray::new(Vec3::new(0.0, 3.0, 2.0), Vec3::X)).unwrap().is_none());
}

#[test]
fn dragging_pulls_the_body_the_way_the_cursor_moves() {
    let cam = front_camera();
    for mut sim in engines(&floating_cube()) {
        let start = sim.centroid().unwrap();
        let grab = cam.project(Vec3::new(2.0, 2.0, 2.2), VIEWPORT).unwrap();
        let drag = Drag::begin(&sim, &cam, grab, VIEWPORT, 200.0).unwrap().expect("grabs the front particle");
        // Move the cursor 100 px right and hold it there for 0.5 s.
        let target = drag.update(&mut sim, &cam, grab + Vec2::new(100.0, 0.0), VIEWPORT).unwrap();
        // The grab point is the front of the particle's sphere (z = 2.2 + 0.05); the drag plane keeps it.
        assert!((target.z - 2.25).abs() < 1e-3 && target.x > 2.1, "target {target} on the grab plane");
        sim.step(1000).unwrap();
        let moved = sim.centroid().unwrap() - start;
        assert!(moved.x > 0.01, "{:?}: centroid moved {moved}", sim.engine_choice().engine);
        assert!(moved.x > 5.0 * moved.y.abs(), "it moved sideways, not up or down: {moved}");
        // The grabbed particle did not teleport: it lags behind the cursor target.
        let p = sim.positions().unwrap()[drag.particle as usize];
        assert!(p.x < target.x, "{p} vs {target}");
        drag.end(&mut sim).unwrap();
        let v_before = sim.velocities().unwrap().iter().sum::<Vec3>();
        sim.step(200).unwrap();
        let v_after = sim.velocities().unwrap().iter().sum::<Vec3>();
        assert!(v_before.distance(v_after) < 1e-2 * v_before.length().max(1e-3), "released: momentum is conserved");
    }
}

#[test]
fn three_clicks_place_the_blade_on_the_body_or_on_the_plane_through_its_centre() {
    let cam = front_camera();
    let sim = Simulation::new(&floating_cube(), Backend::Cpu).unwrap();
    let mut editor = BladeEditor::new();
    // A and B on the body's front face, D off the body (on the plane z = 2 facing the camera).
    let a = cam.project(Vec3::new(1.8, 2.2, 2.2), VIEWPORT).unwrap();
    let b = cam.project(Vec3::new(2.2, 2.2, 2.2), VIEWPORT).unwrap();
    let d = cam.project(Vec3::new(2.0, 2.8, 2.0), VIEWPORT).unwrap();
    for pixel in [a, b, d] {
        editor.click(click_point(&sim, &cam, pixel, VIEWPORT).unwrap());
    }
    let [pa, pb, pd] = [editor.points()[0], editor.points()[1], editor.points()[2]];
    // On the body: the front of the picked particle's sphere, z = 2.2 + radius 0.05.
    assert!(pa.distance(Vec3::new(1.8, 2.2, 2.25)) < 1e-2, "{pa}");
    assert!(pb.distance(Vec3::new(2.2, 2.2, 2.25)) < 1e-2, "{pb}");
    assert!(pd.distance(Vec3::new(2.0, 2.8, 2.0)) < 1e-3, "{pd}");
    let blade = editor.blade(0.2).unwrap().unwrap();
    // Edge along x at (y, z) = (2.2, 2.25); D at (2.8, 2.0): d = (0, 0.6, −0.25) / 0.65.
    let expected = Vec3::new(0.0, 0.6, -0.25) / 0.65;
    assert!(blade.direction().distance(expected) < 0.02, "{}", blade.direction());
    // Moving D turns the blade.
    editor.move_point(BladePoint::D, Vec3::new(2.0, 2.2, 3.0));
    let turned = editor.blade(0.2).unwrap().unwrap();
    assert!(turned.direction().dot(Vec3::Z) > 0.99, "{}", turned.direction());
}

#[test]
fn a_placed_blade_point_can_be_grabbed_in_the_view_and_moved() {
    let cam = front_camera();
    let blade =
        springcut::Blade::new(Vec3::new(1.8, 2.5, 2.0), Vec3::new(2.2, 2.5, 2.0), Vec3::new(2.0, 3.0, 2.0), 0.2)
            .unwrap();
    let mut editor = BladeEditor::from_blade(&blade);
    let d_pixel = cam.project(blade.direction_point(), VIEWPORT).unwrap();
    assert_eq!(editor.grab(&cam, d_pixel + Vec2::new(3.0, -2.0), VIEWPORT, 10.0), Some(BladePoint::D));
    assert_eq!(editor.grab(&cam, Vec2::new(10.0, 10.0), VIEWPORT, 10.0), None, "nothing near the corner");
    // Drag D to the pixel of a point in front of the edge: the blade now points towards +z.
    let target = cam.project(Vec3::new(2.0, 2.5, 2.0) + Vec3::new(0.0, 0.0, 0.0), VIEWPORT).unwrap();
    let moved = editor.drag_point(BladePoint::D, &cam, target + Vec2::new(0.0, 40.0), VIEWPORT).unwrap();
    assert!((moved.z - 2.0).abs() < 1e-4, "stays on the plane facing the camera: {moved}");
    let turned = editor.blade(0.2).unwrap().unwrap();
    assert!(turned.direction().y < 0.0, "D moved below the edge, so d points down: {}", turned.direction());
}
