//! Contacts between pieces, bodies and a body with itself.

use crate::common;

use glam::Vec3;
use springcut::{
    Backend, Blade, BodyDesc, CutMode, Forces, Integrator, Mass, Material, Scene, SimParams, Simulation, Stiffness,
};

/// The old `rigid` preset's spring constants (the lattice form, for 1 kg particles).
fn stiff_springs() -> Material {
    Material::custom(Stiffness { structural: 1e5, shear: 1e5, bend: 5e4 }, 40.0)
}

/// cut-demo's rigid 1 m block standing on the floor, and a horizontal blade through its
/// middle, between the lattice planes at 0.4 and 0.5 m.
fn cut_block() -> (Scene, Blade) {
    let scene = common::scene("cut-demo.toml");
    let y = 0.45;
    let blade = Blade::new(Vec3::new(1.3, y, 1.4), Vec3::new(2.7, y, 1.4), Vec3::new(1.3, y, 2.4), 1.3).unwrap();
    (scene, blade)
}

fn centroid(x: &[Vec3], particles: &[u32]) -> Vec3 {
    particles.iter().map(|&i| x[i as usize]).sum::<Vec3>() / particles.len() as f32
}

/// The top half of a cut block rests on the bottom half: over 5 s its centroid drops by less
/// than 5 % of the block's height and no two spheres overlap by 10 % of the spacing.
#[test]
fn the_top_half_of_a_cut_block_rests_on_the_bottom_half() {
    let (scene, blade) = cut_block();
    let p = scene.body().spacing;
    let frame = scene.sim.substeps as u64;
    for mut sim in common::engines(&scene) {
        let engine = sim.engine_choice().engine;
        sim.step(60 * frame).unwrap(); // 1 s to settle on the floor
        let report = sim.cut(&blade, CutMode::Discrete).unwrap();
        assert_eq!(report.pieces, 2, "{engine:?}");
        let pieces = sim.pieces().unwrap();
        let top = pieces.iter().max_by(|a, b| a.centroid.y.total_cmp(&b.centroid.y)).unwrap().particles.clone();
        let start = centroid(&sim.positions().unwrap(), &top);
        let (mut deepest, mut pairs) = (0.0f32, 0);
        for _ in 0..5 * 60 {
            sim.step(frame).unwrap();
            let contacts = sim.contacts().unwrap();
            deepest = deepest.max(contacts.max_penetration);
            pairs = pairs.max(contacts.pairs);
        }
        let drop = start.y - centroid(&sim.positions().unwrap(), &top).y;
        eprintln!("{engine:?}: top piece dropped {drop} m, deepest overlap {deepest} m");
        assert!(drop < 0.05 * 1.0, "{engine:?}: the top piece sank {drop} m into the bottom one");
        assert!(deepest < 0.1 * p, "{engine:?}: overlap {deepest} m");
        assert!(pairs > 50, "{engine:?}: the halves touch across the cut ({pairs} pairs)");
        assert!(sim.is_resting(), "{engine:?}: the halves came to rest and sleep");
    }
}

fn lowest(x: &[Vec3], range: std::ops::Range<usize>) -> f32 {
    x[range].iter().map(|p| p.y).fold(f32::INFINITY, f32::min)
}

fn highest(x: &[Vec3], range: std::ops::Range<usize>) -> f32 {
    x[range].iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max)
}

/// Two rigid cubes, one dropped onto the other: the upper one comes to rest on the lower one,
/// its bottom layer a collision diameter above the other's top, and the pair goes to sleep.
#[test]
fn a_cube_dropped_onto_another_stacks_and_comes_to_rest() {
    let cube = |y: f32| {
        BodyDesc::cuboid([0.5; 3], 0.1).unwrap().with_material(stiff_springs()).with_origin(Vec3::new(1.0, y, 1.0))
    };
    let mut scene = Scene::new(cube(0.0));
    scene.bodies.push(cube(0.9));
    scene.room.restitution = 0.2;
    scene.room.friction = 0.5;
    scene.sim = SimParams { integrator: Integrator::SymplecticEuler, ..SimParams::default() };
    scene.sim.auto_accuracy = Some(0.1);
    let scene = Scene { sim: scene.resolved_params().unwrap(), ..scene };
    let p = 0.1;
    for mut sim in common::engines(&scene) {
        let engine = sim.engine_choice().engine;
        let (lower, upper) = (sim.layout().spans()[0].range(), sim.layout().spans()[1].range());
        let frame = scene.sim.substeps as u64;
        let mut frames = 0;
        while !sim.is_resting() && frames < 6 * 60 {
            sim.step(frame).unwrap();
            frames += 1;
        }
        let x = sim.positions().unwrap();
        let gap = lowest(&x, upper.clone()) - highest(&x, lower.clone());
        eprintln!("{engine:?}: at rest after {frames} frames, gap {gap} m");
        assert!(sim.is_resting(), "{engine:?}: still moving after 6 s");
        assert!((gap - p).abs() < 0.1 * p, "{engine:?}: the upper cube rests {gap} m above the lower one");
        // Where it fell: straight down onto the lower one, not beside it.
        let c = upper.clone().map(|i| x[i]).sum::<Vec3>() / upper.len() as f32;
        assert!((c.x - 1.25).abs() < 0.02 && (c.z - 1.25).abs() < 0.02, "{engine:?}: centroid {c}");
    }
}

/// A cube thrown sideways at another (no gravity) bounces off it: their relative normal speed
/// after the impact is e times what it was before, within 20 %.
#[test]
fn a_cube_thrown_at_another_bounces_with_the_contact_restitution() {
    let e = 0.5;
    // The lattice form's uniform masses and stiff springs: the bounce is the contacts' restitution
    // with little left ringing in the bodies (a physical material's lighter boundary layer rings
    // more and bounces them apart at 0.69).
    let cube = |x: f32, v: f32| {
        BodyDesc::cuboid([0.4; 3], 0.1)
            .unwrap()
            .with_material(stiff_springs())
            .with_mass(Mass::PerParticle(1.0))
            .with_origin(Vec3::new(x, 1.0, 1.0))
            .with_velocity(Vec3::new(v, 0.0, 0.0))
    };
    let mut scene = Scene::new(cube(0.5, 1.0));
    scene.bodies.push(cube(1.5, 0.0));
    scene.forces = Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 };
    scene.collision.restitution = e;
    scene.collision.friction = 0.0;
    scene.sim = SimParams { integrator: Integrator::SymplecticEuler, sleep_speed: 0.0, ..SimParams::default() };
    scene.sim.auto_accuracy = Some(0.1);
    let scene = Scene { sim: scene.resolved_params().unwrap(), ..scene };
    for mut sim in common::engines(&scene) {
        let engine = sim.engine_choice().engine;
        let spans = [sim.layout().spans()[0].range(), sim.layout().spans()[1].range()];
        let velocity = |sim: &Simulation, r: &std::ops::Range<usize>| {
            let v = sim.velocities().unwrap();
            r.clone().map(|i| v[i].x).sum::<f32>() / r.len() as f32
        };
        let before = velocity(&sim, &spans[0]) - velocity(&sim, &spans[1]);
        // The gap of 0.6 m closes in 0.6 s; 1.2 s leaves the impact and its ringing behind.
        sim.step((1.2 / scene.sim.dt) as u64).unwrap();
        let after = velocity(&sim, &spans[1]) - velocity(&sim, &spans[0]);
        let ratio = after / before;
        eprintln!("{engine:?}: relative speed {before} m/s before, {after} m/s after: ratio {ratio}");
        assert!((ratio - e).abs() < 0.2 * e, "{engine:?}: restitution {ratio}, expected {e}");
        // Momentum: the contact impulses are equal and opposite.
        let total = velocity(&sim, &spans[0]) + velocity(&sim, &spans[1]);
        assert!((total - 1.0).abs() < 1e-3, "{engine:?}: momentum per mass {total}, was 1");
    }
}

/// Two cubes pushed into each other by hand (positions set, random velocities), then one of
/// them crushed into a single grid cell: both engines find the contacts a brute-force search
/// over all pairs finds, however many share a cell, and the contact impulses are equal and
/// opposite (total momentum kept).
#[test]
fn both_engines_find_the_brute_force_contacts_and_keep_momentum() {
    let cube = |x: f32| {
        BodyDesc::cuboid([0.5; 3], 0.1).unwrap().with_material(Material::rigid()).with_origin(Vec3::new(x, 1.0, 1.0))
    };
    let mut scene = Scene::new(cube(0.5));
    scene.bodies.push(cube(1.5));
    scene.forces = Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 };
    // A step too short to move anything: the contacts are found on the state as set.
    scene.sim = SimParams { dt: 1e-7, substeps: 1, integrator: Integrator::SymplecticEuler, ..SimParams::default() };
    let mut rng = 12345u32;
    let mut random = move || {
        rng ^= rng << 13;
        rng ^= rng >> 17;
        rng ^= rng << 5;
        rng as f32 / u32::MAX as f32 - 0.5
    };
    let reference = Simulation::new(&scene, Backend::Cpu).unwrap();
    let layout = reference.layout().clone();
    // The second cube overlapping the first by 0.35 m, everything jittered by up to 2 cm; then
    // the worst case for the grid, the first cube crushed into one cell.
    let overlapping: Vec<Vec3> = reference
        .positions()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let shift = if layout.body_of(i) == 1 { Vec3::new(-0.65, 0.1, 0.05) } else { Vec3::ZERO };
            *p + shift + 0.04 * Vec3::new(random(), random(), random())
        })
        .collect();
    let crushed: Vec<Vec3> = overlapping
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if layout.body_of(i) == 0 {
                Vec3::new(0.7, 1.2, 1.2) + 0.02 * Vec3::new(random(), random(), random())
            } else {
                *p
            }
        })
        .collect();
    let v: Vec<Vec3> = (0..overlapping.len()).map(|_| Vec3::new(random(), random(), random())).collect();
    for x in [overlapping, crushed] {
        let masks = reference.alive_masks().to_vec();
        let surface = |i: usize| masks[i] & 0x3f != 0x3f;
        let linked = |i: usize, j: usize| (0..24).any(|k| layout.link_alive(&masks, i, k) == Some(j));
        let expected: Vec<u32> = (0..x.len())
            .map(|i| {
                if !surface(i) {
                    return 0;
                }
                (0..x.len()).filter(|&j| j != i && surface(j) && x[i].distance(x[j]) < 0.1 && !linked(i, j)).count()
                    as u32
            })
            .collect();
        let pairs = expected.iter().sum::<u32>() / 2;
        assert!(pairs > 100, "the set-up makes contacts: {pairs}");
        for mut sim in common::engines(&scene) {
            let engine = sim.engine_choice().engine;
            sim.set_positions(&x).unwrap();
            sim.set_velocities(&v).unwrap();
            sim.step(1).unwrap();
            assert_eq!(sim.contact_counts().unwrap(), expected, "{engine:?}");
            assert_eq!(sim.contacts().unwrap().pairs, pairs, "{engine:?}");
            let after = sim.velocities().unwrap();
            // Each particle's own mass: a physical material weighs its boundary by its share of cells.
            let mass: Vec<f64> = (0..v.len())
                .map(|i| {
                    let (b, c) = layout.coord(i);
                    let l = &layout.spans()[b].lattice.clone();
                    scene.bodies[b].particle_mass_at(l, l.index(c)) as f64
                })
                .collect();
            let momentum = |v: &[Vec3]| v.iter().zip(&mass).map(|(w, m)| w.as_dvec3() * *m).sum::<glam::DVec3>();
            let change: f64 = after.iter().zip(&v).map(|(a, b)| (*a - *b).as_dvec3().length()).sum();
            let impulse: f64 =
                after.iter().zip(&v).zip(&mass).map(|((a, b), m)| (*a - *b).as_dvec3().length() * m).sum();
            let drift = (momentum(&after) - momentum(&v)).length();
            eprintln!("{engine:?}: {pairs} pairs, momentum drift {drift:e} of {impulse} kg·m/s of impulse");
            assert!(change > 10.0, "{engine:?}: the contacts changed velocities ({change})");
            assert!(drift < 1e-5 * impulse, "{engine:?}: momentum drift {drift}");
        }
    }
}

/// A very soft slab dropped across a pinned bar drapes over it without passing through the bar
/// or itself: at every frame no two unlinked particles are closer than half their collision
/// diameter.
#[test]
fn a_soft_slab_draped_over_a_pinned_bar_passes_through_nothing() {
    let bar = BodyDesc::cuboid([0.1, 0.1, 1.2], 0.05)
        .unwrap()
        .with_material(Material::rigid())
        .with_origin(Vec3::new(1.45, 0.8, 0.9))
        .with_pin(springcut::Pin::Face(springcut::Face::MinY))
        .with_pin(springcut::Pin::Face(springcut::Face::MaxY));
    let slab = BodyDesc::cuboid([1.2, 0.05, 0.4], 0.05)
        .unwrap()
        .with_material(Material::very_soft()) // 1000 kg/m³: 24 kg
        .with_origin(Vec3::new(0.9, 1.0, 1.3));
    let mut scene = Scene::new(bar);
    scene.bodies.push(slab);
    scene.room.max = Vec3::new(3.0, 2.0, 3.0);
    scene.sim = SimParams { integrator: Integrator::SymplecticEuler, auto_accuracy: Some(0.1), ..SimParams::default() };
    let scene = Scene { sim: scene.resolved_params().unwrap(), ..scene };
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let layout = sim.layout().clone();
    let masks = sim.alive_masks().to_vec();
    let radius = |i: usize| 0.5 * scene.bodies[layout.body_of(i)].spacing;
    let n = sim.particle_count();
    let unlinked: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
        .filter(|&(i, j)| !(0..24).any(|k| layout.link_alive(&masks, i, k) == Some(j)))
        .collect();
    let slab = layout.spans()[1].range();
    let mut worst = f32::INFINITY;
    for _ in 0..90 {
        sim.step(scene.sim.substeps as u64).unwrap();
        let x = sim.positions().unwrap();
        for &(i, j) in &unlinked {
            let half = 0.5 * (radius(i) + radius(j));
            let d = x[i].distance(x[j]);
            worst = worst.min(d / (2.0 * half));
            assert!(d >= half, "particles {i} and {j} are {d} m apart (half the diameter is {half} m)");
        }
    }
    // It draped: both ends hang below the bar's top.
    let x = sim.positions().unwrap();
    let ends = [slab.start, slab.start + 24];
    assert!(ends.iter().all(|&i| x[i].y < 0.85), "ends at {:?}", ends.map(|i| x[i]));
    eprintln!("closest unlinked pair: {worst} of the collision diameter");
}

/// A cube at rest sleeps; a second one dropped on it wakes it (it is pressed into the floor),
/// and both sleep again once they rest, within 5 s.
#[test]
fn a_sleeping_cube_wakes_when_another_lands_on_it() {
    // Rigid and well damped (η four times the preset's), so that both settle within the 5 s.
    let material = Material::rigid().with_viscosity(4.0e3);
    let cube =
        |y: f32| BodyDesc::cuboid([0.4; 3], 0.1).unwrap().with_material(material).with_origin(Vec3::new(1.0, y, 1.0));
    let mut scene = Scene::new(cube(0.0));
    scene.bodies.push(cube(3.0));
    // Quiet for 0.2 s is sleep: the lower cube settles well before the other lands (0.75 s).
    scene.sim = SimParams {
        integrator: Integrator::SymplecticEuler,
        auto_accuracy: Some(0.1),
        sleep_after: 0.2,
        ..SimParams::default()
    };
    let scene = Scene { sim: scene.resolved_params().unwrap(), ..scene };
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let frame = scene.sim.substeps as u64;
    let lower = sim.layout().spans()[0].range();
    let bin = 1u32 << (lower.start % 32);
    let mut asleep_before = false;
    let mut woke = false;
    for _ in 0..5 * 60 {
        sim.step(frame).unwrap();
        let lower_asleep = sim.sleeping_bins() & bin != 0;
        asleep_before |= lower_asleep;
        woke |= asleep_before && !lower_asleep;
    }
    assert!(asleep_before, "the lower cube slept while the other fell");
    assert!(woke, "the landing woke it");
    assert!(sim.is_resting(), "both rest in the end");
    let x = sim.positions().unwrap();
    let top = lower.clone().map(|i| x[i].y).fold(f32::MIN, f32::max);
    assert!(top < 0.4 + 1e-3, "the lower cube is pressed down, not lifted: top at {top}");
}

/// Contacts work with every integrator: a cube dropped on another (on a bouncy, frictionless
/// floor) stays on top for 2 s without ever overlapping it by a tenth of the spacing, on the CPU engine
/// (the GPU runs the same contact kernels for all of them).
#[test]
fn cubes_stack_with_every_integrator() {
    for integrator in Integrator::ALL {
        // The lattice form these overlaps were measured with: the physical `rigid` (2.5 MPa)
        // overlaps 1.2 cm under velocity Verlet.
        let cube = |y: f32| {
            BodyDesc::cuboid([0.5; 3], 0.1)
                .unwrap()
                .with_material(stiff_springs())
                .with_mass(Mass::PerParticle(1.0))
                .with_origin(Vec3::new(1.0, y, 1.0))
        };
        let mut scene = Scene::new(cube(0.0));
        scene.bodies.push(cube(0.9));
        scene.sim = SimParams { integrator, auto_accuracy: Some(0.1), iterations: 8, ..SimParams::default() };
        let scene = Scene { sim: scene.resolved_params().unwrap(), ..scene };
        let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        let (lower, upper) = (sim.layout().spans()[0].range(), sim.layout().spans()[1].range());
        let mut deepest = 0.0f32;
        for _ in 0..2 * 60 {
            sim.step(scene.sim.substeps as u64).unwrap();
            deepest = deepest.max(sim.contacts().unwrap().max_penetration);
        }
        let x = sim.positions().unwrap();
        let c = upper.clone().map(|i| x[i]).sum::<Vec3>() / upper.len() as f32;
        let gap = lowest(&x, upper) - highest(&x, lower);
        eprintln!(
            "{integrator}: dt {:.2e}, gap {gap} m, deepest overlap {deepest} m, upper centroid {c}",
            scene.sim.dt
        );
        // On top, not beside or through (which would put the centroid at 0.25 m), and never
        // overlapping the lower one by a tenth of the spacing.
        assert!(c.y > 0.8 && (c.x - 1.25).abs() < 0.1, "{integrator}: upper centroid {c}, gap {gap}");
        assert!(deepest < 0.01, "{integrator}: overlap {deepest} m");
    }
}
