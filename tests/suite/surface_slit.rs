//! Partial cuts (`springcut::surface::slit`): a closed mesh slit along a plane inside the
//! rectangle a blade swept stays closed and outward-wound by index, encloses the same volume (a
//! slit has none), its faces are on the plane covering exactly the section inside the window
//! (areas against the analytic ones), its vertices on the slit's two faces ride on their own
//! side, and a window holding the whole section is the plain split.

use glam::{DVec3, Vec3};
use springcut::mesh::TriMesh;
use springcut::surface::slit::{Side, Slit, SlitOrigin, Window, slit_by_plane};
use springcut::surface::{Plane, SplitMode, check_closed, components, split_by_plane};
use std::f64::consts::PI;

/// The unit cube [0, 1]³.
fn cube() -> TriMesh {
    TriMesh::unit_cube()
}

/// The plane z = `height` and the window of it with x in [-2, 2], y in [-2, `reach`]: a blade
/// along x that came in from −y as far as y = `reach`.
fn horizontal(height: f32, reach: f64) -> (Plane, Window) {
    let plane = Plane::through(Vec3::new(0.0, 0.0, height), Vec3::Z);
    let window = Window {
        origin: DVec3::new(-2.0, -2.0, height as f64),
        edge: DVec3::X,
        along: DVec3::Y,
        length: 4.0,
        v: (0.0, reach + 2.0),
    };
    (plane, window)
}

/// The slit, checked for what every slit must be: closed and outward by index, the volume of
/// the input, every cap face on the plane and inside the window (its edge included).
fn slit_checked(mesh: &TriMesh, plane: &Plane, window: &Window) -> Slit {
    let slit = slit_by_plane(mesh, plane, window, SplitMode::Closed).unwrap().expect("the window meets the section");
    check_closed(&slit.mesh, "slit").unwrap();
    let (whole, got) = (mesh.signed_volume(), slit.mesh.signed_volume());
    assert!((got / whole - 1.0).abs() < 1e-6, "a slit changed the volume: {got} vs {whole}");
    let m = &slit.mesh;
    assert_eq!((slit.origins.len(), slit.side.len()), (m.vertices.len(), m.vertices.len()));
    assert_eq!((slit.cap.len(), slit.parent.len()), (m.triangles.len(), m.triangles.len()));
    let size = {
        let (lo, hi) = mesh.bounds();
        (hi - lo).length() as f64
    };
    for (t, _) in m.triangles.iter().zip(&slit.cap).filter(|(_, c)| **c) {
        for &v in t {
            let x = m.vertices[v as usize];
            let off = plane.signed_distance(x).abs();
            assert!(off < 1e-6 * size, "cap vertex {v} at {x} is {off} off the plane");
            let r = x.as_dvec3() - window.origin;
            let (u, w) = (r.dot(window.edge), r.dot(window.along));
            let tol = 1e-6 * size;
            assert!(u >= -tol && u <= window.length + tol && w >= window.v.0 - tol && w <= window.v.1 + tol, "{x}");
        }
    }
    slit
}

/// The cap faces' total area (both faces of the slit).
fn cap_area(slit: &Slit) -> f64 {
    let m = &slit.mesh;
    (m.triangles.iter().zip(&slit.cap))
        .filter(|(_, c)| **c)
        .map(|(t, _)| {
            let [a, b, c] = t.map(|i| m.vertices[i as usize].as_dvec3());
            (b - a).cross(c - a).length() * 0.5
        })
        .sum()
}

#[test]
fn a_cube_slit_halfway_stays_one_closed_piece_with_both_faces_of_the_slit() {
    let cube = cube();
    for reach in [0.5, 0.25, 0.9] {
        let (plane, window) = horizontal(0.5, reach);
        let slit = slit_checked(&cube, &plane, &window);
        assert_eq!(components(&slit.mesh).len(), 1, "a slit is no separate piece");
        // Each face of the slit is the section's part inside the window: 1 × reach.
        let area = cap_area(&slit);
        assert!((area - 2.0 * reach).abs() < 1e-6, "reach {reach}: slit faces {area}, want {}", 2.0 * reach);
        // Cap vertices short of the tip are on one face of the slit; at y = reach on both.
        let m = &slit.mesh;
        for (t, _) in m.triangles.iter().zip(&slit.cap).filter(|(_, c)| **c) {
            for &v in t {
                let y = m.vertices[v as usize].y as f64;
                let side = slit.side[v as usize];
                if y < reach - 1e-6 && y > 1e-6 {
                    assert_ne!(side, Side::Both, "vertex {v} at y = {y} inside the slit rides on both sides");
                }
                // On the tip, the slit is closed: a vertex riding on one side there (a section
                // point exactly on the window's edge) has one on both at its position.
                if (y - reach).abs() < 1e-6 && side != Side::Both {
                    let x = m.vertices[v as usize];
                    let joined = (0..m.vertices.len()).any(|w| slit.side[w] == Side::Both && m.vertices[w] == x);
                    assert!(joined, "vertex {v} at {x} on the tip rides on one side only");
                }
            }
        }
        // Below's copies lie under the plane's face that looks down... every face of the slit
        // is there twice: once facing up (below's), once facing down (above's).
        let normal_z: Vec<f64> = (m.triangles.iter().zip(&slit.cap))
            .filter(|(_, c)| **c)
            .map(|(t, _)| {
                let [a, b, c] = t.map(|i| m.vertices[i as usize].as_dvec3());
                (b - a).cross(c - a).z * 0.5
            })
            .collect();
        let up: f64 = normal_z.iter().filter(|&&z| z > 0.0).sum();
        let down: f64 = normal_z.iter().filter(|&&z| z < 0.0).sum();
        assert!((up - reach).abs() < 1e-6 && (down + reach).abs() < 1e-6, "up {up}, down {down}");
    }
}

#[test]
fn a_window_over_the_whole_section_is_the_plain_split() {
    let sphere = TriMesh::uv_sphere(1.0, 16, 32);
    let (plane, window) = horizontal(0.3, 5.0);
    let slit = slit_checked(&sphere, &plane, &window);
    let split = split_by_plane(&sphere, &plane, SplitMode::Closed).unwrap();
    let parts = components(&slit.mesh);
    assert_eq!(parts.len(), 2, "a cut through the whole body leaves two pieces");
    let mut volumes: Vec<f64> = parts
        .iter()
        .map(|part| {
            let triangles = part.iter().map(|&t| slit.mesh.triangles[t]).collect();
            TriMesh { vertices: slit.mesh.vertices.clone(), triangles }.signed_volume()
        })
        .collect();
    volumes.sort_by(f64::total_cmp);
    let mut want = [split.below.mesh.signed_volume(), split.above.mesh.signed_volume()];
    want.sort_by(f64::total_cmp);
    for (got, want) in volumes.iter().zip(want) {
        assert!((got / want - 1.0).abs() < 1e-9, "{got} vs {want}");
    }
    assert!(slit.side.iter().all(|&s| s != Side::Both), "nothing joins the two pieces");
}

#[test]
fn a_sphere_slit_part_way_has_faces_the_area_of_the_disc_segment_the_blade_passed() {
    let sphere = TriMesh::uv_sphere(1.0, 48, 96);
    // The section at z = 0 is the 96-gon inscribed in the unit circle: its area is within 0.1 %
    // of the disc's, and so is each segment's for these reaches.
    for reach in [-0.5f64, 0.0, 0.3, 0.8] {
        let (plane, window) = horizontal(0.0, reach);
        let slit = slit_checked(&sphere, &plane, &window);
        assert_eq!(components(&slit.mesh).len(), 1);
        // The same every time (no hashing order leaks out: a snapshot holds it).
        assert_eq!(slit_by_plane(&sphere, &plane, &window, SplitMode::Closed).unwrap().as_ref(), Some(&slit));
        let segment = PI / 2.0 + reach * (1.0 - reach * reach).sqrt() + reach.asin();
        let area = cap_area(&slit) / 2.0;
        assert!((area / segment - 1.0).abs() < 2e-3, "reach {reach}: each face {area}, the segment {segment}");
    }
}

#[test]
fn a_deeper_slit_and_a_crossing_cut_of_a_slit_body_stay_closed() {
    let sphere = TriMesh::uv_sphere(1.0, 24, 48);
    let (plane, window) = horizontal(0.1, 0.2);
    let slit = slit_checked(&sphere, &plane, &window);
    // A cut across the first one, through everything: closed pieces, the volume kept.
    let across = Plane::through(Vec3::new(0.25, 0.0, 0.0), Vec3::X);
    let split = split_by_plane(&slit.mesh, &across, SplitMode::Closed).unwrap();
    for side in [&split.below, &split.above] {
        check_closed(&side.mesh, "side").unwrap();
    }
    let sum = split.below.mesh.signed_volume() + split.above.mesh.signed_volume();
    assert!((sum / sphere.signed_volume() - 1.0).abs() < 1e-6);
    // A second slit on another plane of the slit sphere, part way.
    let (plane2, window2) = horizontal(-0.4, 0.5);
    let again = slit_checked(&slit.mesh, &plane2, &window2);
    assert_eq!(components(&again.mesh).len(), 1);
}

#[test]
fn a_window_missing_the_section_changes_nothing() {
    let (plane, mut window) = horizontal(0.5, -1.0);
    window.v = (0.0, 0.5); // y from −2 to −1.5: short of the cube
    assert!(slit_by_plane(&cube(), &plane, &window, SplitMode::Closed).unwrap().is_none());
    let above = Plane::through(Vec3::new(0.0, 0.0, 3.0), Vec3::Z);
    assert!(slit_by_plane(&cube(), &above, &horizontal(3.0, 1.0).1, SplitMode::Closed).unwrap().is_none());
}

#[test]
fn a_blades_steps_merge_into_one_window_and_other_cuts_do_not() {
    let (_, first) = horizontal(0.5, 0.0);
    // The next step: the edge moved on by 0.25, the window starting where it was.
    let step = Window { origin: first.origin + DVec3::Y * 1.75, v: (0.0, 0.5), ..first };
    let merged = first.merged(&step).expect("a blade's next step continues its window");
    assert!((merged.v.0 - 0.0).abs() < 1e-12 && (merged.v.1 - 2.25).abs() < 1e-12, "{:?}", merged.v);
    let tilted = Window { edge: DVec3::new(1.0, 0.0, 0.1).normalize(), ..step };
    assert!(first.merged(&tilted).is_none(), "another plane is another cut");
    let higher = Window { origin: step.origin + DVec3::Z * 0.1, ..step };
    assert!(first.merged(&higher).is_none(), "a parallel plane is another cut");
    let apart = Window { origin: first.origin + DVec3::Y * 3.0, ..step };
    assert!(first.merged(&apart).is_none(), "a window that does not touch is another cut");
}

/// An open sheet: the square x, z in [0, 1] at y = 0.3, `n` × `n` quads of two triangles, every
/// other triangle wound the other way (an open mesh need not be consistently wound).
fn sheet(n: u32) -> TriMesh {
    let at = |i: u32, k: u32| Vec3::new(i as f32 / n as f32, 0.3, k as f32 / n as f32);
    let vertices = (0..=n).flat_map(|k| (0..=n).map(move |i| at(i, k))).collect();
    let id = |i: u32, k: u32| k * (n + 1) + i;
    let mut triangles = Vec::new();
    for k in 0..n {
        for i in 0..n {
            triangles.push([id(i, k), id(i + 1, k), id(i + 1, k + 1)]);
            triangles.push([id(i, k), id(i, k + 1), id(i + 1, k + 1)]); // the other way round
        }
    }
    TriMesh { vertices, triangles }
}

fn area(mesh: &TriMesh, triangles: impl Iterator<Item = [u32; 3]>) -> f64 {
    let x = |v: u32| mesh.vertices[v as usize].as_dvec3();
    triangles.map(|[a, b, c]| (x(b) - x(a)).cross(x(c) - x(a)).length() / 2.0).sum()
}

/// The sheet slit along z = 0.45 by a blade along y whose window spans x in `from` .. `to`:
/// no cut faces (an open sheet has no inside), the area kept, every new vertex on the plane, the
/// slit's two lips (edges in one triangle, on the plane) each exactly as long as the blade went
/// across the sheet, every triangle's vertices riding on its own side, and the pieces by index.
fn slit_sheet(from: f64, to: f64) -> (Slit, Vec<f64>) {
    let mesh = sheet(7);
    let plane = Plane::through(Vec3::new(0.0, 0.0, 0.45), Vec3::Z);
    let window = Window {
        origin: DVec3::new(-2.0, -2.0, 0.45),
        edge: DVec3::Y,
        along: DVec3::X,
        length: 4.0,
        v: (from + 2.0, to + 2.0),
    };
    assert!(slit_by_plane(&mesh, &plane, &window, SplitMode::Closed).is_err(), "the closed slit refuses an open mesh");
    let slit = slit_by_plane(&mesh, &plane, &window, SplitMode::Open).unwrap().expect("the window meets the section");
    let m = &slit.mesh;
    assert!(!slit.cap.contains(&true), "an open mesh gets no cut faces");
    let whole = area(&mesh, mesh.triangles.iter().copied());
    assert!((area(m, m.triangles.iter().copied()) - whole).abs() < 1e-6, "the area changed");
    for (v, (x, origin)) in m.vertices.iter().zip(&slit.origins).enumerate() {
        if !matches!(origin, SlitOrigin::Source(_)) {
            assert!((x.z - 0.45).abs() < 1e-6, "new vertex {v} at {x} is off the plane");
        }
    }
    let mut count = std::collections::HashMap::new();
    for t in &m.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let lips: f64 = (count.iter())
        .filter(|&(&(a, b), &c)| c == 1 && [a, b].iter().all(|&v| (m.vertices[v as usize].z - 0.45).abs() < 1e-6))
        .map(|(&(a, b), _)| m.vertices[a as usize].distance(m.vertices[b as usize]) as f64)
        .sum();
    let across = to.min(1.0) - from.max(0.0);
    assert!((lips - 2.0 * across).abs() < 1e-5, "the lips are {lips} long, not 2 × {across}");
    for t in &m.triangles {
        let below = t.iter().map(|&v| m.vertices[v as usize].z).sum::<f32>() / 3.0 < 0.45;
        let wrong = if below { Side::Above } else { Side::Below };
        assert!(t.iter().all(|&v| slit.side[v as usize] != wrong), "triangle {t:?} rides on the other side");
    }
    let mut pieces: Vec<f64> = components(m).iter().map(|p| area(m, p.iter().map(|&t| m.triangles[t]))).collect();
    pieces.sort_by(f64::total_cmp);
    (slit, pieces)
}

#[test]
fn an_open_sheet_is_slit_as_far_as_the_blade_went_and_in_two_when_it_went_through() {
    let (_, partial) = slit_sheet(-2.0, 0.6);
    assert_eq!(partial.len(), 1, "slit part way, the sheet is still one piece");
    // A stab narrower than one triangle (the section has points at x = 0.021 and 0.143).
    let (_, stab) = slit_sheet(0.05, 0.08);
    assert_eq!(stab.len(), 1, "a stab leaves one piece");
    let (_, through) = slit_sheet(-2.0, 3.0);
    assert_eq!(through.len(), 2, "slit all the way, two pieces");
    assert!((through[0] - 0.45).abs() < 1e-6 && (through[1] - 0.55).abs() < 1e-6, "{through:?}");
}

/// A blade narrower than a triangle of the surface, stabbed in: its window's two side lines
/// cross one section edge of the cube (the face y = 0 has no vertex between x = 0 and 0.5 at
/// z = 0.5), so that edge enters and leaves the window between its ends. The slit still closes
/// (each lip gets its own vertex between the crossings) and its faces are the window's part of
/// the section exactly: 2 × 0.2 × 0.3 m².
#[test]
fn a_blade_narrower_than_a_triangle_slits_the_cube_closed() {
    let plane = Plane::through(Vec3::new(0.0, 0.0, 0.5), Vec3::Z);
    let window =
        Window { origin: DVec3::new(0.2, -1.0, 0.5), edge: DVec3::X, along: DVec3::Y, length: 0.2, v: (0.0, 1.3) };
    let slit = slit_checked(&cube(), &plane, &window);
    let area = cap_area(&slit);
    assert!((area - 2.0 * 0.2 * 0.3).abs() < 1e-6, "slit faces of {area} m²");
    assert_eq!(components(&slit.mesh).len(), 1);
}
