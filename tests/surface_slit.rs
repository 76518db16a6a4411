//! Partial cuts (`springcut::surface::slit`): a closed mesh slit along a plane inside the
//! rectangle a blade swept stays closed and outward-wound by index, encloses the same volume (a
//! slit has none), its faces are on the plane covering exactly the section inside the window
//! (areas against the analytic ones), its vertices on the slit's two faces ride on their own
//! side, and a window holding the whole section is the plain split.

use glam::{DVec3, Vec3};
use springcut::mesh::TriMesh;
use springcut::surface::slit::{Side, Slit, Window, slit_by_plane};
use springcut::surface::{Plane, check_closed, components, split_by_plane};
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
    let slit = slit_by_plane(mesh, plane, window).unwrap().expect("the window meets the section");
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
    let split = split_by_plane(&sphere, &plane).unwrap();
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
        assert_eq!(slit_by_plane(&sphere, &plane, &window).unwrap().as_ref(), Some(&slit));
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
    let split = split_by_plane(&slit.mesh, &across).unwrap();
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
    assert!(slit_by_plane(&cube(), &plane, &window).unwrap().is_none());
    let above = Plane::through(Vec3::new(0.0, 0.0, 3.0), Vec3::Z);
    assert!(slit_by_plane(&cube(), &above, &horizontal(3.0, 1.0).1).unwrap().is_none());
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
