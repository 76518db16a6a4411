//! Smooth shading with creases: which triangle corners share a normal ([`Shading`]), and those
//! normals as area-weighted sums over each shaded vertex's fan of triangles
//! ([`Shading::normals`], the CPU twin of `shaders/surface_normals.wgsl`).
//!
//! Two triangles meeting along an edge are shaded smoothly across it when their faces are
//! within [`CREASE_DEGREES`] of each other and neither or both are cut faces; elsewhere the edge
//! is a crease and each side keeps its own vertices. A sphere comes out smooth, a cuboid's or a
//! prism's edges and the rim of every cut face stay sharp. The groups are decided once per
//! surface (at the shape it has then); the normals are recomputed as it deforms.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::mesh::TriMesh;

/// Faces meeting at a sharper angle than this (between their normals) keep their own normals.
pub const CREASE_DEGREES: f64 = 40.0;

/// Marks the first entry of an arc in [`Fans::entries`]: where the sum starts afresh.
pub const ARC_START: u32 = 0x8000_0000;

/// A surface's shaded vertices: per triangle corner the shaded vertex it uses, and per shaded
/// vertex its mesh vertex. Corners of one mesh vertex share a shaded vertex where the faces
/// around it join smoothly.
#[derive(Debug, Clone, PartialEq)]
pub struct Shading {
    /// Per triangle, the shaded vertex of each corner (same order as the mesh's corners).
    pub corners: Vec<[u32; 3]>,
    /// Per shaded vertex, the mesh vertex it is a copy of.
    pub vertex: Vec<u32>,
    /// Per shaded vertex, the triangles around it as arcs of consecutive corners.
    pub fans: Fans,
}

/// Per shaded vertex, the far corners of its triangles in fan order: `entries[rows[s]..rows[s +
/// 1]]` is one or more arcs, each opened by an entry with [`ARC_START`] set; consecutive entries
/// `a, b` of an arc are the triangle (s, a, b), counter-clockwise. A closed fan of n triangles
/// is one arc of n + 1 entries (its first repeated last).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Fans {
    /// Per shaded vertex its first entry, and one past the last entry at the end.
    pub rows: Vec<u32>,
    /// Shaded vertices, arcs opened by [`ARC_START`].
    pub entries: Vec<u32>,
}

/// Union-find over triangle corners.
struct Groups(Vec<u32>);

impl Groups {
    fn root(&mut self, mut c: u32) -> u32 {
        while self.0[c as usize] != c {
            let up = self.0[self.0[c as usize] as usize];
            self.0[c as usize] = up;
            c = up;
        }
        c
    }

    fn join(&mut self, a: u32, b: u32) {
        let (a, b) = (self.root(a), self.root(b));
        // The smaller corner is the root: groups are numbered by their first corner.
        let (lo, hi) = (a.min(b), a.max(b));
        self.0[hi as usize] = lo;
    }
}

/// The drawn vertices flat shading needs: per triangle corner its drawn vertex, and per drawn
/// vertex its mesh vertex, a vertex split only where it is on cut and uncut faces (so cut faces
/// get their own colour). Linear in the corners, no sorting: what the renderer uploads at every
/// blade step unless the view is smooth.
pub fn split_at_cut_rims(triangles: &[[u32; 3]], cut: &[bool], vertex_count: usize) -> (Vec<[u32; 3]>, Vec<u32>) {
    let mut number = vec![[u32::MAX; 2]; vertex_count];
    let mut vertex = Vec::with_capacity(vertex_count);
    let corners = (triangles.iter().zip(cut))
        .map(|(t, &c)| {
            t.map(|v| {
                let slot = &mut number[v as usize][c as usize];
                if *slot == u32::MAX {
                    *slot = vertex.len() as u32;
                    vertex.push(v);
                }
                *slot
            })
        })
        .collect();
    (corners, vertex)
}

impl Shading {
    /// The shading of `mesh`, whose triangles `cut` marks as cut faces.
    pub fn of(mesh: &TriMesh, cut: &[bool]) -> Shading {
        let tris = &mesh.triangles;
        let faces: Vec<DVec3> = tris
            .par_iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices[i as usize].as_dvec3());
                let face = (b - a).cross(c - a);
                let longest = (b - a).length_squared().max((c - b).length_squared()).max((a - c).length_squared());
                // A sliver (a split touching a corner) has no direction to join by.
                if face.length() > 1e-8 * longest { face.normalize() } else { DVec3::ZERO }
            })
            .collect();
        let cos_crease = CREASE_DEGREES.to_radians().cos();
        // Every edge by its two vertices, lowest first, with the corner it starts at: corners
        // 3t + k, edge k running from corner k to corner k + 1.
        let mut edges: Vec<(u64, u32)> = (0..tris.len() * 3)
            .map(|c| {
                let t = &tris[c / 3];
                let (a, b) = (t[c % 3], t[(c + 1) % 3]);
                ((a.min(b) as u64) << 32 | a.max(b) as u64, c as u32)
            })
            .collect();
        edges.par_sort_unstable();
        let mut groups = Groups((0..tris.len() as u32 * 3).collect());
        let next = |c: u32| c - c % 3 + (c % 3 + 1) % 3;
        for run in edges.chunk_by(|a, b| a.0 == b.0) {
            // Only an edge of exactly two triangles, run both ways, joins them.
            let &[(_, c1), (_, c2)] = run else { continue };
            let (t1, t2) = ((c1 / 3) as usize, (c2 / 3) as usize);
            let smooth = cut[t1] == cut[t2] && faces[t1].dot(faces[t2]) > cos_crease;
            if smooth && tris[t1][c1 as usize % 3] == tris[t2][next(c2) as usize % 3] {
                // c1 runs a → b, c2 runs b → a: a's corners are c1 and next(c2), b's next(c1)
                // and c2.
                groups.join(c1, next(c2));
                groups.join(next(c1), c2);
            }
        }
        let mut number = vec![u32::MAX; tris.len() * 3];
        let mut vertex = Vec::new();
        let mut corners = vec![[0u32; 3]; tris.len()];
        for c in 0..tris.len() as u32 * 3 {
            let root = groups.root(c) as usize;
            if number[root] == u32::MAX {
                number[root] = vertex.len() as u32;
                vertex.push(tris[c as usize / 3][c as usize % 3]);
            }
            corners[c as usize / 3][c as usize % 3] = number[root];
        }
        let fans = fans_of(&corners, vertex.len());
        Shading { corners, vertex, fans }
    }

    /// Unit normal per shaded vertex at shaded-vertex positions `x` (one per shaded vertex): the
    /// sum over its fan of each triangle's doubled area vector, normalised; zero where its
    /// triangles have no area. The same arithmetic as `surface_normals.wgsl`.
    pub fn normals(&self, x: &[Vec3]) -> Vec<Vec3> {
        (0..self.vertex.len())
            .into_par_iter()
            .map(|s| {
                let p = x[s];
                let (mut n, mut previous) = (Vec3::ZERO, Vec3::ZERO);
                for &e in &self.fans.entries[self.fans.rows[s] as usize..self.fans.rows[s + 1] as usize] {
                    let here = x[(e & !ARC_START) as usize] - p;
                    if e & ARC_START == 0 {
                        n += previous.cross(here);
                    }
                    previous = here;
                }
                if n.dot(n) > 0.0 { n.normalize() } else { Vec3::ZERO }
            })
            .collect()
    }

    /// Each shaded vertex's position: its mesh vertex's in `mesh`.
    pub fn positions(&self, mesh: &TriMesh) -> Vec<Vec3> {
        self.vertex.iter().map(|&v| mesh.vertices[v as usize]).collect()
    }
}

/// The fans of shaded vertices `0..count` whose triangles' corners are `corners`.
fn fans_of(corners: &[[u32; 3]], count: usize) -> Fans {
    // Per shaded vertex, its triangles' far corners (a, b), sorted by a to chain them.
    let mut far: Vec<(u32, u32, u32)> =
        (corners.iter()).flat_map(|&[s0, s1, s2]| [(s0, s1, s2), (s1, s2, s0), (s2, s0, s1)]).collect();
    far.par_sort_unstable();
    let mut rows = Vec::with_capacity(count + 1);
    let mut entries = Vec::with_capacity(far.len() + count);
    let mut start = 0;
    // Reused for every shaded vertex: which of its pairs are chained, and where they end.
    let (mut used, mut ends) = (Vec::new(), Vec::<u32>::new());
    for s in 0..count as u32 {
        rows.push(entries.len() as u32);
        let end = start + far[start..].partition_point(|f| f.0 == s);
        let pairs = &far[start..end];
        start = end;
        used.clear();
        used.resize(pairs.len(), false);
        // The unused pair starting at corner a, if any.
        let find = |used: &[bool], a: u32| {
            let from = pairs.partition_point(|f| f.1 < a);
            (from..pairs.len()).take_while(|&i| pairs[i].1 == a).find(|&i| !used[i])
        };
        ends.clear();
        ends.extend(pairs.iter().map(|f| f.2));
        ends.sort_unstable();
        let mut left = pairs.len();
        while left > 0 {
            // An open arc starts at a corner no triangle ends at; what is left is closed.
            let first = (0..pairs.len())
                .find(|&i| !used[i] && ends.binary_search(&pairs[i].1).is_err())
                .or_else(|| (0..pairs.len()).find(|&i| !used[i]))
                .expect("pairs are left");
            entries.push(pairs[first].1 | ARC_START);
            let mut at = Some(first);
            while let Some(i) = at {
                used[i] = true;
                left -= 1;
                entries.push(pairs[i].2);
                at = find(&used, pairs[i].2);
            }
        }
    }
    rows.push(entries.len() as u32);
    Fans { rows, entries }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle appears in its corners' fans exactly once, as consecutive entries.
    fn check_fans(shading: &Shading) {
        let mut seen = std::collections::BTreeMap::<[u32; 3], usize>::new();
        let f = &shading.fans;
        for s in 0..shading.vertex.len() {
            let row = &f.entries[f.rows[s] as usize..f.rows[s + 1] as usize];
            assert!(row.is_empty() || row[0] & ARC_START != 0);
            for w in row.windows(2).filter(|w| w[1] & ARC_START == 0) {
                let mut t = [s as u32, w[0] & !ARC_START, w[1]];
                let lowest = (0..3).min_by_key(|&k| t[k]).unwrap();
                t.rotate_left(lowest);
                *seen.entry(t).or_default() += 1;
            }
        }
        for c in &shading.corners {
            let mut t = *c;
            let lowest = (0..3).min_by_key(|&k| t[k]).unwrap();
            t.rotate_left(lowest);
            assert_eq!(seen.get(&t), Some(&3), "triangle {c:?} in its fans");
        }
    }

    #[test]
    fn a_sphere_is_one_smooth_surface_with_radial_normals() {
        let mesh = TriMesh::uv_sphere(1.0, 24, 48).welded();
        let shading = Shading::of(&mesh, &vec![false; mesh.triangles.len()]);
        assert_eq!(shading.vertex.len(), mesh.vertices.len(), "no vertex split");
        check_fans(&shading);
        let x = shading.positions(&mesh);
        for (n, p) in shading.normals(&x).iter().zip(&x) {
            // Radial within the facets' angle (7.5° at 48 segments), pointing out.
            assert!(n.dot(p.normalize()) > 0.995, "normal {n} at {p}");
        }
    }

    #[test]
    fn a_cubes_edges_are_creases_with_face_normals() {
        let mesh = TriMesh::unit_cube();
        let shading = Shading::of(&mesh, &[false; 12]);
        // Each of the 8 corners is in three faces.
        assert_eq!(shading.vertex.len(), 24);
        check_fans(&shading);
        let x = shading.positions(&mesh);
        let normals = shading.normals(&x);
        for (t, c) in mesh.triangles.iter().zip(&shading.corners) {
            let [a, b, d] = t.map(|i| mesh.vertices[i as usize]);
            let face = (b - a).cross(d - a).normalize();
            for &s in c {
                assert!((normals[s as usize] - face).length() < 1e-6, "{} on a face {face}", normals[s as usize]);
            }
        }
    }

    #[test]
    fn flat_shading_splits_vertices_only_at_cut_faces_rims() {
        let mesh = TriMesh::unit_cube();
        let cut: Vec<bool> = (0..12).map(|t| t < 2).collect();
        let (corners, vertex) = split_at_cut_rims(&mesh.triangles, &cut, 8);
        // The cut face's four corners are drawn twice.
        assert_eq!(vertex.len(), 12);
        for ((t, c), &k) in mesh.triangles.iter().zip(&corners).zip(&cut) {
            assert_eq!(c.map(|s| vertex[s as usize]), *t);
            for (d, &l) in corners.iter().zip(&cut) {
                // A drawn vertex is in cut faces only or in uncut ones only.
                assert!(k == l || c.iter().all(|s| !d.contains(s)));
            }
        }
    }

    #[test]
    fn cut_faces_keep_their_own_vertices_even_at_a_shallow_angle() {
        // A flat strip of four triangles, the last two marked cut: the shared edge splits.
        let vertices = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 1.0], [1.0, 1.0], [2.0, 1.0]]
            .map(|[x, y]| Vec3::new(x, y, 0.0))
            .to_vec();
        let mesh = TriMesh { vertices, triangles: vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]] };
        let flat = Shading::of(&mesh, &[false; 4]);
        assert_eq!(flat.vertex.len(), 6);
        let cut = Shading::of(&mesh, &[false, false, true, true]);
        assert_eq!(cut.vertex.len(), 8, "vertices 1 and 4 copied for the cut side");
        check_fans(&cut);
        for n in cut.normals(&cut.positions(&mesh)) {
            assert!((n - Vec3::Z).length() < 1e-6);
        }
    }
}
