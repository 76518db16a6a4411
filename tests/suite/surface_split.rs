//! Cutting closed meshes by a plane (`springcut::surface`): both sides closed and outward-wound
//! by index, their volumes the exact split of the whole against a reference computed another
//! way (each input triangle clipped to the half-space and coned from a point on the plane, so
//! the section contributes nothing and the caps are not used), caps on the plane facing out,
//! provenance that reproduces every vertex.

use crate::cut_invariants::{defects, reference_volume};
use glam::{DVec3, Vec3};
use springcut::mesh::TriMesh;
use springcut::surface::{Plane, SidedMesh, Split, SplitMode, VertexOrigin, check_closed, split_by_plane};
use std::f64::consts::PI;

/// The unit cube [0, 1]³.
fn cube() -> TriMesh {
    TriMesh::unit_cube()
}

fn size(mesh: &TriMesh) -> f64 {
    let (lo, hi) = mesh.bounds();
    (hi - lo).as_dvec3().length()
}

/// What every side of every split must be: closed and wound outward by index, with no
/// degenerate or repeated triangle; every vertex's origin reproducing it from `input`; every
/// input vertex on its side, or on the plane; every cap vertex a plane point on the plane; every
/// cap face facing out of the side.
fn check_side(side: &SidedMesh, input: &TriMesh, plane: &Plane, below: bool) {
    let m = &side.mesh;
    check_closed(m, "side").unwrap();
    let d = defects(m);
    assert!(d.none(), "{d:?}");
    assert_eq!((side.origins.len(), side.cap.len()), (m.vertices.len(), m.triangles.len()));
    if side.is_empty() {
        return;
    }
    assert!(m.signed_volume() > 0.0, "a side wound inward: {}", m.signed_volume());
    let scale = size(input);
    let n = plane.normal.as_dvec3();
    for (v, origin) in side.origins.iter().enumerate() {
        let at = m.vertices[v];
        match *origin {
            VertexOrigin::Source(i) => {
                assert_eq!(at, input.vertices[i as usize]);
                // On its side, or on the plane where the plane only touches the mesh (it is all
                // on one side, as it was).
                let d = plane.signed_distance(at);
                let on = d.abs() <= 1e-5 * scale && side.cap.iter().all(|c| !c);
                assert!(
                    on || if below { d < 0.0 } else { d > 0.0 },
                    "source vertex {i} at distance {d} on the wrong side"
                );
            }
            VertexOrigin::OnPlane(i) => {
                assert_eq!(at, input.vertices[i as usize]);
                assert!(plane.signed_distance(at).abs() <= 1e-5 * scale, "vertex {i} is not on the plane");
            }
            VertexOrigin::Edge { a, b, t } => {
                let (pa, pb) = (input.vertices[a as usize], input.vertices[b as usize]);
                assert!(plane.signed_distance(pa) < 0.0 && plane.signed_distance(pb) > 0.0, "edge {a}→{b}");
                assert!(t > 0.0 && t < 1.0, "t = {t}");
                assert!((pa + (pb - pa) * t - at).length() as f64 <= 1e-6 * scale, "edge point off its edge");
                assert!(plane.signed_distance(at).abs() <= 1e-6 * scale, "edge point off the plane");
            }
        }
    }
    let outward = if below { n } else { -n };
    for (t, tri) in m.triangles.iter().enumerate() {
        if !side.cap[t] {
            continue;
        }
        for &i in tri {
            assert!(
                matches!(side.origins[i as usize], VertexOrigin::Edge { .. } | VertexOrigin::OnPlane(_)),
                "cap vertex {i} is not on the plane"
            );
        }
        let [a, b, c] = tri.map(|i| m.vertices[i as usize].as_dvec3());
        let area_normal = (b - a).cross(c - a) * 0.5;
        assert!(area_normal.normalize().dot(outward) > 0.999, "cap face {t} does not face out of its side");
    }
}

/// Splits, checks both sides and the volumes against the whole and the reference; returns the
/// split.
fn split_checked(mesh: &TriMesh, plane: &Plane) -> Split {
    let split = split_by_plane(mesh, plane, SplitMode::Closed).unwrap();
    check_side(&split.below, mesh, plane, true);
    check_side(&split.above, mesh, plane, false);
    let whole = mesh.signed_volume();
    let (below, above) = (volume(&split.below), volume(&split.above));
    assert!(((below + above) / whole - 1.0).abs() < 1e-6, "{below} + {above} ≠ {whole}");
    let apex = plane.normal.as_dvec3() * plane.offset as f64;
    for (got, keep_below) in [(below, true), (above, false)] {
        let want = reference_volume(mesh, &[(*plane, keep_below)], apex);
        assert!((got - want).abs() <= 1e-5 * want.abs().max(1e-3 * whole), "side {keep_below}: {got} vs {want}");
    }
    split
}

fn volume(side: &SidedMesh) -> f64 {
    if side.is_empty() { 0.0 } else { side.mesh.signed_volume() }
}

/// The cap faces' total (unsigned) area: overlapping or hole-filling triangles inflate it.
fn cap_area(side: &SidedMesh) -> f64 {
    let m = &side.mesh;
    (m.triangles.iter().zip(&side.cap))
        .filter(|(_, cap)| **cap)
        .map(|(t, _)| {
            let [a, b, c] = t.map(|i| m.vertices[i as usize].as_dvec3());
            (b - a).cross(c - a).length() * 0.5
        })
        .sum()
}

/// The cap faces alone, as a mesh (to count its pieces).
fn cap_only(side: &SidedMesh) -> TriMesh {
    let triangles = side.mesh.triangles.iter().zip(&side.cap).filter(|(_, c)| **c).map(|(t, _)| *t).collect();
    TriMesh { vertices: side.mesh.vertices.clone(), triangles }
}

#[test]
fn a_sphere_cut_anywhere_splits_into_two_closed_sides_of_the_right_volumes() {
    let sphere = TriMesh::uv_sphere(1.0, 24, 48);
    let ring5 = sphere.vertices[1 + 4 * 48]; // a vertex of the fifth ring from the top
    let planes = [
        Plane::through(Vec3::new(0.0, 0.37, 0.0), Vec3::Y),
        Plane::through(ring5, Vec3::Y),      // exactly through a ring of vertices
        Plane::through(Vec3::ZERO, Vec3::Z), // a meridian plane holding the poles and a meridian
        Plane::through(Vec3::ZERO, Vec3::X), // the same, by another axis
        Plane::through(Vec3::new(0.1, -0.4, 0.2), Vec3::new(0.3, 1.0, -0.5)),
        Plane::through(Vec3::new(0.0, -0.97, 0.0), Vec3::Y), // a small cap
    ];
    // The ring and meridian planes do hold vertices exactly.
    assert!(sphere.vertices.iter().filter(|&&v| planes[1].signed_distance(v) == 0.0).count() == 48);
    assert!(sphere.vertices.iter().filter(|&&v| planes[2].signed_distance(v) == 0.0).count() >= 2 + 23);
    for plane in &planes {
        let split = split_checked(&sphere, plane);
        for side in [&split.below, &split.above] {
            assert_eq!(side.components().len(), 1, "{plane:?}");
            assert_eq!(springcut::surface::components(&cap_only(side)).len(), 1, "one disc of cap");
        }
    }
}

#[test]
fn a_fine_spheres_cap_has_the_analytic_spherical_cap_volume() {
    let sphere = TriMesh::uv_sphere(1.0, 96, 192);
    for h in [0.4, 1.3] {
        let split = split_checked(&sphere, &Plane::through(Vec3::new(0.0, 1.0 - h, 0.0), Vec3::Y));
        let analytic = PI * (h * h) as f64 * (3.0 - h as f64) / 3.0;
        let got = volume(&split.above);
        assert!((got / analytic - 1.0).abs() < 5e-3, "h = {h}: {got} vs {analytic}");
        // The section is a disc of radius √(h(2R − h)).
        let disc = PI * (h * (2.0 - h)) as f64;
        for side in [&split.below, &split.above] {
            assert!((cap_area(side) / disc - 1.0).abs() < 5e-3, "cap area {} vs {disc}", cap_area(side));
        }
    }
}

#[test]
fn a_plane_missing_or_touching_the_mesh_leaves_it_whole_on_one_side() {
    let sphere = TriMesh::uv_sphere(1.0, 8, 12);
    let split = split_by_plane(&sphere, &Plane::through(Vec3::new(0.0, 2.0, 0.0), Vec3::Y), SplitMode::Closed).unwrap();
    assert!(split.above.is_empty() && split.below.mesh == sphere);
    assert!(split.below.origins.iter().enumerate().all(|(i, o)| *o == VertexOrigin::Source(i as u32)));
    let split =
        split_by_plane(&sphere, &Plane::through(Vec3::new(0.0, -2.0, 0.0), Vec3::Y), SplitMode::Closed).unwrap();
    assert!(split.below.is_empty() && split.above.mesh == sphere && !split.above.cap.contains(&true));
    // Touching the top pole only: the part above is flat (left out); below is all of it.
    let split = split_checked(&sphere, &Plane::through(Vec3::new(0.0, 1.0, 0.0), Vec3::Y));
    assert!(split.above.is_empty());
    assert!((volume(&split.below) / sphere.signed_volume() - 1.0).abs() < 1e-12);
    // Touching the bottom pole: nothing is below.
    let split =
        split_by_plane(&sphere, &Plane::through(Vec3::new(0.0, -1.0, 0.0), Vec3::Y), SplitMode::Closed).unwrap();
    assert!(split.below.is_empty() && split.above.mesh == sphere);
    // A cube face lying in the plane: the whole cube is on one side.
    let split = split_checked(&cube(), &Plane::through(Vec3::new(0.0, 0.0, 1.0), Vec3::Z));
    assert!(split.above.is_empty() && (volume(&split.below) - 1.0).abs() < 1e-12);
}

#[test]
fn a_cube_cut_diagonally_halves_with_the_hexagon_and_rectangle_sections() {
    let cube = cube();
    assert!((cube.signed_volume() - 1.0).abs() < 1e-12 && cube.summary().is_closed());
    let centre = Vec3::splat(0.5);
    // Across the main diagonal: a regular hexagon of side √2/2, area (3√3/2)·½ = 3√3/4.
    let split = split_checked(&cube, &Plane::through(centre, Vec3::ONE));
    for side in [&split.below, &split.above] {
        assert!((volume(side) - 0.5).abs() < 1e-6);
        assert!((cap_area(side) - 3.0 * 3f64.sqrt() / 4.0).abs() < 1e-6, "hexagon {}", cap_area(side));
    }
    // Through two opposite edges (four corners on the plane): a √2 × 1 rectangle.
    let split = split_checked(&cube, &Plane::through(centre, Vec3::new(1.0, 1.0, 0.0)));
    for side in [&split.below, &split.above] {
        assert!((volume(side) - 0.5).abs() < 1e-6);
        assert!((cap_area(side) - 2f64.sqrt()).abs() < 1e-6, "rectangle {}", cap_area(side));
    }
    // Off-centre, a corner cut off: a tetrahedron of volume 0.2³/6 … scaled: legs 0.6.
    let split = split_checked(&cube, &Plane::through(Vec3::new(0.6, 0.0, 0.0), Vec3::ONE));
    assert!((volume(&split.below) - 0.6f64.powi(3) / 6.0).abs() < 1e-6, "{}", volume(&split.below));
}

#[test]
fn a_torus_cut_across_its_axis_gives_two_rings_capped_by_annuli() {
    let (major, minor) = (2.0, 0.5);
    let torus = TriMesh::torus(major, minor, 64, 32);
    let plane = Plane::through(Vec3::ZERO, Vec3::Y); // holds the tube's outermost and innermost vertices
    assert!(torus.vertices.iter().filter(|&&v| plane.signed_distance(v) == 0.0).count() >= 64);
    let split = split_checked(&torus, &plane);
    let annulus = PI * ((major + minor).powi(2) - (major - minor).powi(2)) as f64;
    for side in [&split.below, &split.above] {
        assert_eq!(side.components().len(), 1);
        assert!((volume(side) / (torus.signed_volume() / 2.0) - 1.0).abs() < 1e-3);
        // Area within the polygons' 64-gon shortfall; an unfilled hole would add π·1.5².
        assert!((cap_area(side) / annulus - 1.0).abs() < 5e-3, "cap {} vs annulus {annulus}", cap_area(side));
        // No cap face reaches into the hole: inside the outer 64-gon, outside the inner one
        // (whose edges come as close as its apothem, where flat faces close skipped points).
        let inner = (major - minor) * (PI as f32 / 64.0).cos();
        let m = &side.mesh;
        for (t, _) in m.triangles.iter().zip(&side.cap).filter(|(_, c)| **c) {
            let centroid = t.iter().map(|&i| m.vertices[i as usize]).sum::<Vec3>() / 3.0;
            let r = centroid.length();
            assert!(r > inner - 1e-4 && r < major + minor + 1e-4, "cap face at radius {r}");
        }
    }
}

#[test]
fn a_torus_cut_along_its_axis_gives_two_half_rings_each_capped_by_two_discs() {
    let torus = TriMesh::torus(2.0, 0.5, 64, 32);
    let split = split_checked(&torus, &Plane::through(Vec3::ZERO, Vec3::Z));
    let disc = PI * 0.25;
    for side in [&split.below, &split.above] {
        assert_eq!(side.components().len(), 1, "a half ring is one piece");
        assert_eq!(springcut::surface::components(&cap_only(side)).len(), 2, "two disc caps");
        assert!((cap_area(side) / (2.0 * disc) - 1.0).abs() < 1e-2, "cap {}", cap_area(side));
    }
}

#[test]
fn a_torus_cut_off_centre_gives_a_small_piece() {
    let torus = TriMesh::torus(2.0, 0.5, 64, 32);
    let split = split_checked(&torus, &Plane::through(Vec3::new(2.3, 0.0, 0.0), Vec3::X));
    assert_eq!((split.below.components().len(), split.above.components().len()), (1, 1));
    let share = volume(&split.above) / torus.signed_volume();
    assert!(share > 0.0 && share < 0.05, "the piece beyond x = 2.3 holds {share} of the torus");
}

#[test]
fn two_crossing_cuts_give_four_closed_pieces_that_sum_to_the_whole() {
    let sphere = TriMesh::uv_sphere(1.0, 16, 32);
    let first = Plane::through(Vec3::new(0.0, 0.2, 0.0), Vec3::Y);
    let second = Plane::through(Vec3::new(-0.1, 0.0, 0.0), Vec3::X);
    let split = split_checked(&sphere, &first);
    let apex = DVec3::new(-0.1, 0.2, 0.0); // on both planes
    let mut total = 0.0;
    for (side, first_below) in [(&split.below, true), (&split.above, false)] {
        let again = split_checked(&side.mesh, &second);
        for (piece, second_below) in [(&again.below, true), (&again.above, false)] {
            assert_eq!(piece.components().len(), 1);
            let want = reference_volume(&sphere, &[(first, first_below), (second, second_below)], apex);
            assert!((volume(piece) / want - 1.0).abs() < 1e-5, "{} vs {want}", volume(piece));
            total += volume(piece);
            // Provenance refers to the side that was split: its Source vertices are the side's.
            for (v, o) in piece.origins.iter().enumerate() {
                if let VertexOrigin::Source(i) = o {
                    assert_eq!(piece.mesh.vertices[v], side.mesh.vertices[*i as usize]);
                }
            }
        }
    }
    assert!((total / sphere.signed_volume() - 1.0).abs() < 1e-6);
}

#[test]
fn a_half_ring_cut_again_leaves_its_two_legs_as_two_pieces() {
    let torus = TriMesh::torus(2.0, 0.5, 64, 32);
    let half = split_checked(&torus, &Plane::through(Vec3::ZERO, Vec3::Z)).above;
    let top = Plane::through(Vec3::new(0.0, 0.0, 1.0), Vec3::Z);
    let split = split_checked(&half.mesh, &top);
    let legs = split.below.components();
    assert_eq!((legs.len(), split.above.components().len()), (2, 1));
    for leg in &legs {
        check_closed(&leg.mesh, "leg").unwrap();
    }
    // 0 < z < 1 is the half above z = 0 less the part above z = 1 (each coned from its plane).
    let above_0 = reference_volume(&torus, &[(Plane::through(Vec3::ZERO, Vec3::Z), false)], DVec3::ZERO);
    let above_1 = reference_volume(&torus, &[(top, false)], DVec3::Z);
    assert!((volume(&split.below) / (above_0 - above_1) - 1.0).abs() < 1e-5);
    let legs_volume: f64 = legs.iter().map(volume).sum();
    assert!((legs_volume / volume(&split.below) - 1.0).abs() < 1e-9);
}

#[test]
fn an_open_or_flipped_mesh_or_a_bad_plane_is_an_error_naming_the_fault() {
    let plane = Plane::through(Vec3::ZERO, Vec3::Y);
    let mut open = TriMesh::torus(2.0, 0.5, 16, 8);
    open.triangles.remove(5);
    let e = split_by_plane(&open, &plane, SplitMode::Closed).unwrap_err().to_string();
    assert!(e.contains("not closed") && e.contains("edge") && e.contains("weld"), "{e}");
    let mut flipped = TriMesh::uv_sphere(1.0, 8, 12);
    flipped.triangles[7].swap(0, 1);
    let e = split_by_plane(&flipped, &plane, SplitMode::Closed).unwrap_err().to_string();
    assert!(e.contains("consistently wound"), "{e}");
    let sphere = TriMesh::uv_sphere(1.0, 8, 12);
    let e =
        split_by_plane(&sphere, &Plane::through(Vec3::ZERO, Vec3::ZERO), SplitMode::Closed).unwrap_err().to_string();
    assert!(e.contains("plane") && e.contains("length"), "{e}");
    let empty = TriMesh { vertices: vec![], triangles: vec![] };
    assert!(split_by_plane(&empty, &plane, SplitMode::Closed).unwrap_err().to_string().contains("no triangles"));
    // An unwelded sphere (each triangle its own corners) is open by index.
    let loose = TriMesh {
        vertices: sphere.triangles.iter().flat_map(|t| t.map(|i| sphere.vertices[i as usize])).collect(),
        triangles: (0..sphere.triangles.len() as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect(),
    };
    assert!(split_by_plane(&loose, &plane, SplitMode::Closed).unwrap_err().to_string().contains("not closed"));
    assert!(split_by_plane(&loose.welded(), &plane, SplitMode::Closed).is_ok());
}
