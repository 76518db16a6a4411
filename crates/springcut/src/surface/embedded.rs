//! A body's surface embedded in its lattice ([`Surface`]): for a mesh body its source mesh (at
//! the mesh's own resolution), for a cuboid its six faces through the outer particles; every
//! vertex bound to the particles around it ([`super::embed`]), so the surface follows the body.

use glam::{IVec3, Vec3};

use super::embed::{Bindings, Grid, bind};
use crate::body::BodyDesc;
use crate::error::Error;
use crate::mesh::TriMesh;

/// One body's surface: triangles over vertices that ride on its particles.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// The body it belongs to (its number in the scene).
    pub body: usize,
    /// Triangles, outward (counter-clockwise seen from outside) where the source was
    /// consistently wound.
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle: whether a cut made it (a face on a blade's plane).
    pub cut: Vec<bool>,
    /// Each vertex's particles and weights.
    pub bindings: Bindings,
}

impl Surface {
    /// The surface of `body` (number `index` in its scene), whose particles are numbered from
    /// `grid.base` and rest at `x`.
    pub fn of_body(index: usize, body: &BodyDesc, grid: &Grid, x: &[Vec3]) -> Result<Self, Error> {
        let (vertices, triangles) = match &body.mesh {
            Some(shape) => {
                // Welded: an STL (or any unwelded export) repeats each vertex per triangle, and a
                // cut needs the surface closed by index.
                let mut mesh = shape.mesh.placed(1.0, body.origin).welded();
                // Outward, so that volumes and normals come out positive and pointing out.
                if mesh.signed_volume() < 0.0 {
                    mesh.triangles.iter_mut().for_each(|t| t.swap(1, 2));
                }
                (mesh.vertices, mesh.triangles)
            }
            None => box_faces(grid),
        };
        let mut bindings = Bindings::new();
        for (n, &v) in vertices.iter().enumerate() {
            let b = bind(v, grid.nearest(v), grid, x, |_| true)
                .or_else(|| nearest_particle(v, grid, x).map(|i| vec![(i, 1.0)]))
                .ok_or_else(|| {
                    Error::field(
                        format!("body[{index}].mesh"),
                        format!("surface vertex {n} at {v} has no particle near it; use a smaller spacing"),
                    )
                })?;
            bindings.push(&b);
        }
        let cut = vec![false; triangles.len()];
        Ok(Self { body: index, triangles, cut, bindings })
    }

    /// Whether the parts agree (for a surface read from a file): every triangle's corners are
    /// vertices, one cut flag per triangle, the binding rows in order, each non-empty, over
    /// particles below `particles`, with finite weights. The message says what is wrong.
    pub fn check(&self, particles: usize) -> Result<(), String> {
        let b = &self.bindings;
        let n = b.offsets.len().checked_sub(1).ok_or("no binding rows")?;
        if b.offsets[0] != 0 || b.offsets.windows(2).any(|w| w[1] <= w[0]) || b.offsets[n] as usize != b.entries.len() {
            return Err("its binding rows are not in order".into());
        }
        if let Some(&(i, w)) = b.entries.iter().find(|(i, w)| *i as usize >= particles || !w.is_finite()) {
            return Err(format!("a vertex rides on particle {i} (weight {w}), beyond the {particles} particles"));
        }
        if self.cut.len() != self.triangles.len() {
            return Err(format!("{} cut flags for {} triangles", self.cut.len(), self.triangles.len()));
        }
        if let Some(t) = self.triangles.iter().find(|t| t.iter().any(|&v| v as usize >= n)) {
            return Err(format!("triangle {t:?} uses a vertex beyond its {n}"));
        }
        Ok(())
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.bindings.len()
    }

    /// The surface as a mesh at particle positions `x`.
    pub fn mesh(&self, x: &[Vec3]) -> TriMesh {
        TriMesh { vertices: self.bindings.positions(x), triangles: self.triangles.clone() }
    }

    /// The particle a vertex is coloured and grouped by: its heaviest (stored first).
    pub fn anchor(&self, v: usize) -> u32 {
        self.bindings.of(v)[0].0
    }
}

/// A cuboid's six faces through its outer particles: the boundary points of the lattice box as
/// vertices (each bound to its own particle), two triangles per boundary cell face.
fn box_faces(grid: &Grid) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let d = IVec3::from_array(grid.lattice.dims.map(|n| n as i32));
    let mut index = std::collections::HashMap::new();
    let mut vertices = Vec::new();
    let mut vertex = |c: IVec3| {
        *index.entry(c).or_insert_with(|| {
            vertices.push(grid.first + c.as_vec3() * grid.spacing);
            vertices.len() as u32 - 1
        })
    };
    let mut triangles = Vec::new();
    for axis in 0..3 {
        let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
        let (eu, ew) = (IVec3::AXES[u], IVec3::AXES[w]);
        for side in [0, d[axis] - 1] {
            for j in 0..d[w] - 1 {
                for i in 0..d[u] - 1 {
                    let mut c = IVec3::ZERO;
                    (c[axis], c[u], c[w]) = (side, i, j);
                    let q = [c, c + eu, c + eu + ew, c + ew].map(&mut vertex);
                    // (eu, ew, e_axis) is right-handed: counter-clockwise seen from +axis.
                    if side == 0 {
                        triangles.extend([[q[0], q[2], q[1]], [q[0], q[3], q[2]]]);
                    } else {
                        triangles.extend([[q[0], q[1], q[2]], [q[0], q[2], q[3]]]);
                    }
                }
            }
        }
    }
    (vertices, triangles)
}

/// The body's particle nearest `v` (for a vertex whose block holds none: far outside a body
/// the voxelization left thin).
fn nearest_particle(v: Vec3, grid: &Grid, x: &[Vec3]) -> Option<u32> {
    let range = grid.base..grid.base + grid.lattice.len();
    range.min_by(|&i, &j| x[i].distance_squared(v).total_cmp(&x[j].distance_squared(v))).map(|i| i as u32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::Lattice;

    #[test]
    fn a_cuboids_faces_are_closed_outward_and_enclose_its_box() {
        let lattice = Lattice::cuboid([4, 3, 5]);
        let grid = Grid { lattice: &lattice, base: 0, first: Vec3::new(1.0, 0.0, 2.0), spacing: 0.5 };
        let x: Vec<Vec3> = (0..lattice.len()).map(|i| grid.first + lattice.coord(i).as_vec3() * 0.5).collect();
        let (vertices, triangles) = box_faces(&grid);
        let mesh = TriMesh { vertices, triangles };
        let summary = mesh.summary();
        assert!(summary.is_closed() && summary.is_consistently_wound(), "{summary:?}");
        // 1.5 × 1.0 × 2.0 m.
        assert!((mesh.signed_volume() - 3.0).abs() < 1e-9, "{}", mesh.signed_volume());
        let body = BodyDesc::cuboid([1.5, 1.0, 2.0], 0.5).unwrap();
        let surface = Surface::of_body(0, &body, &grid, &x).unwrap();
        assert_eq!(surface.mesh(&x), mesh, "each vertex rides on its own particle");
        assert!((0..surface.vertex_count()).all(|v| surface.bindings.of(v).len() == 1));
    }

    /// A mesh body's surface at rest is its source mesh, placed: every vertex reproduced to
    /// float precision by the particles it rides on (a sphere whose surface lies up to p/2
    /// beyond its outer particles, and a thin torus).
    #[test]
    fn a_mesh_bodys_surface_at_rest_is_its_mesh() {
        for (mesh, p) in [(TriMesh::uv_sphere(0.4, 16, 32), 0.05), (TriMesh::torus(0.3, 0.06, 48, 16), 0.04)] {
            let body = BodyDesc::from_mesh(&mesh, "m", 1.0, p).unwrap().with_origin(Vec3::new(1.0, 0.5, 1.0));
            let lattice = body.lattice().unwrap();
            let grid = Grid { lattice: &lattice, base: 0, first: body.lattice_origin(), spacing: p };
            let x: Vec<Vec3> = (0..lattice.len()).map(|i| grid.first + lattice.coord(i).as_vec3() * p).collect();
            let surface = Surface::of_body(0, &body, &grid, &x).unwrap();
            let placed = body.mesh.as_ref().unwrap().mesh.placed(1.0, body.origin);
            let worst =
                surface.mesh(&x).vertices.iter().zip(&placed.vertices).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
            assert!(worst < 1e-5 * 0.8, "a vertex is {worst} m from its place");
        }
    }
}
