//! Cutting: the demo cut splits the cube into the two prisms the plane predicts, a partial cut
//! removes exactly the links an independent count expects, swept mode misses nothing that
//! discrete mode with large steps misses, and GPU and CPU cut the same links.

use crate::common;

use common::engines;

use glam::{IVec3, Vec3};
use springcut::{Backend, Blade, CutMode, Scene, Simulation, lattice};

fn demo() -> Scene {
    common::scene("cut-demo.toml")
}

/// Advances `blade` until its edge is at height `y` or below, cutting on the way.
fn sweep_down_to(sim: &mut Simulation, blade: &mut Blade, mode: CutMode, y: f32) -> u32 {
    let mut cut = 0;
    while blade.a().y > y {
        cut += sim.advance_blade(blade, mode).unwrap().links_cut;
    }
    cut
}

#[test]
fn demo_cut_yields_two_prisms_of_the_predicted_sizes() {
    let scene = demo();
    for mut sim in engines(&scene) {
        let mut blade = scene.blades[0];
        sweep_down_to(&mut sim, &mut blade, CutMode::Swept, -0.05);
        let pieces = sim.pieces().unwrap();
        assert_eq!(pieces.len(), 2, "{:?}", sim.engine_choice().engine);
        // The plane through the top face's diagonal is z = x; a particle on it belongs to the
        // positive side (z ≥ x here): 66 of the 121 columns of 11 particles, and 55 columns.
        let mut sizes: Vec<usize> = pieces.iter().map(|p| p.particles.len()).collect();
        sizes.sort();
        assert_eq!(sizes, vec![55 * 11, 66 * 11]);
        let lattice = sim.layout().spans()[0].lattice.clone();
        for piece in &pieces {
            let side = |i: u32| {
                let c = lattice.coord(i as usize);
                c.z >= c.x
            };
            let first = side(piece.particles[0]);
            assert!(piece.particles.iter().all(|&i| side(i) == first), "a piece straddles the plane");
        }
    }
}

/// As in the app: the block settles for a while and keeps being simulated between blade steps.
/// Particles on the diagonal plane then sit at rounding-noise distances from it, on either side,
/// changing from step to step; the cut must still split the block into the same two prisms (it
/// once cut 344 extra links, isolated one particle and left the halves joined).
#[test]
fn a_cut_between_simulation_steps_still_splits_the_block_into_the_two_prisms() {
    let scene = demo();
    for mut sim in engines(&scene) {
        sim.step(96).unwrap();
        let mut blade = scene.blades[0];
        blade.set_step(0.45).unwrap();
        for _ in 0..3 {
            sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
            sim.step(16).unwrap();
        }
        let mut sizes: Vec<usize> = sim.pieces().unwrap().iter().map(|p| p.particles.len()).collect();
        sizes.sort();
        assert_eq!(sizes, vec![55 * 11, 66 * 11], "{:?}", sim.engine_choice().engine);
    }
}

/// Links of the 11³ demo lattice (origin y = 0, p = 0.1) that the diagonal plane z = x cuts at
/// or above height `y_edge`, counted from lattice coordinates alone.
fn expected_cuts_above(y_edge: f64) -> usize {
    let l = springcut::Lattice::cuboid([11; 3]);
    let mut count = 0;
    for i in 0..l.len() {
        for k in (0..lattice::SLOTS).step_by(2) {
            let Some(j) = l.neighbour(i, k) else { continue };
            let (a, b) = (l.coord(i.min(j)), l.coord(i.max(j)));
            let side = |c: IVec3| (c.z - c.x) as f64;
            let (sa, sb) = (side(a), side(b));
            if (sa >= 0.0) == (sb >= 0.0) {
                continue;
            }
            let t = sa / (sa - sb);
            let y = (a.y as f64 + t * (b.y - a.y) as f64) * 0.1;
            if y >= y_edge {
                count += 1;
            }
        }
    }
    count
}

#[test]
fn partial_cut_leaves_one_piece_without_exactly_the_expected_links() {
    let scene = demo();
    let full = springcut::Lattice::full_cube_spring_count(11) as usize;
    for mut sim in engines(&scene) {
        let mut blade = scene.blades[0];
        let cut = sweep_down_to(&mut sim, &mut blade, CutMode::Swept, 0.46) as usize;
        let edge = blade.a().y as f64; // 0.45: between lattice layers, no ties
        assert!((edge - 0.45).abs() < 1e-4);
        assert_eq!(cut, expected_cuts_above(edge));
        assert_eq!(sim.spring_count(), full - cut);
        assert_eq!(sim.pieces().unwrap().len(), 1);
    }
}

#[test]
fn discrete_steps_wider_than_the_blade_miss_links_and_swept_steps_do_not() {
    let scene = demo();
    let mut swept = Simulation::new(&scene, Backend::Cpu).unwrap();
    let mut discrete = Simulation::new(&scene, Backend::Cpu).unwrap();
    let (mut a, mut b) = (scene.blades[0], scene.blades[0]);
    a.set_step(0.35).unwrap(); // Δs > w = 0.2: the rectangles leave gaps of 0.15 m
    b.set_step(0.35).unwrap();
    assert!(a.step(CutMode::Discrete).is_err(), "discrete mode refuses Δs ≥ w");
    let mut missed_by_discrete = 0;
    while a.a().y > -0.05 {
        swept.advance_blade(&mut a, CutMode::Swept).unwrap();
        // The same positions, tested the seed's way: only the rectangle where the blade is.
        b.step(CutMode::Swept).unwrap();
        discrete.cut(&b, CutMode::Discrete).unwrap();
    }
    missed_by_discrete += discrete.spring_count() - swept.spring_count();
    println!("discrete mode with Δs = 0.35 > w = 0.2 left {missed_by_discrete} links uncut that the sweep crossed");
    assert!(missed_by_discrete > 0);
    assert_eq!(swept.pieces().unwrap().len(), 2);
    assert_eq!(discrete.pieces().unwrap().len(), 1, "the missed links still hold the halves together");
    assert_eq!(
        swept.spring_count(),
        springcut::Lattice::full_cube_spring_count(11) as usize - expected_cuts_above(-0.05)
    );
}

#[test]
fn gpu_and_cpu_cut_the_same_links_on_a_deformed_cube() {
    let ctx = require_gpu!();
    let scene = demo();
    let mut gpu = Simulation::builder().context(ctx).build(&scene).unwrap();
    let mut cpu = Simulation::new(&scene, Backend::Cpu).unwrap();
    // Let it settle and sag for a while first, so positions are off the lattice.
    gpu.step(400).unwrap();
    cpu.step(400).unwrap();
    let (mut bg, mut bc) = (scene.blades[0], scene.blades[0]);
    let tilted = Vec3::new(2.3, 2.0, 1.9);
    bg.set_direction_point(tilted).unwrap();
    bc.set_direction_point(tilted).unwrap();
    for _ in 0..12 {
        let rg = gpu.advance_blade(&mut bg, CutMode::Swept).unwrap();
        let rc = cpu.advance_blade(&mut bc, CutMode::Swept).unwrap();
        assert_eq!(rg, rc);
        assert_eq!(gpu.alive_masks(), cpu.alive_masks(), "masks differ");
    }
    assert_eq!(gpu.piece_labels().unwrap(), cpu.piece_labels().unwrap());
    // The pieces then move on the same way.
    gpu.step(200).unwrap();
    cpu.step(200).unwrap();
    let d =
        gpu.positions().unwrap().iter().zip(cpu.positions().unwrap()).map(|(a, b)| a.distance(b)).fold(0.0, f32::max);
    assert!(d < 1e-4, "{d}");
}

#[test]
fn cut_pieces_separate_physically() {
    // A cube hanging from its top face, cut horizontally: the lower part falls away.
    let scene = Scene::from_toml_str(
        r#"
        [room]
        max = [4, 4, 4]
        [[body]]
        size = [0.5, 0.5, 0.5]
        spacing = 0.1
        origin = [1.75, 2.0, 1.75]
        material = "rigid"
        pinned = ["top"]
        "#,
    )
    .unwrap();
    for mut sim in engines(&scene) {
        sim.step(200).unwrap();
        // A horizontal blade at y = 2.25 (between layers 2 and 3), coming in from the side.
        let mut blade =
            Blade::new(Vec3::new(1.6, 2.25, 1.5), Vec3::new(1.6, 2.25, 2.5), Vec3::new(1.0, 2.25, 2.0), 0.3).unwrap();
        blade.set_step(0.1).unwrap();
        let mut pieces = 1;
        while blade.a().x < 2.4 {
            pieces = sim.advance_blade(&mut blade, CutMode::Swept).unwrap().pieces;
        }
        assert_eq!(pieces, 2);
        sim.step(1000).unwrap(); // 0.5 s
        let p = sim.pieces().unwrap();
        let lower = p.iter().min_by(|a, b| a.centroid.y.total_cmp(&b.centroid.y)).unwrap();
        // Free fall over 0.5 s drops the lower piece ~1.2 m; still attached it would not move.
        assert!(lower.centroid.y < 2.1 - 1.0, "{:?}: lower piece at {}", sim.engine_choice().engine, lower.centroid);
    }
}

/// Every alive bit has its partner: both ends of every link decided the same.
fn assert_symmetric(sim: &Simulation) {
    let l = sim.layout().spans()[0].lattice.clone();
    let m = sim.alive_masks();
    for i in 0..l.len() {
        for k in 0..lattice::SLOTS {
            if let Some(j) = l.neighbour(i, k) {
                let (a, b) = ((m[i] >> k) & 1, (m[j] >> lattice::opposite(k)) & 1);
                assert_eq!(a, b, "link {i}–{j} (slot {k}) is alive at one end only");
            }
        }
    }
}

#[test]
fn a_blade_in_a_lattice_plane_through_particles_decides_ties_the_same_at_both_ends() {
    // 5³ particles from x = 1.8; the blade's plane is x = 1.8 exactly, through the first layer.
    // Points on the plane count as its positive side: with the normal pointing into the body
    // the first layer stays attached, with the normal flipped (A and B swapped) it comes off.
    let body = springcut::BodyDesc::cuboid([0.4; 3], 0.1).unwrap().with_origin(Vec3::new(1.8, 0.5, 1.8));
    let scene = Scene::new(body);
    let mut seen = Vec::new();
    for (a, b) in [(2.4f32, 1.7f32), (1.7, 2.4)] {
        for mut sim in engines(&scene) {
            let mut blade =
                Blade::new(Vec3::new(1.8, 1.2, a), Vec3::new(1.8, 1.2, b), Vec3::new(1.8, 2.0, 2.0), 0.2).unwrap();
            blade.set_step(0.1).unwrap();
            let into_body = blade.normal().x > 0.0;
            let pieces = if into_body { 1 } else { 2 };
            seen.push(into_body);
            while blade.a().y > 0.3 {
                sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
            }
            assert_symmetric(&sim);
            let p = sim.pieces().unwrap();
            assert_eq!(p.len(), pieces, "normal into the body: {into_body}");
            if pieces == 2 {
                let sizes: Vec<usize> = p.iter().map(|p| p.particles.len()).collect();
                assert!(sizes.contains(&25) && sizes.contains(&100), "{sizes:?}");
            }
        }
    }
    assert!(seen.contains(&true) && seen.contains(&false), "both orientations were tried");
}

#[test]
fn cut_masks_stay_symmetric_on_a_deformed_cube() {
    let scene = demo();
    for mut sim in engines(&scene) {
        sim.step(600).unwrap();
        let mut blade = scene.blades[0];
        blade.set_direction_point(Vec3::new(1.7, 2.0, 2.4)).unwrap();
        sweep_down_to(&mut sim, &mut blade, CutMode::Swept, 0.3);
        assert_symmetric(&sim);
    }
}
