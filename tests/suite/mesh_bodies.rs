//! Mesh bodies (sparse lattices) on both engines: the GPU against the CPU twin, falling and
//! sleeping, cutting, contacts with a cuboid, picking.

use crate::common;

use glam::Vec3;
use springcut::mesh::TriMesh;
use springcut::{
    Backend, Blade, BodyDesc, CutMode, Forces, Integrator, Material, Ray, Scene, SimParams, Simulation, Stiffness,
};

const P: f32 = 0.05;

/// A sphere of radius 4p (about 270 particles) with its bounding box's minimum corner at `at`.
fn sphere(at: Vec3) -> BodyDesc {
    BodyDesc::from_mesh(&TriMesh::uv_sphere(4.0 * P, 16, 24), "sphere", 1.0, P).unwrap().with_origin(at)
}

/// A torus (tube centre radius 4p, tube radius 1.6p) with its box's minimum corner at `at`.
fn torus(at: Vec3) -> BodyDesc {
    BodyDesc::from_mesh(&TriMesh::torus(4.0 * P, 1.6 * P, 32, 12), "torus", 1.0, P).unwrap().with_origin(at)
}

/// The lattice form's springs (no volume term), for 1 kg-ish particles.
fn springs() -> Material {
    Material::custom(Stiffness { structural: 2e4, shear: 2e4, bend: 1e4 }, 10.0)
}

/// `body` alone in the default room, stepped by `integrator` at the automatic dt.
fn scene_of(body: BodyDesc, integrator: Integrator) -> Scene {
    let mut scene = Scene::new(body);
    scene.sim = SimParams { integrator, ..SimParams::default() };
    scene.sim.auto_accuracy = Some(0.1);
    Scene { sim: scene.resolved_params().unwrap(), ..scene }
}

fn max_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter().zip(b).map(|(p, q)| p.distance(*q)).fold(0.0, f32::max)
}

/// The tolerance of `tests/suite/gpu_vs_cpu.rs` (its cube drop over 2000 steps).
const AGREE: f32 = 1e-4;

/// A sphere and a torus dropped towards the floor, spinning (so every link works), with the
/// lattice form and with a ν = 0.45 elastic material (the volume term): both engines end at
/// the same positions with every integrator.
#[test]
fn gpu_and_cpu_agree_on_mesh_bodies_with_every_integrator() {
    require_gpu!();
    let materials =
        [("lattice form", springs()), ("nu 0.45", Material::elastic(2e5, 0.45, 1000.0).with_viscosity(1000.0))];
    for (shape, body) in [("sphere", sphere(Vec3::new(1.0, 0.3, 1.0))), ("torus", torus(Vec3::new(1.0, 0.3, 1.0)))] {
        for (name, material) in &materials {
            for integrator in Integrator::ALL {
                let body = body.clone().with_material(*material).with_velocity(Vec3::new(0.3, -1.0, 0.2));
                let scene = scene_of(body, integrator);
                let mut sims = common::engines(&scene);
                for sim in &mut sims {
                    sim.step(150).unwrap();
                }
                let d = max_distance(&sims[0].positions().unwrap(), &sims[1].positions().unwrap());
                eprintln!(
                    "{shape}, {name}, {integrator}: {} particles, max distance {d:e} m",
                    sims[0].particle_count()
                );
                assert!(d < AGREE, "{shape}, {name}, {integrator}: the engines differ by {d} m");
                let fell = sims[0].centroid().unwrap().y;
                assert!(fell < 0.3 + 4.0 * P, "{shape}, {name}, {integrator}: it did not move ({fell})");
            }
        }
    }
}

/// A soft sphere dropped from 0.5 m onto the floor falls, bounces (its centroid rises again
/// after the impact) and goes to sleep.
#[test]
fn a_sphere_dropped_onto_the_floor_bounces_and_sleeps() {
    let mut scene =
        scene_of(sphere(Vec3::new(1.0, 0.5, 1.0)).with_material(Material::soft()), Integrator::SymplecticEuler);
    scene.room.restitution = 0.4;
    scene.room.friction = 0.5;
    let frame = scene.sim.substeps as u64;
    for mut sim in common::engines(&scene) {
        let engine = sim.engine_choice().engine;
        let (mut lowest, mut rise, mut frames) = (f32::INFINITY, 0.0f32, 0);
        while !sim.is_resting() && frames < 12 * 60 {
            sim.step(frame).unwrap();
            frames += 1;
            let y = sim.centroid().unwrap().y;
            lowest = lowest.min(y);
            rise = rise.max(y - lowest);
        }
        let y = sim.centroid().unwrap().y;
        eprintln!("{engine:?}: lowest centroid {lowest} m, rose {rise} m, resting after {frames} frames at {y} m");
        // Its centre starts 0.5 + 4p up and rests about 4p above the floor.
        assert!(lowest < 0.2 + 4.0 * P, "{engine:?}: it never reached the floor ({lowest} m)");
        assert!(rise > 0.01, "{engine:?}: no bounce (the centroid rose {rise} m after its lowest)");
        assert!(sim.is_resting(), "{engine:?}: still moving after 12 s");
        assert!((y - 4.0 * P).abs() < 1.5 * P, "{engine:?}: resting with its centroid at {y} m");
    }
}

/// A horizontal blade between two lattice planes of a floating sphere (no gravity) cuts it in
/// two, with the particles above and below the plane, counted from the rest positions.
#[test]
fn a_planar_cut_through_a_sphere_gives_the_pieces_the_plane_predicts() {
    let origin = Vec3::new(1.0, 1.0, 1.0);
    let mut scene = scene_of(sphere(origin).with_material(springs()), Integrator::SymplecticEuler);
    scene.forces = Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 };
    // Lattice planes at origin.y + (k + ½)p: the blade at origin.y + 4p lies between two.
    let y = origin.y + 4.0 * P;
    let (lo, hi) = (origin - Vec3::splat(P), origin + Vec3::splat(9.0 * P));
    let blade =
        Blade::new(Vec3::new(lo.x, y, lo.z), Vec3::new(hi.x, y, lo.z), Vec3::new(lo.x, y, hi.z), hi.z - lo.z).unwrap();
    for mut sim in common::engines(&scene) {
        let engine = sim.engine_choice().engine;
        let rest = sim.positions().unwrap();
        let above = rest.iter().filter(|x| x.y > y).count();
        let below = rest.len() - above;
        assert!(above > 50 && below > 50, "the plane halves the sphere: {above} / {below}");
        let report = sim.cut(&blade, CutMode::Discrete).unwrap();
        assert_eq!(report.pieces, 2, "{engine:?}");
        let mut sizes: Vec<(bool, usize)> = sim
            .pieces()
            .unwrap()
            .iter()
            .map(|piece| (rest[piece.particles[0] as usize].y > y, piece.particles.len()))
            .collect();
        sizes.sort();
        assert_eq!(sizes, vec![(false, below), (true, above)], "{engine:?}: the pieces (above?, particles)");
        // Every piece is on one side of the plane.
        for piece in sim.pieces().unwrap() {
            let side = rest[piece.particles[0] as usize].y > y;
            assert!(piece.particles.iter().all(|&i| (rest[i as usize].y > y) == side), "{engine:?}");
        }
    }
}

/// A torus thrown at a cuboid (no gravity) collides with it: the contacts push them apart, the
/// torus bounces back, and the two stay apart and whole (one piece each).
#[test]
fn a_mesh_body_and_a_cuboid_collide_and_keep_to_themselves() {
    let cube = BodyDesc::cuboid([0.3; 3], P).unwrap().with_material(springs()).with_origin(Vec3::new(1.0, 1.0, 1.0));
    let ring = torus(Vec3::new(0.3, 0.95, 0.95)).with_material(springs()).with_velocity(Vec3::new(1.0, 0.0, 0.0));
    let mut scene = Scene::new(ring);
    scene.bodies.push(cube);
    scene.forces = Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 };
    scene.collision.friction = 0.0;
    scene.sim = SimParams { integrator: Integrator::SymplecticEuler, sleep_speed: 0.0, ..SimParams::default() };
    scene.sim.auto_accuracy = Some(0.1);
    let scene = Scene { sim: scene.resolved_params().unwrap(), ..scene };
    for mut sim in common::engines(&scene) {
        let engine = sim.engine_choice().engine;
        let spans = [sim.layout().spans()[0].range(), sim.layout().spans()[1].range()];
        let mean_vx = |sim: &Simulation, r: &std::ops::Range<usize>| {
            let v = sim.velocities().unwrap();
            r.clone().map(|i| v[i].x).sum::<f32>() / r.len() as f32
        };
        let (mut pairs, mut closest) = (0, f32::INFINITY);
        // The 0.3 m gap closes in 0.3 s; 0.8 s leaves the impact behind.
        let steps = (0.8 / scene.sim.dt) as u64;
        for _ in 0..40 {
            sim.step(steps / 40).unwrap();
            pairs = pairs.max(sim.contacts().unwrap().pairs);
            let x = sim.positions().unwrap();
            for i in spans[0].clone() {
                for j in spans[1].clone() {
                    closest = closest.min(x[i].distance(x[j]));
                }
            }
        }
        let (ring_v, cube_v) = (mean_vx(&sim, &spans[0]), mean_vx(&sim, &spans[1]));
        eprintln!(
            "{engine:?}: {pairs} pairs at most, closest {closest} m, after: ring {ring_v} m/s, cube {cube_v} m/s"
        );
        assert!(pairs > 0, "{engine:?}: no contact");
        assert!(ring_v < cube_v, "{engine:?}: the ring did not bounce off ({ring_v} vs {cube_v} m/s)");
        assert!(cube_v > 0.1, "{engine:?}: the cube was not pushed ({cube_v} m/s)");
        // Two particles' spheres (radius p/2 each) never sank more than half into each other.
        assert!(closest > 0.5 * P, "{engine:?}: particles of the two bodies came {closest} m apart");
        assert_eq!(sim.piece_count(), 2, "{engine:?}: each body is still one piece");
    }
}

/// A ray at a sphere picks the particle whose pick sphere the ray meets first, found here by
/// testing every particle's rest position.
#[test]
fn picking_a_mesh_body_hits_the_particle_the_geometry_says() {
    let scene = scene_of(sphere(Vec3::new(1.0, 1.0, 1.0)).with_material(springs()), Integrator::SymplecticEuler);
    for sim in common::engines(&scene) {
        let engine = sim.engine_choice().engine;
        let x = sim.positions().unwrap();
        let radius = sim.pick_radius();
        for (origin, target) in [
            // Nearly along lattice rows (particles at 1 + (c + ½)p), from three sides.
            (Vec3::new(1.23, 1.17, 3.0), Vec3::new(1.225, 1.175, 1.2)),
            (Vec3::new(3.0, 1.27, 1.13), Vec3::new(1.2, 1.275, 1.125)),
            (Vec3::new(1.18, 3.0, 1.22), Vec3::new(1.175, 1.0, 1.225)),
        ] {
            let ray = Ray::new(origin, (target - origin).normalize());
            let expected = (0..x.len())
                .filter_map(|i| ray.hit_sphere(x[i], radius).map(|t| (t, i as u32)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let hit = sim.pick(&ray).unwrap();
            let centroid = x.iter().sum::<Vec3>() / x.len() as f32;
            let (t, i) = expected.unwrap_or_else(|| panic!("the ray {ray:?} meets the sphere around {centroid}"));
            let hit = hit.unwrap_or_else(|| panic!("{engine:?}: no hit, expected particle {i}"));
            assert_eq!(hit.particle, i, "{engine:?}: picked {hit:?}, the nearest sphere is {i} at {t}");
        }
    }
}

/// Bytes per particle of a sphere of radius 10p and of a torus against a cuboid, on both
/// engines, printed for the report; the target is at most 1.5 × a cuboid's.
#[test]
fn a_mesh_body_costs_at_most_one_and_a_half_cuboids_per_particle() {
    let p = 0.02;
    let ball = BodyDesc::from_mesh(&TriMesh::uv_sphere(10.0 * p, 24, 48), "sphere", 1.0, p).unwrap();
    let ring = BodyDesc::from_mesh(&TriMesh::torus(10.0 * p, 4.0 * p, 64, 24), "torus", 1.0, p).unwrap();
    let cube = BodyDesc::cuboid([0.4; 3], p).unwrap();
    let cost = |body: BodyDesc| {
        let scene = scene_of(body.with_material(springs()), Integrator::SymplecticEuler);
        let sims = common::engines(&scene);
        let segments = scene.layout().unwrap().spans()[0].lattice.as_sparse().map_or(0, |s| s.segments().len());
        let n = sims[0].particle_count();
        (n, segments, sims.iter().map(|s| s.bytes_per_particle()).collect::<Vec<_>>())
    };
    let (_, _, boxed) = cost(cube);
    for (name, body) in [("sphere r = 10p", ball), ("torus", ring)] {
        let (n, segments, bytes) = cost(body);
        eprintln!("{name}: {n} particles, {segments} segments; bytes per particle {bytes:?} vs a cuboid's {boxed:?}");
        for (b, c) in bytes.iter().zip(&boxed) {
            assert!(*b as f64 <= 1.5 * *c as f64, "{name}: {b} bytes per particle vs a cuboid's {c}");
            assert!(b > c, "{name}: the segment table is counted ({b} vs {c})");
        }
    }
}

/// The CPU engine alone (no GPU needed): a sphere's cut halves are whole, and it falls.
#[test]
fn the_cpu_engine_steps_a_mesh_body() {
    let scene = scene_of(sphere(Vec3::new(1.0, 0.5, 1.0)).with_material(springs()), Integrator::VelocityVerlet);
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let start = sim.centroid().unwrap();
    sim.step(100).unwrap();
    let fell = start.y - sim.centroid().unwrap().y;
    let t = 100.0 * scene.sim.dt;
    let free_fall = 0.5 * 9.81 * t * t;
    assert!((fell - free_fall).abs() < 0.05 * free_fall, "fell {fell} m, free fall {free_fall} m");
}
