//! Cuts as a user makes them, on both engines: the shipped mesh ball's blade stepped through it
//! paused (no step between blade steps), playing (the app's frame of steps between them), with
//! a small Δs as the continuous blade makes, and crossing; a box of 12 triangles (a mesh far
//! coarser than the lattice) cut through its middle. After every blade step each piece's
//! surface is checked (`cut_invariants::defects`): closed by index, 2-manifold, wound out, no
//! zero-area or repeated face; each vertex bound only to particles of its own piece; at the end
//! the volumes against the exact split of the mesh (within 1 % at rest, 3 % once it moved).
//! Not even a tiny triangle (flat within f32 rounding) is allowed, on a moving body as at rest.

use crate::common;
use crate::cut_invariants::{defects, fine_box};

use glam::Vec3;
use springcut::mesh::TriMesh;
use springcut::{Blade, BodyDesc, CutMode, Scene, Simulation};

/// Each piece's surface as the simulation holds it, by piece label (the label of each
/// triangle's first vertex's heaviest particle), with the vertices it uses.
pub(crate) fn pieces(sim: &Simulation) -> Vec<(u32, TriMesh)> {
    let (x, labels) = (sim.positions().unwrap(), sim.piece_labels().unwrap());
    let mut by_label: std::collections::BTreeMap<u32, TriMesh> = Default::default();
    for surface in sim.surfaces() {
        let whole = surface.mesh(&x);
        for t in &surface.triangles {
            let label = labels[surface.anchor(t[0] as usize) as usize];
            by_label
                .entry(label)
                .or_insert_with(|| TriMesh { vertices: whole.vertices.clone(), triangles: Vec::new() })
                .triangles
                .push(*t);
        }
    }
    by_label.into_iter().collect()
}

/// What must hold after every blade step: every piece's surface free of defects (not even a
/// tiny triangle: a moving body's vertices graze the plane just beyond the split's tolerance
/// all the time, and the split merges the crowded section points that would make them), and
/// every vertex of a piece bound only to particles of that piece once the cut is through it.
fn check_step(sim: &Simulation, what: &str) {
    let labels = sim.piece_labels().unwrap();
    for (label, mesh) in pieces(sim) {
        let d = defects(&mesh);
        assert!(d.none(), "{what}: piece {label}: {d:?}");
    }
    for surface in sim.surfaces() {
        for t in &surface.triangles {
            for &v in t {
                let piece = labels[surface.anchor(v as usize) as usize];
                let strays =
                    surface.bindings.of(v as usize).iter().filter(|&&(j, _)| labels[j as usize] != piece).count();
                assert_eq!(
                    strays, 0,
                    "{what}: vertex {v} of piece {piece} rides on {strays} particles of another piece"
                );
            }
        }
    }
}

/// Steps `blade` until it leaves the room, `steps` simulation steps after each blade step,
/// checking every step; returns how many blade steps it took.
fn cut_through(sim: &mut Simulation, blade: &mut Blade, steps: u64, what: &str) -> usize {
    let mut n = 0;
    while n < 400 {
        if sim.advance_blade(blade, CutMode::Swept).is_err() {
            break; // the blade left the room
        }
        n += 1;
        check_step(sim, &format!("{what}, blade step {n}"));
        sim.step(steps).unwrap();
    }
    n
}

/// The shipped mesh ball and its blade, Δs `step`.
fn ball(step: f32) -> (Scene, Blade) {
    let scene = common::scene("mesh-cut.toml");
    let mut blade = scene.blades[0];
    blade.set_step(step).unwrap();
    (scene, blade)
}

/// The ball's mesh as placed in the scene: its volume is what the pieces share.
fn ball_volume() -> f64 {
    let mesh = TriMesh::read(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/sphere.obj"))).unwrap();
    mesh.welded().placed(0.4, Vec3::new(1.6, 0.0, 1.6)).signed_volume()
}

/// Two pieces, each within `tolerance` of half the ball (the blade's plane z = 2 is the ball's
/// symmetry plane).
fn assert_halves(sim: &Simulation, tolerance: f64, what: &str) {
    let pieces = pieces(sim);
    assert_eq!(pieces.len(), 2, "{what}");
    let half = ball_volume() / 2.0;
    for (label, mesh) in &pieces {
        let v = mesh.signed_volume();
        assert!((v / half - 1.0).abs() < tolerance, "{what}: piece {label} encloses {v} of {half}");
    }
}

#[test]
fn the_mesh_ball_cut_paused_gives_closed_halves_of_the_exact_volume() {
    let (scene, blade) = ball(0.04);
    for mut sim in common::engines(&scene) {
        let what = format!("{:?}, paused", sim.engine_choice().engine);
        let n = cut_through(&mut sim, &mut blade.clone(), 0, &what);
        assert!(n > 10, "{what}: {n} blade steps");
        assert_halves(&sim, 0.01, &what);
    }
}

#[test]
fn the_mesh_ball_cut_while_playing_or_continuously_stays_closed() {
    // The app's frame: `substeps` steps between blade steps; the continuous blade: Δs 2 cm,
    // a quarter of a frame between steps.
    for (step, between) in [(0.04, 1.0), (0.02, 0.25)] {
        let (scene, blade) = ball(step);
        let frame = scene.resolved_params().unwrap().substeps as f64;
        // The CPU engine only: the GPU one on a software adapter takes minutes for the frames
        // (both engines cut the same way; the paused and crossing flows run both).
        let mut sim = Simulation::new(&scene, springcut::Backend::Cpu).unwrap();
        let what = format!("{:?}, Δs {step}, {between} frame between steps", sim.engine_choice().engine);
        cut_through(&mut sim, &mut blade.clone(), (frame * between) as u64, &what);
        // The halves fall apart: a few frames more, then the volumes.
        sim.step(4 * frame as u64).unwrap();
        check_step(&sim, &what);
        assert_halves(&sim, 0.03, &what);
    }
}

#[test]
fn a_box_of_twelve_triangles_is_cut_where_the_plane_is() {
    // 1 m × 0.5 m × 0.5 m at spacing 0.1: each face of the mesh spans many lattice cells.
    for mesh in [TriMesh::unit_cube(), fine_box(Vec3::new(1.0, 1.0, 1.0), 8)] {
        let mesh = mesh.placed(1.0, Vec3::ZERO);
        let scaled =
            TriMesh { vertices: mesh.vertices.iter().map(|v| *v * Vec3::new(1.0, 0.5, 0.5)).collect(), ..mesh };
        let body = BodyDesc::from_mesh(&scaled, "box", 1.0, 0.1).unwrap().with_origin(Vec3::new(1.0, 0.0, 1.0));
        let mut scene = Scene::new(body);
        scene.forces.gravity = Vec3::ZERO;
        // A blade coming down through x = 1.53, between lattice layers, in steps of 0.12.
        let x = 1.53;
        let mut blade =
            Blade::new(Vec3::new(x, 1.0, 0.5), Vec3::new(x, 1.0, 2.0), Vec3::new(x, 2.0, 0.5), 0.12).unwrap();
        blade.set_step(0.12).unwrap();
        for mut sim in common::engines(&scene) {
            let what = format!("{:?}, {} triangles", sim.engine_choice().engine, scaled.triangles.len());
            cut_through(&mut sim, &mut blade.clone(), 0, &what);
            let pieces = pieces(&sim);
            assert_eq!(pieces.len(), 2, "{what}");
            let mut volumes: Vec<f64> = pieces.iter().map(|(_, m)| m.signed_volume()).collect();
            volumes.sort_by(f64::total_cmp);
            let want = [0.53 * 0.25, 0.47 * 0.25];
            for (got, want) in volumes.iter().zip([want[1], want[0]]) {
                assert!((got / want - 1.0).abs() < 0.01, "{what}: {volumes:?}, want {want:?}");
            }
            // Every cut-face vertex on the plane, not where particles happen to be.
            let positions = sim.positions().unwrap();
            for surface in sim.surfaces() {
                let m = surface.mesh(&positions);
                for (t, _) in surface.triangles.iter().zip(&surface.cut).filter(|(_, c)| **c) {
                    for &v in t {
                        let off = (m.vertices[v as usize].x - x).abs();
                        assert!(off < 1e-4, "{what}: a cut-face vertex {off} m off the blade's plane");
                    }
                }
            }
        }
    }
}

#[test]
fn crossing_cuts_of_the_ball_give_four_closed_quarters() {
    let (scene, blade) = ball(0.04);
    // The second blade: vertical in the plane x = 2 (the ball's other symmetry plane), coming down.
    let mut across =
        Blade::new(Vec3::new(2.0, 1.0, 1.4), Vec3::new(2.0, 1.0, 2.6), Vec3::new(2.0, 2.0, 1.4), 0.3).unwrap();
    across.set_step(0.04).unwrap();
    for mut sim in common::engines(&scene) {
        let what = format!("{:?}, crossing", sim.engine_choice().engine);
        cut_through(&mut sim, &mut blade.clone(), 0, &what);
        cut_through(&mut sim, &mut across.clone(), 0, &what);
        let pieces = pieces(&sim);
        assert_eq!(pieces.len(), 4, "{what}");
        let quarter = ball_volume() / 4.0;
        for (label, mesh) in &pieces {
            let v = mesh.signed_volume();
            assert!((v / quarter - 1.0).abs() < 0.01, "{what}: piece {label} encloses {v} of {quarter}");
        }
    }
}

/// The blade backed up (the app's B) part way through and stepped on again while the ball
/// plays: backing up cuts nothing, the steps back over the part already cut change nothing
/// there, and the cut then goes on through to two closed halves, checked at every step.
#[test]
fn the_ball_cut_with_the_blade_backed_up_part_way_stays_closed() {
    let (scene, mut blade) = ball(0.04);
    let between = scene.resolved_params().unwrap().substeps as u64 / 4;
    let mut sim = Simulation::new(&scene, springcut::Backend::Cpu).unwrap();
    let what = "Cpu, backed up";
    for n in 0..12 {
        sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
        check_step(&sim, &format!("{what}, blade step {n}"));
        sim.step(between).unwrap();
    }
    let before = sim.surface_revision();
    for _ in 0..4 {
        blade.back_up();
    }
    // Forward again over the part already cut: nothing new to cut until it passes where it was.
    for n in 0..4 {
        sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
        check_step(&sim, &format!("{what}, forward again {n}"));
        sim.step(between).unwrap();
    }
    assert_eq!(sim.surface_revision(), before, "{what}: stepping back over the cut part changed the surface");
    cut_through(&mut sim, &mut blade, between, what);
    sim.step(4 * scene.resolved_params().unwrap().substeps as u64).unwrap();
    check_step(&sim, what);
    assert_halves(&sim, 0.03, what);
}

/// A snapshot of the ball saved part way through a cut while it plays, read back from its
/// bytes and played on with the same blade: the same surfaces, bit for bit, as the run that was
/// never interrupted (where each slit vertex was decided is in the file, format 6).
#[test]
fn a_ball_cut_while_playing_continues_its_slit_after_a_restore() {
    let (scene, mut blade) = ball(0.04);
    let between = scene.resolved_params().unwrap().substeps as u64 / 4;
    let mut sim = Simulation::new(&scene, springcut::Backend::Cpu).unwrap();
    for _ in 0..14 {
        sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
        sim.step(between).unwrap();
    }
    let bytes = sim.snapshot().unwrap().to_bytes().unwrap();
    let snapshot = springcut::Snapshot::from_bytes(&bytes).unwrap();
    let mut back = Simulation::from_snapshot(&snapshot, springcut::Backend::Cpu).unwrap();
    let mut again = blade;
    for n in 0..8 {
        sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
        back.advance_blade(&mut again, CutMode::Swept).unwrap();
        assert!(back.surfaces() == sim.surfaces(), "blade step {n} after the restore: the slits differ");
        check_step(&back, &format!("restored, blade step {n}"));
        sim.step(between).unwrap();
        back.step(between).unwrap();
    }
}
