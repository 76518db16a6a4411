//! Triangle meshes as bodies: the mesh itself ([`TriMesh`]), its voxelization into a sparse
//! lattice ([`voxelize`]) and primitives the project ships and tests with.
//!
//! A mesh body's particles are the lattice points inside the closed mesh, at the centres of the
//! voxels of spacing p that tile its bounding box from its minimum corner (point `c` at
//! `min + (c + ½)·p`), so N·p³ is the voxelized volume. A link joins two inside particles only
//! when its midpoint is inside too, so thin gaps and concave parts stay apart.

mod read;
mod voxelize;

pub use voxelize::{Voxelization, voxelize};

/// Triangles from which reading and voxelizing a mesh report progress to [`on_progress`]'s hook.
pub const PROGRESS_TRIANGLES: usize = 500_000;

static PROGRESS: std::sync::OnceLock<fn(&str)> = std::sync::OnceLock::new();

/// Installs the hook that hears how reading and voxelizing a big mesh (from
/// [`PROGRESS_TRIANGLES`]) goes, a line at each stage (the command line prints them on stderr).
/// The first hook installed stays.
pub fn on_progress(hook: fn(&str)) {
    let _ = PROGRESS.set(hook);
}

/// Tells the hook `message` where the mesh has `triangles`, enough to be worth it.
pub(crate) fn progress(triangles: usize, message: impl FnOnce() -> String) {
    if triangles >= PROGRESS_TRIANGLES
        && let Some(hook) = PROGRESS.get()
    {
        hook(&message());
    }
}

use crate::error::Error;
use glam::{DVec3, Vec3};

/// A triangle mesh: vertices and triangles as vertex indices. Orientation is not relied on.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriMesh {
    /// Vertex positions.
    pub vertices: Vec<Vec3>,
    /// Triangles, each three indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// A mesh from vertices and triangles, checked: at least one triangle, every index in
    /// range, every coordinate finite. `what` names the mesh in errors (a file name, `mesh`).
    pub fn new(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>, what: &str) -> Result<Self, Error> {
        let bad = |message: String| Err(Error::Mesh { mesh: what.to_string(), message });
        if triangles.is_empty() {
            return bad("has no triangles; export the surface as triangles (not points or lines)".into());
        }
        if let Some(v) = vertices.iter().position(|v| !v.is_finite()) {
            return bad(format!("vertex {v} is not finite ({}); fix or remove it in the modelling tool", vertices[v]));
        }
        if let Some((t, tri)) =
            triangles.iter().enumerate().find(|(_, t)| t.iter().any(|&i| i as usize >= vertices.len()))
        {
            return bad(format!("triangle {t} uses vertex {:?}, but the mesh has {} vertices", tri, vertices.len()));
        }
        Ok(Self { vertices, triangles })
    }

    /// Reads a mesh file, by its extension: `.obj`, `.stl`, `.ply`, `.gltf`, `.glb`. A missing
    /// or unreadable file is [`Error::Io`]; a file that does not parse, holds no triangles, a
    /// non-finite coordinate or an index out of range is [`Error::Mesh`] naming it.
    pub fn read(path: &std::path::Path) -> Result<Self, Error> {
        read::read(path)
    }

    /// The mesh with vertices at the same position merged into the first of them (an STL, or
    /// any unwelded export, repeats each vertex for every triangle that uses it). Triangles keep
    /// their order and winding; vertices keep the order of their first occurrence.
    pub fn welded(&self) -> TriMesh {
        let mut first = std::collections::HashMap::with_capacity(self.vertices.len());
        let mut vertices = Vec::new();
        // `+ 0.0` makes -0 and +0 one key.
        let remap: Vec<u32> = (self.vertices.iter())
            .map(|&v| {
                *first.entry((v + Vec3::ZERO).to_array().map(f32::to_bits)).or_insert_with(|| {
                    vertices.push(v);
                    vertices.len() as u32 - 1
                })
            })
            .collect();
        let triangles = self.triangles.iter().map(|t| t.map(|i| remap[i as usize])).collect();
        TriMesh { vertices, triangles }
    }

    /// The mesh without its repeated triangles (those on the same three positions as an earlier
    /// one, either winding: an export that wrote a face twice, or a double-sided one), the
    /// first of each kept, and how many went ([`RepeatedFaces`]). A repeated face would be
    /// crossed twice by every ray through it, and voxelizing counts crossings.
    pub fn without_repeated_faces(&self) -> (TriMesh, RepeatedFaces) {
        let welded = self.welded();
        let mut seen = std::collections::HashMap::with_capacity(self.triangles.len());
        let mut dropped = RepeatedFaces::default();
        let mut triangles = Vec::with_capacity(self.triangles.len());
        for (t, w) in self.triangles.iter().zip(&welded.triangles) {
            let mut key = *w;
            key.sort_unstable();
            // The winding: whether the corners run in the sorted key's cyclic order.
            let turn = (0..3).any(|k| [w[k], w[(k + 1) % 3], w[(k + 2) % 3]] == key);
            match seen.get(&key).copied() {
                _ if key[0] == key[1] || key[1] == key[2] => triangles.push(*t),
                Some(first) if first == turn => dropped.same += 1,
                Some(_) => dropped.opposite += 1,
                None => {
                    seen.insert(key, turn);
                    triangles.push(*t);
                }
            }
        }
        (TriMesh { vertices: self.vertices.clone(), triangles }, dropped)
    }

    /// What the mesh is made of and how closed it is, counted on the welded mesh (so an
    /// unwelded STL reads as the surface it describes).
    pub fn summary(&self) -> MeshSummary {
        let welded = self.welded();
        // Per undirected edge: how many triangles use it, and the balance of their directions
        // (+1 for lo → hi, −1 for hi → lo): a consistently wound closed edge has balance 0.
        let mut edges: std::collections::HashMap<(u32, u32), (u32, i32)> = std::collections::HashMap::new();
        let mut degenerate = 0;
        for t in &welded.triangles {
            if t[0] == t[1] || t[1] == t[2] || t[2] == t[0] {
                degenerate += 1;
                continue;
            }
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let e = edges.entry((a.min(b), a.max(b))).or_default();
                e.0 += 1;
                e.1 += if a < b { 1 } else { -1 };
            }
        }
        let open_edges = edges.values().filter(|e| e.0 == 1).count();
        let non_manifold_edges = edges.values().filter(|e| e.0 > 2).count();
        let misoriented_edges = edges.values().filter(|e| e.0 == 2 && e.1 != 0).count();
        MeshSummary {
            vertices: self.vertices.len(),
            welded_vertices: welded.vertices.len(),
            triangles: self.triangles.len(),
            degenerate_triangles: degenerate,
            edges: edges.len(),
            open_edges,
            non_manifold_edges,
            misoriented_edges,
            volume: welded.signed_volume().abs(),
        }
    }

    /// The mesh as Wavefront OBJ text: `comment` lines first (each prefixed `# `), then the
    /// vertices at `decimals` decimals and the triangles (1-based).
    pub fn to_obj(&self, comment: &str, decimals: usize) -> String {
        use std::fmt::Write as _;
        let mut s: String = comment.lines().map(|l| format!("# {l}\n")).collect();
        for v in &self.vertices {
            let _ = writeln!(s, "v {:.*} {:.*} {:.*}", decimals, v.x, decimals, v.y, decimals, v.z);
        }
        for t in &self.triangles {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s
    }

    /// Minimum and maximum corner of the bounding box of the vertices the triangles use.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let used = self.triangles.iter().flatten().map(|&i| self.vertices[i as usize]);
        used.fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
    }

    /// The mesh scaled by `scale` about the origin, then moved so its bounding box's minimum
    /// corner is at `min`.
    pub fn placed(&self, scale: f32, min: Vec3) -> TriMesh {
        let (lo, _) = self.bounds();
        let vertices = self.vertices.iter().map(|&v| (v - lo) * scale + min).collect();
        TriMesh { vertices, triangles: self.triangles.clone() }
    }

    /// The enclosed volume by the divergence theorem, in f64, as the sum of the triangles'
    /// signed tetrahedra from the box centre; its magnitude when the winding is consistent.
    pub fn signed_volume(&self) -> f64 {
        let (lo, hi) = self.bounds();
        let o = ((lo + hi) * 0.5).as_dvec3();
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize].as_dvec3() - o);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// The unit cube [0, 1]³: 12 outward triangles on its 8 corners, closed by index.
    pub fn unit_cube() -> TriMesh {
        let corner = |i: u32| Vec3::new((i & 1) as f32, (i >> 1 & 1) as f32, (i >> 2 & 1) as f32);
        // Each face's four corners in cyclic order, turned outward by its normal's sign.
        let faces = [[0, 2, 6, 4], [1, 3, 7, 5], [0, 1, 5, 4], [2, 3, 7, 6], [0, 1, 3, 2], [4, 5, 7, 6]];
        let mut triangles = Vec::new();
        for f in faces {
            let [a, b, c, d] = f.map(corner);
            let outward = (a + b + c + d) / 4.0 - Vec3::splat(0.5);
            let q = if (b - a).cross(c - a).dot(outward) > 0.0 { f } else { [f[3], f[2], f[1], f[0]] };
            triangles.push([q[0], q[1], q[2]]);
            triangles.push([q[0], q[2], q[3]]);
        }
        TriMesh { vertices: (0..8).map(corner).collect(), triangles }
    }

    /// A UV sphere of radius `r` centred on the origin, `rings` ≥ 2 latitude bands and
    /// `segments` ≥ 3 longitudes, closed and outward-wound.
    pub fn uv_sphere(r: f32, rings: u32, segments: u32) -> TriMesh {
        let (rings, segments) = (rings.max(2), segments.max(3));
        let mut vertices = vec![Vec3::new(0.0, r, 0.0)];
        for i in 1..rings {
            let theta = std::f64::consts::PI * i as f64 / rings as f64;
            for j in 0..segments {
                let phi = std::f64::consts::TAU * j as f64 / segments as f64;
                let d = DVec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
                vertices.push((d * r as f64).as_vec3());
            }
        }
        vertices.push(Vec3::new(0.0, -r, 0.0));
        let bottom = vertices.len() as u32 - 1;
        let ring = |i: u32, j: u32| 1 + (i - 1) * segments + j % segments;
        let mut triangles = Vec::new();
        for j in 0..segments {
            triangles.push([0, ring(1, j + 1), ring(1, j)]);
            triangles.push([bottom, ring(rings - 1, j), ring(rings - 1, j + 1)]);
        }
        for i in 1..rings - 1 {
            for j in 0..segments {
                let (a, b, c, d) = (ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1));
                triangles.push([a, b, d]);
                triangles.push([a, d, c]);
            }
        }
        TriMesh { vertices, triangles }
    }

    /// A torus around the y axis centred on the origin: tube centre radius `major`, tube radius
    /// `minor`, `around` × `tube` quads, closed and outward-wound.
    pub fn torus(major: f32, minor: f32, around: u32, tube: u32) -> TriMesh {
        let (around, tube) = (around.max(3), tube.max(3));
        let mut vertices = Vec::new();
        for i in 0..around {
            let phi = std::f64::consts::TAU * i as f64 / around as f64;
            for j in 0..tube {
                let theta = std::f64::consts::TAU * j as f64 / tube as f64;
                let rho = major as f64 + minor as f64 * theta.cos();
                vertices.push(DVec3::new(rho * phi.cos(), minor as f64 * theta.sin(), rho * phi.sin()).as_vec3());
            }
        }
        let at = |i: u32, j: u32| (i % around) * tube + j % tube;
        let mut triangles = Vec::new();
        for i in 0..around {
            for j in 0..tube {
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
                triangles.push([a, c, d]);
                triangles.push([a, d, b]);
            }
        }
        TriMesh { vertices, triangles }
    }
}

/// The triangles [`TriMesh::without_repeated_faces`] dropped: repeats of an earlier triangle
/// on the same three positions.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RepeatedFaces {
    /// Wound as the first (an exact duplicate).
    pub same: usize,
    /// Wound the other way (a double-sided face).
    pub opposite: usize,
}

impl RepeatedFaces {
    /// Triangles dropped.
    pub fn total(&self) -> usize {
        self.same + self.opposite
    }
}

/// What a mesh is made of ([`TriMesh::summary`]): its size, how much of it is open, whether
/// its winding is consistent. An open mesh still voxelizes (the three-axis vote outvotes rays
/// through a small hole); callers warn with [`MeshSummary::open_share`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MeshSummary {
    /// Vertices as stored.
    pub vertices: usize,
    /// Distinct vertex positions (after [`TriMesh::welded`]).
    pub welded_vertices: usize,
    /// Triangles.
    pub triangles: usize,
    /// Triangles with two corners at one position (left out of the edge counts).
    pub degenerate_triangles: usize,
    /// Distinct edges between welded vertices.
    pub edges: usize,
    /// Edges used by exactly one triangle: the rims of holes and open seams.
    pub open_edges: usize,
    /// Edges used by three or more triangles.
    pub non_manifold_edges: usize,
    /// Edges whose two triangles run them the same way round (one of them is flipped).
    pub misoriented_edges: usize,
    /// The enclosed volume's magnitude (divergence theorem); only meaningful when closed.
    pub volume: f64,
}

impl MeshSummary {
    /// Every edge used by exactly two triangles.
    pub fn is_closed(&self) -> bool {
        self.open_edges == 0 && self.non_manifold_edges == 0
    }

    /// Every shared edge run in opposite directions by its two triangles (all outward or all
    /// inward).
    pub fn is_consistently_wound(&self) -> bool {
        self.misoriented_edges == 0
    }

    /// The share of edges that are open, 0 for a closed mesh.
    pub fn open_share(&self) -> f64 {
        if self.edges == 0 { 0.0 } else { self.open_edges as f64 / self.edges as f64 }
    }
}

impl MeshSummary {
    /// The summary as [`Display`](std::fmt::Display) words it, the volume in `unit` (`m³` for
    /// a body's mesh, scaled; the display says cubed units of the file).
    pub fn describe(&self, unit: &str) -> String {
        use std::fmt::Write as _;
        let mut f =
            format!("{} vertices ({} distinct), {} triangles", self.vertices, self.welded_vertices, self.triangles);
        if self.is_closed() {
            let _ = write!(f, ", closed, volume {:.4e} {unit}", self.volume);
        } else {
            let _ = write!(
                f,
                ", open: {} of {} edges ({:.1} %) open",
                self.open_edges,
                self.edges,
                100.0 * self.open_share()
            );
            if self.non_manifold_edges > 0 {
                let _ = write!(f, ", {} non-manifold", self.non_manifold_edges);
            }
        }
        if !self.is_consistently_wound() {
            let _ = write!(f, ", winding inconsistent at {} edges", self.misoriented_edges);
        }
        f
    }
}

impl std::fmt::Display for MeshSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.describe("(cubed units of the file)"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_enclose_their_analytic_volumes() {
        // A fine polyhedron is slightly smaller than the smooth shape: within 0.5 % at this size.
        let sphere = TriMesh::uv_sphere(1.0, 96, 192);
        let exact = 4.0 / 3.0 * std::f64::consts::PI;
        assert!((sphere.signed_volume() / exact - 1.0).abs() < 5e-3, "sphere {}", sphere.signed_volume());
        let torus = TriMesh::torus(2.0, 0.5, 192, 96);
        let exact = 2.0 * std::f64::consts::PI.powi(2) * 2.0 * 0.25;
        assert!((torus.signed_volume() / exact - 1.0).abs() < 5e-3, "torus {}", torus.signed_volume());
    }

    #[test]
    fn the_summary_counts_holes_and_flipped_triangles() {
        let sphere = TriMesh::uv_sphere(1.0, 8, 12);
        let s = sphere.summary();
        assert!(s.is_closed() && s.is_consistently_wound(), "{s}");
        // Euler: a closed genus-0 mesh has E = 3T/2 and V − E + T = 2.
        assert_eq!((s.edges, s.welded_vertices as i64 - s.edges as i64 + s.triangles as i64), (3 * s.triangles / 2, 2));
        let mut holed = sphere.clone();
        holed.triangles.remove(30);
        let s = holed.summary();
        assert_eq!((s.open_edges, s.is_closed()), (3, false), "{s}");
        assert!(s.to_string().contains("3 of"), "{s}");
        let mut flipped = sphere.clone();
        flipped.triangles[30].swap(0, 1);
        let s = flipped.summary();
        assert_eq!((s.open_edges, s.misoriented_edges), (0, 3), "{s}");
        // Unwelded: every triangle its own corners, the same surface once welded.
        let loose = TriMesh {
            vertices: sphere.triangles.iter().flat_map(|t| t.map(|i| sphere.vertices[i as usize])).collect(),
            triangles: (0..sphere.triangles.len() as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect(),
        };
        let s = loose.summary();
        assert!(s.is_closed() && s.welded_vertices == sphere.vertices.len(), "{s}");
        let (w, corners) = (loose.welded(), |m: &TriMesh, t: &[u32; 3]| t.map(|i| m.vertices[i as usize]));
        assert!(w.triangles.iter().zip(&sphere.triangles).all(|(a, b)| corners(&w, a) == corners(&sphere, b)));
    }

    #[test]
    fn a_bad_mesh_is_refused_naming_it() {
        let e = TriMesh::new(vec![Vec3::ZERO; 3], vec![], "a.obj").unwrap_err().to_string();
        assert!(e.contains("a.obj") && e.contains("no triangles"), "{e}");
        let e = TriMesh::new(vec![Vec3::ZERO, Vec3::NAN, Vec3::X], vec![[0, 1, 2]], "b.stl").unwrap_err().to_string();
        assert!(e.contains("b.stl") && e.contains("vertex 1"), "{e}");
        let e = TriMesh::new(vec![Vec3::ZERO; 3], vec![[0, 1, 3]], "c.ply").unwrap_err().to_string();
        assert!(e.contains("c.ply") && e.contains("triangle 0"), "{e}");
    }
}
