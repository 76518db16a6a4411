//! Cutting bodies' surfaces: a blade through a floating sphere or cube splits the surface on the
//! blade's plane, caps both sides, and each piece's surface is closed with the volume of the
//! source shape on its side (spherical caps and box slabs, computed here in closed form); the
//! cut faces lie on the plane; crossing cuts and a cut of a piece keep every piece closed.

use crate::common;

use glam::Vec3;
use springcut::mesh::TriMesh;
use springcut::{Blade, BodyDesc, CutMode, Forces, Material, Scene, Simulation, Stiffness};

/// Floating, undamped springs: the cut happens at rest, where "the source shape" is exact.
fn floating(body: BodyDesc) -> Scene {
    let body = body.with_material(Material::custom(Stiffness { structural: 2e4, shear: 2e4, bend: 1e4 }, 10.0));
    let mut scene = Scene::new(body);
    scene.forces = Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 };
    scene
}

/// A blade lying in the plane y = `y`, as wide as the room: one discrete cut covers the body.
fn horizontal_blade(y: f32) -> Blade {
    Blade::new(Vec3::new(0.1, y, 0.1), Vec3::new(3.9, y, 0.1), Vec3::new(0.1, y, 3.9), 3.8).unwrap()
}

/// A vertical blade in the plane x = `x`.
fn vertical_blade(x: f32) -> Blade {
    Blade::new(Vec3::new(x, 0.05, 0.1), Vec3::new(x, 0.05, 3.9), Vec3::new(x, 2.9, 0.1), 2.9).unwrap()
}

/// Each piece's surface as the simulation holds it (vertices shared by index), by piece label.
fn pieces(sim: &Simulation) -> Vec<TriMesh> {
    crate::cut_flows::pieces(sim).into_iter().map(|(_, mesh)| mesh).collect()
}

/// Closed by index: every edge in exactly two triangles, run both ways.
fn assert_closed(pieces: &[TriMesh], what: &str) {
    for (n, m) in pieces.iter().enumerate() {
        if let Err(e) = springcut::surface::check_closed(m, "piece") {
            panic!("{what}: piece {n} is not closed: {e}");
        }
    }
}

/// Volume of a ball of radius r on one side of a plane at distance h from its centre.
fn cap_volume(r: f64, h: f64) -> f64 {
    let d = r - h; // height of the cap beyond the plane
    std::f64::consts::PI * d * d * (3.0 * r - d) / 3.0
}

#[test]
fn a_cut_through_a_sphere_gives_two_closed_pieces_with_the_caps_volumes() {
    let r = 0.4f32;
    // A fine UV sphere: its volume is the ball's within 0.1 %.
    let ball = TriMesh::uv_sphere(r, 64, 128);
    let body = BodyDesc::from_mesh(&ball, "ball", 1.0, 0.05).unwrap().with_origin(Vec3::new(1.0, 1.0, 1.0));
    let centre = Vec3::new(1.4, 1.4, 1.4);
    // Between lattice layers, off the centre: 0.13 m above it.
    let y = centre.y + 0.13;
    for mut sim in common::engines(&floating(body)) {
        let engine = sim.engine_choice().engine;
        let report = sim.cut(&horizontal_blade(y), CutMode::Discrete).unwrap();
        assert_eq!(report.pieces, 2, "{engine:?}");
        let pieces = pieces(&sim);
        assert_eq!(pieces.len(), 2, "{engine:?}");
        assert_closed(&pieces, &format!("{engine:?}"));
        let mut volumes: Vec<f64> = pieces.iter().map(|m| m.signed_volume()).collect();
        volumes.sort_by(f64::total_cmp);
        let small = cap_volume(r as f64, 0.13);
        let large = 4.0 / 3.0 * std::f64::consts::PI * (r as f64).powi(3) - small;
        for (got, want) in volumes.iter().zip([small, large]) {
            assert!(
                (got / want - 1.0).abs() < 0.01,
                "{engine:?}: a piece has {got} m³, its side of the ball {want} m³"
            );
        }
        // The cut faces lie on the blade's plane (to float precision of the 0.8 m body).
        let cut_faces = sim.surfaces()[0].cut.iter().filter(|&&c| c).count();
        assert!(cut_faces > 20, "{engine:?}: {cut_faces} cut faces");
        let x = sim.positions().unwrap();
        let surface = &sim.surfaces()[0];
        let mesh = surface.mesh(&x);
        for (t, _) in surface.triangles.iter().zip(&surface.cut).filter(|(_, c)| **c) {
            for &v in t {
                let off = (mesh.vertices[v as usize].y - y).abs();
                assert!(off < 1e-5 * 0.8, "{engine:?}: a cut-face vertex is {off} m off the plane");
            }
        }
    }
}

#[test]
fn a_cut_through_a_cube_between_layers_gives_slabs_of_the_exact_volume() {
    let body = BodyDesc::cuboid([0.5; 3], 0.1).unwrap().with_origin(Vec3::new(1.0, 1.0, 1.0));
    // 0.137 m above the bottom face: between the layers at 0.1 and 0.2.
    let y = 1.137;
    for mut sim in common::engines(&floating(body)) {
        let engine = sim.engine_choice().engine;
        assert_eq!(sim.cut(&horizontal_blade(y), CutMode::Discrete).unwrap().pieces, 2, "{engine:?}");
        let pieces = pieces(&sim);
        assert_closed(&pieces, &format!("{engine:?}"));
        let mut volumes: Vec<f64> = pieces.iter().map(|m| m.signed_volume()).collect();
        volumes.sort_by(f64::total_cmp);
        for (got, want) in volumes.iter().zip([0.137 * 0.25, 0.363 * 0.25]) {
            assert!((got / want - 1.0).abs() < 1e-4, "{engine:?}: a slab has {got} m³, not {want} m³");
        }
    }
}

/// Two crossing cuts (a vertical one, then a horizontal one across both halves) leave four
/// closed pieces that add up to the cube; cutting one of them again leaves five.
#[test]
fn crossing_cuts_and_a_cut_of_a_piece_keep_every_piece_closed() {
    let body = BodyDesc::cuboid([0.5; 3], 0.1).unwrap().with_origin(Vec3::new(1.0, 1.0, 1.0));
    for mut sim in common::engines(&floating(body)) {
        let engine = sim.engine_choice().engine;
        sim.cut(&vertical_blade(1.23), CutMode::Discrete).unwrap();
        sim.cut(&horizontal_blade(1.27), CutMode::Discrete).unwrap();
        let four = pieces(&sim);
        assert_eq!(four.len(), 4, "{engine:?}");
        assert_closed(&four, &format!("{engine:?}, two cuts"));
        let total: f64 = four.iter().map(|m| m.signed_volume()).sum();
        assert!((total - 0.125).abs() < 1e-6, "{engine:?}: the pieces add up to {total} m³");
        // The smallest, x < 1.23 and y > 1.27, is 0.23 × 0.23 × 0.5; the largest 0.27 × 0.27 × 0.5.
        let mut volumes: Vec<f64> = four.iter().map(|m| m.signed_volume()).collect();
        volumes.sort_by(f64::total_cmp);
        for (got, want) in volumes.iter().zip([0.23 * 0.23, 0.23 * 0.27, 0.23 * 0.27, 0.27 * 0.27]) {
            assert!((got - want * 0.5).abs() < 1e-6, "{engine:?}: {volumes:?}");
        }
        // A cut of the two pieces beyond x = 1.23 (already cut twice) at x = 1.42.
        sim.cut(&vertical_blade(1.42), CutMode::Discrete).unwrap();
        let six = pieces(&sim);
        assert_eq!(six.len(), 6, "{engine:?}");
        assert_closed(&six, &format!("{engine:?}, three cuts"));
    }
}

/// A snapshot of a cut sphere brings its surfaces back as they were: the same triangles, cut
/// faces and bindings, so the pieces look exactly as before.
#[test]
fn a_snapshot_carries_the_cut_surface() {
    let body = BodyDesc::from_mesh(&TriMesh::uv_sphere(0.3, 16, 32), "ball", 1.0, 0.05).unwrap().with_origin(Vec3::ONE);
    let mut sim = Simulation::new(&floating(body), springcut::Backend::Cpu).unwrap();
    sim.cut(&horizontal_blade(1.37), CutMode::Discrete).unwrap();
    sim.step(50).unwrap();
    let bytes = sim.snapshot().unwrap().to_bytes().unwrap();
    let back =
        Simulation::from_snapshot(&springcut::Snapshot::from_bytes(&bytes).unwrap(), springcut::Backend::Cpu).unwrap();
    assert!(sim.surfaces()[0].cut.iter().any(|&c| c), "the cut made cut faces");
    assert_eq!(back.surfaces(), sim.surfaces());
    assert_eq!(back.piece_meshes().unwrap(), sim.piece_meshes().unwrap());
}

/// A snapshot taken part way through a blade's cut holds the slit in progress: the blade
/// stepped on after a restore continues the same slit, and the surfaces end exactly as those of
/// the simulation that was never interrupted.
#[test]
fn a_blade_continues_its_slit_after_a_restore() {
    let body = BodyDesc::cuboid([0.5; 3], 0.1).unwrap().with_origin(Vec3::new(1.0, 1.0, 1.0));
    let mut sim = Simulation::new(&floating(body), springcut::Backend::Cpu).unwrap();
    let mut blade =
        Blade::new(Vec3::new(0.1, 1.27, 0.9), Vec3::new(3.9, 1.27, 0.9), Vec3::new(0.1, 1.27, 0.5), 0.4).unwrap();
    blade.set_step(0.05).unwrap();
    for _ in 0..4 {
        sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
    }
    let bytes = sim.snapshot().unwrap().to_bytes().unwrap();
    let mut back =
        Simulation::from_snapshot(&springcut::Snapshot::from_bytes(&bytes).unwrap(), springcut::Backend::Cpu).unwrap();
    let mut again = blade;
    for _ in 0..3 {
        sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
        back.advance_blade(&mut again, CutMode::Swept).unwrap();
    }
    assert!(back.surfaces() == sim.surfaces(), "the restored blade's slit differs from the uninterrupted one");
    assert_closed(&pieces(&back), "restored, half way");
}

/// A scalpel: a blade narrower than the cube stabbed in step by step, its corners inside the
/// body within a triangle of its surface on the first steps. The surface stays one closed
/// piece at every step, the slit's faces exactly the blade's width times its depth in the body.
#[test]
fn a_narrow_blade_stabbed_in_keeps_the_surface_closed_at_every_step() {
    let body = BodyDesc::cuboid([0.5; 3], 0.1).unwrap().with_origin(Vec3::new(1.0, 1.0, 1.0));
    let y = 1.27f32;
    let mut sim = Simulation::new(&floating(body), springcut::Backend::Cpu).unwrap();
    // Edge along x from 1.13 to 1.33, at z = 0.97 (outside), moving towards +z.
    let mut blade =
        Blade::new(Vec3::new(1.13, y, 0.97), Vec3::new(1.33, y, 0.97), Vec3::new(1.13, y, 0.5), 0.3).unwrap();
    blade.set_step(0.04).unwrap();
    for step in 1..=6 {
        sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
        let whole = pieces(&sim);
        assert_eq!(whole.len(), 1, "step {step}");
        assert_closed(&whole, &format!("step {step}"));
        let (x, surface) = (sim.positions().unwrap(), &sim.surfaces()[0]);
        let mesh = surface.mesh(&x);
        let area: f64 = (surface.triangles.iter().zip(&surface.cut))
            .filter(|(_, c)| **c)
            .map(|(t, _)| {
                let [a, b, c] = t.map(|v| mesh.vertices[v as usize].as_dvec3());
                (b - a).cross(c - a).length() / 2.0
            })
            .sum();
        let depth = (blade.a().z as f64 - 1.0).max(0.0);
        assert!((area - 2.0 * 0.2 * depth).abs() < 1e-5, "step {step}: slit faces of {area} m², depth {depth}");
    }
}

/// A blade stepped half way into a cube slits its surface as far as the blade went: still one
/// closed piece, with slit faces on the blade's plane covering exactly the part of the section
/// behind the blade's edge, each face's vertices riding on its own side's particles; stepped on
/// through, two closed slabs of the exact volumes.
#[test]
fn a_partial_cut_shows_the_slit_as_far_as_the_blade_went_and_stays_closed() {
    let body = BodyDesc::cuboid([0.5; 3], 0.1).unwrap().with_origin(Vec3::new(1.0, 1.0, 1.0));
    let y = 1.27f32;
    for mut sim in common::engines(&floating(body.clone())) {
        let engine = sim.engine_choice().engine;
        // Edge along x at z = 0.9, moving towards +z by 0.05 a step.
        let mut blade =
            Blade::new(Vec3::new(0.1, y, 0.9), Vec3::new(3.9, y, 0.9), Vec3::new(0.1, y, 0.5), 0.4).unwrap();
        blade.set_step(0.05).unwrap();
        for _ in 0..7 {
            sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
        }
        let edge = blade.a().z; // 1.25: half way through z in [1, 1.5]
        assert!((edge - 1.25).abs() < 1e-5, "{engine:?}: the edge is at z = {edge}");
        assert_eq!(sim.piece_count(), 1, "{engine:?}: a partial cut separates nothing");
        let whole = pieces(&sim);
        assert_eq!(whole.len(), 1, "{engine:?}");
        assert_closed(&whole, &format!("{engine:?}, half way"));
        assert!((whole[0].signed_volume() - 0.125).abs() < 1e-6, "{engine:?}: a slit has no volume");
        let (x, surface) = (sim.positions().unwrap(), &sim.surfaces()[0]);
        let mesh = surface.mesh(&x);
        let mut area = 0.0;
        for (t, _) in surface.triangles.iter().zip(&surface.cut).filter(|(_, c)| **c) {
            let [a, b, c] = t.map(|v| mesh.vertices[v as usize].as_dvec3());
            area += (b - a).cross(c - a).length() / 2.0;
            for &v in t {
                let p = mesh.vertices[v as usize];
                assert!((p.y - y).abs() < 1e-5 * 0.87, "{engine:?}: slit vertex {p} is off the plane");
                assert!(p.z <= edge + 1e-5, "{engine:?}: slit vertex {p} is beyond the blade's edge");
                // Short of the tip, a slit vertex rides on particles of one side only.
                if p.z < edge - 0.01 && p.z > 1.0 + 1e-4 && p.x > 1.0 + 1e-4 && p.x < 1.5 - 1e-4 {
                    let sides: Vec<bool> =
                        surface.bindings.of(v as usize).iter().map(|&(j, _)| x[j as usize].y > y).collect();
                    assert!(sides.iter().all(|&s| s == sides[0]), "{engine:?}: slit vertex {p} rides on both sides");
                }
            }
        }
        // Both faces of the slit: 2 × 0.5 (x) × 0.25 (z from the body's face to the edge).
        assert!((area - 0.25).abs() < 1e-5, "{engine:?}: slit faces of {area} m², want 0.25");
        for _ in 0..7 {
            sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
        }
        assert_eq!(sim.piece_count(), 2, "{engine:?}: through, two pieces");
        let two = pieces(&sim);
        assert_closed(&two, &format!("{engine:?}, through"));
        let mut volumes: Vec<f64> = two.iter().map(|m| m.signed_volume()).collect();
        volumes.sort_by(f64::total_cmp);
        for (got, want) in volumes.iter().zip([0.23 * 0.25, 0.27 * 0.25]) {
            assert!((got - want).abs() < 1e-6, "{engine:?}: {volumes:?}");
        }
    }
}

/// Area of the part of `mesh` where `normal · x < offset` (`below`) or ≥ it: each triangle
/// clipped to the half-space.
fn area_on_side(mesh: &TriMesh, y: f32, below: bool) -> f64 {
    let mut total = 0.0;
    for t in &mesh.triangles {
        let corners: Vec<glam::DVec3> = t.iter().map(|&v| mesh.vertices[v as usize].as_dvec3()).collect();
        let s = |p: glam::DVec3| if below { y as f64 - p.y } else { p.y - y as f64 };
        let mut polygon = Vec::new();
        for k in 0..3 {
            let (p, q) = (corners[k], corners[(k + 1) % 3]);
            let (sp, sq) = (s(p), s(q));
            if sp >= 0.0 {
                polygon.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                polygon.push(p + (q - p) * (sp / (sp - sq)));
            }
        }
        for k in 1..polygon.len().saturating_sub(1) {
            total += (polygon[k] - polygon[0]).cross(polygon[k + 1] - polygon[0]).length() / 2.0;
        }
    }
    total
}

/// An open sphere (a hole at its top, as a scan might have) cut through: its surface is split
/// on the plane with no cut faces, each piece's surface lies on its own side with the source
/// surface's area there (clipped here triangle by triangle), and the points on the plane are
/// on it.
#[test]
fn a_cut_through_an_open_mesh_body_splits_its_surface_on_the_plane() {
    let r = 0.4f32;
    let mut ball = TriMesh::uv_sphere(r, 32, 64);
    let top = ball.vertices.iter().map(|v| v.y).fold(f32::MIN, f32::max);
    ball.triangles.retain(|t| t.iter().all(|&v| ball.vertices[v as usize].y < top - 0.05 * r));
    let body = BodyDesc::from_mesh(&ball, "open ball", 1.0, 0.05).unwrap().with_origin(Vec3::new(1.0, 1.0, 1.0));
    let y = 1.4 + 0.13;
    for mut sim in common::engines(&floating(body)) {
        let engine = sim.engine_choice().engine;
        let source = sim.surfaces()[0].mesh(&sim.positions().unwrap());
        assert!(springcut::surface::check_closed(&source, "source").is_err(), "the test's mesh is open");
        let report = sim.cut(&horizontal_blade(y), CutMode::Discrete).unwrap();
        assert_eq!(report.pieces, 2, "{engine:?}");
        assert!(!sim.surfaces()[0].cut.contains(&true), "{engine:?}: an open surface gets no cut faces");
        let mut pieces = pieces(&sim);
        assert_eq!(pieces.len(), 2, "{engine:?}");
        pieces.sort_by(|a, b| a.bounds().0.y.total_cmp(&b.bounds().0.y));
        for (piece, below) in pieces.iter().zip([true, false]) {
            let used: Vec<Vec3> = piece.triangles.iter().flatten().map(|&v| piece.vertices[v as usize]).collect();
            let off = used.iter().map(|v| if below { v.y - y } else { y - v.y }).fold(f32::MIN, f32::max);
            assert!(off < 1e-5 * 2.0 * r, "{engine:?}: a vertex is {off} m across the plane");
            let want = area_on_side(&source, y, below);
            let got = area_on_side(piece, y, below);
            assert!((got / want - 1.0).abs() < 1e-4, "{engine:?}: piece area {got} vs {want}");
        }
    }
}
