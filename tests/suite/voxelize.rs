//! Voxelizing meshes: the volume of a sphere and a torus, every link checked against the
//! analytic shape, and the defects real files have (holes, flipped triangles, unwelded
//! vertices, open seams) leaving the lattice (almost) as the closed mesh's.

use glam::{IVec3, Vec3};
use springcut::lattice::{OFFSETS, SLOTS};
use springcut::mesh::{TriMesh, Voxelization, voxelize};
use std::collections::BTreeSet;
use std::f64::consts::PI;

/// World position of every particle, by local index: bbox min + (c + ½)·p.
fn positions(mesh: &TriMesh, v: &Voxelization) -> Vec<Vec3> {
    let lo = mesh.bounds().0;
    (0..v.particles()).map(|i| lo + (v.lattice.coord(i).as_vec3() + 0.5) * v.spacing).collect()
}

/// Every intact link as (end, end) world positions.
fn links(mesh: &TriMesh, v: &Voxelization) -> Vec<(Vec3, Vec3)> {
    let x = positions(mesh, v);
    let masks = v.lattice.full_masks();
    let mut out = Vec::new();
    for i in 0..v.particles() {
        for k in (0..SLOTS).filter(|k| masks[i] & (1 << k) != 0) {
            let d = v.lattice.coord(i) + IVec3::from_array(OFFSETS[k]);
            let j = v.lattice.find(d).expect("an intact link's neighbour is a particle");
            out.push((x[i], x[j]));
        }
    }
    out
}

fn coords(v: &Voxelization) -> BTreeSet<[i32; 3]> {
    (0..v.particles()).map(|i| v.lattice.coord(i).to_array()).collect()
}

#[test]
fn a_sphere_of_radius_10p_holds_its_volume_and_every_link_is_inside() {
    let (r, p) = (1.0f32, 0.1f32);
    let mesh = TriMesh::uv_sphere(r, 64, 128);
    let v = voxelize(&mesh, p, "sphere").unwrap();
    let exact = 4.0 / 3.0 * PI * (r as f64).powi(3);
    assert!((v.voxel_volume / exact - 1.0).abs() < 0.03, "{v}");
    assert!((v.volume_ratio() - 1.0).abs() < 0.03, "{v}");
    // The polyhedron is inscribed: inside it is inside the sphere; deeper than its largest
    // sagitta (r(1 − cos π/64) < 1.3e-3 r) inside the sphere is inside it.
    let inside = |x: Vec3, margin: f32| x.length() < r - margin;
    let x = positions(&mesh, &v);
    assert!(x.iter().all(|&x| inside(x, 0.0)));
    let box_points = v.lattice.dims.iter().product::<u32>() as usize;
    let lo = mesh.bounds().0;
    let deep = (0..box_points)
        .map(|n| {
            let [nx, ny, _] = v.lattice.dims.map(|d| d as usize);
            IVec3::new((n % nx) as i32, ((n / nx) % ny) as i32, (n / (nx * ny)) as i32)
        })
        .filter(|c| inside(lo + (c.as_vec3() + 0.5) * p, 2e-3))
        .count();
    let shallow = x.iter().filter(|&&x| inside(x, 2e-3)).count();
    assert_eq!(deep, shallow, "every point deeper than the sagitta is a particle");
    let links = links(&mesh, &v);
    assert_eq!(links.len(), 2 * v.springs);
    assert!(links.iter().all(|&(a, b)| inside(a, 0.0) && inside(b, 0.0) && inside((a + b) / 2.0, 0.0)));
}

#[test]
fn a_torus_holds_its_volume_and_no_link_crosses_its_hole() {
    // The hole's radius R − r is half a spacing: a bend link along x at y = ±p/2 would join the
    // two sides across it, but its midpoint is in the hole.
    let (big, small, p) = (1.05f32, 1.0f32, 0.1f32);
    let mesh = TriMesh::torus(big, small, 192, 96);
    let v = voxelize(&mesh, p, "torus").unwrap();
    let exact = 2.0 * PI * PI * big as f64 * (small as f64).powi(2);
    assert!((v.voxel_volume / exact - 1.0).abs() < 0.03, "{v} against {exact}");
    // Tolerance: the polyhedron's chords around the hole bulge out of it by at most ρ(1 − cos π/192) < 1.5e-4.
    let inside = |x: Vec3| {
        let rho = (x.x * x.x + x.z * x.z).sqrt();
        (rho - big).powi(2) + x.y * x.y < (small + 1e-3).powi(2)
    };
    let links = links(&mesh, &v);
    for &(a, b) in &links {
        assert!(inside(a) && inside(b) && inside((a + b) / 2.0), "link {a} – {b}");
        // Across the hole: ends on opposite sides of the axis.
        let (pa, pb) = (a.x.atan2(a.z), b.x.atan2(b.z));
        let turn = (pa - pb).abs().min(std::f32::consts::TAU - (pa - pb).abs());
        assert!(turn < 2.0, "link {a} – {b} turns {turn} rad about the axis: it crosses the hole");
    }
    // And such links would exist without the midpoint rule: particles face each other across it.
    let x = positions(&mesh, &v);
    let near_axis = x.iter().filter(|x| x.x.abs() < 0.11 && x.z.abs() < 0.01 && x.y.abs() < 0.06).count();
    assert!(near_axis >= 4, "{near_axis} particles beside the hole");
}

fn sphere() -> TriMesh {
    TriMesh::uv_sphere(1.0, 48, 96)
}

#[test]
fn flipped_and_unwelded_meshes_give_the_closed_meshes_lattice() {
    let mesh = sphere();
    let closed = voxelize(&mesh, 0.1, "closed").unwrap();
    let mut flipped = mesh.clone();
    for t in flipped.triangles.iter_mut().step_by(3) {
        t.swap(1, 2);
    }
    assert!(!flipped.summary().is_consistently_wound());
    assert_eq!(voxelize(&flipped, 0.1, "flipped").unwrap().lattice, closed.lattice);
    let loose = TriMesh {
        vertices: mesh.triangles.iter().flat_map(|t| t.map(|i| mesh.vertices[i as usize])).collect(),
        triangles: (0..mesh.triangles.len() as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect(),
    };
    assert_eq!(voxelize(&loose, 0.1, "unwelded").unwrap().lattice, closed.lattice);
}

/// Particles in one lattice and not the other, over the closed one's count.
fn difference(a: &Voxelization, b: &Voxelization) -> (usize, usize) {
    (coords(a).symmetric_difference(&coords(b)).count(), a.particles())
}

#[test]
fn a_small_hole_or_an_open_seam_changes_almost_nothing() {
    let mesh = sphere();
    let closed = voxelize(&mesh, 0.1, "closed").unwrap();
    // A hole: four triangles of one quad row removed, off the axes.
    let mut holed = mesh.clone();
    let row = 96 * 2 + 2 * 96 * 20; // the band at latitude ring 21
    holed.triangles.drain(row + 10..row + 14);
    let s = holed.summary();
    assert!(!s.is_closed() && s.open_edges >= 6, "{s}");
    let (d, n) = difference(&voxelize(&holed, 0.1, "holed").unwrap(), &closed);
    assert!(d * 1000 <= n, "{d} of {n} particles differ");
    // An open seam: along one meridian the triangles on one side use copies of its vertices
    // pulled in by 0.2 % of the radius, leaving a sliver of a gap.
    let mut seam = mesh.clone();
    let segments = 96u32;
    let column = |v: u32| (v >= 1 && (v as usize) < mesh.vertices.len() - 1).then(|| (v - 1) % segments);
    for t in seam.triangles.iter_mut() {
        if t.iter().any(|&v| column(v) == Some(segments - 1)) {
            for v in t.iter_mut().filter(|v| column(**v) == Some(0)) {
                seam.vertices.push(mesh.vertices[*v as usize] * 0.998);
                *v = seam.vertices.len() as u32 - 1;
            }
        }
    }
    let s = seam.summary();
    assert!(!s.is_closed() && s.open_edges >= 2 * 46, "{s}");
    let (d, n) = difference(&voxelize(&seam, 0.1, "seam").unwrap(), &closed);
    assert!(d * 1000 <= n, "{d} of {n} particles differ");
}

#[test]
fn twenty_thousand_triangles_at_forty_points_across() {
    // Measures (prints) the voxelizer's speed; asserts only what it made.
    let mesh = TriMesh::uv_sphere(1.0, 100, 100);
    assert!(mesh.triangles.len() >= 19_800);
    let start = std::time::Instant::now();
    let v = voxelize(&mesh, 2.0 / 40.0, "sphere").unwrap();
    eprintln!("{} triangles, {v}: {:.3} s", mesh.triangles.len(), start.elapsed().as_secs_f64());
    assert!((v.volume_ratio() - 1.0).abs() < 0.03, "{v}");
}
