//! Voxelization: which lattice points (and link midpoints) lie inside a triangle mesh.
//!
//! Inside is decided on the fine grid of half spacings (the lattice points and every link's
//! midpoint) by three scanline parity tests, one along each axis: each ray counts the triangles
//! it crosses, and a point is inside when at least two of its three rays say so. Parity ignores
//! winding (flipped triangles change nothing); a small hole or an open seam misleads only the
//! rays that pass through it, which the other two outvote. Rays are shifted off the grid by a
//! small irrational fraction of the spacing so they rarely pass exactly through a vertex or an
//! edge of a mesh modelled on round numbers; where one still does, each edge's side of the ray
//! is decided by a symbolic perturbation that both triangles sharing the edge compute alike
//! ([`crossing`]), so the ray meets exactly one of them. An unwelded mesh (every triangle its
//! own corners, as in STL) behaves as the welded one: the corners are the same numbers.

use super::TriMesh;
use crate::error::Error;
use crate::lattice::{Lattice, OFFSETS, SLOTS, Sparse};
use glam::{DVec3, IVec3};

/// What voxelizing a mesh made: the lattice, and what a user wants to see of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Voxelization {
    /// The sparse lattice of the inside points (local coordinates in the box `lattice.dims`).
    pub lattice: Lattice,
    /// The spacing p, m.
    pub spacing: f32,
    /// Springs of the intact lattice (links whose ends and midpoint are inside), each once.
    pub springs: usize,
    /// The mesh's enclosed volume (divergence theorem, magnitude), m³.
    pub mesh_volume: f64,
    /// N·p³: the voxels of the inside particles, m³.
    pub voxel_volume: f64,
}

impl Voxelization {
    /// Particles N (the inside lattice points).
    pub fn particles(&self) -> usize {
        self.lattice.len()
    }

    /// The box of lattice points the mesh's bounding box holds, in points along x, y, z.
    pub fn dims(&self) -> [u32; 3] {
        self.lattice.dims
    }

    /// The share of the box's points that are inside (what a sparse lattice saves against a
    /// full box).
    pub fn fill(&self) -> f64 {
        self.particles() as f64 / self.lattice.dims.iter().map(|&d| d as f64).product::<f64>()
    }

    /// N·p³ over the mesh's volume: 1 for a perfect voxelization; far from 1 for an open or
    /// self-intersecting mesh (or one much thinner than the spacing).
    pub fn volume_ratio(&self) -> f64 {
        self.voxel_volume / self.mesh_volume
    }
}

impl std::fmt::Display for Voxelization {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [x, y, z] = self.dims();
        write!(
            f,
            "{} particles ({:.0} % of the {x}×{y}×{z} box), {} springs at p = {} m; voxels {:.4e} m³ against the \
             mesh's {:.4e} m³ ({:+.1} %)",
            self.particles(),
            100.0 * self.fill(),
            self.springs,
            self.spacing,
            self.voxel_volume,
            self.mesh_volume,
            100.0 * (self.volume_ratio() - 1.0)
        )
    }
}

/// Ray shift, in spacings, off the fine grid (irrational-looking, different per axis).
const JITTER: [f64; 3] = [1.234_567e-4, 2.718_281e-4, 3.141_592e-4];

/// The lattice of the lattice points inside `mesh` at spacing `p`, point `c` at
/// `min + (c + ½)·p` with `min` the mesh's bounding-box minimum, and links whose midpoints are
/// inside too. `what` names the mesh in errors.
pub fn voxelize(mesh: &TriMesh, p: f32, what: &str) -> Result<Voxelization, Error> {
    // A repeated triangle is crossed twice by each ray through it and would flip its inside.
    let (deduplicated, repeated) = mesh.without_repeated_faces();
    let mesh = if repeated.total() > 0 { &deduplicated } else { mesh };
    let (lo, hi) = mesh.bounds();
    let size = (hi - lo).as_dvec3();
    if !(p.is_finite() && p > 0.0) {
        return Err(Error::Mesh {
            mesh: what.to_string(),
            message: format!("cannot be voxelized at spacing {p}; give a positive spacing"),
        });
    }
    let spacing = p;
    let p = p as f64;
    let n: [u32; 3] = std::array::from_fn(|a| ((size[a] / p).ceil() as u32).max(1));
    let fine: [usize; 3] = n.map(|d| 2 * d as usize - 1);
    let cells = fine.iter().map(|&f| f as f64).product::<f64>();
    if cells > 4e9 {
        return Err(Error::Mesh {
            mesh: what.to_string(),
            message: format!("spacing {p} m gives a box of {n:?} points, too many to voxelize; increase the spacing"),
        });
    }
    // Fine point f of axis a sits at lo + (f/2 + 1/2)·p.
    let at = |a: usize, f: f64| lo[a] as f64 + (f * 0.5 + 0.5) * p;
    let votes = {
        let mut votes = vec![0u8; fine.iter().product()];
        let index = |f: [usize; 3]| f[0] + fine[0] * (f[1] + fine[1] * f[2]);
        let tris: Vec<[DVec3; 3]> =
            mesh.triangles.iter().map(|t| t.map(|i| mesh.vertices[i as usize].as_dvec3())).collect();
        for a in 0..3 {
            super::progress(tris.len(), || {
                format!("mesh `{what}`: voxelizing at p = {spacing} m, axis {} of 3", a + 1)
            });
            let (b, c) = ((a + 1) % 3, (a + 2) % 3);
            // Bin each triangle into the rows (fine b, fine c) its box covers.
            let rows = fine[b] * fine[c];
            let mut bins: Vec<Vec<u32>> = vec![Vec::new(); rows];
            let row_of = |axis: usize, v: f64| (v - lo[axis] as f64) / (0.5 * p) - 1.0 - JITTER[axis] * 2.0;
            for (t, tri) in tris.iter().enumerate() {
                let span = |axis: usize| {
                    let (mn, mx) = tri
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v[axis]), h.max(v[axis])));
                    // Widened by a hair: a triangle whose corner lies exactly on a ray must be
                    // in that ray's bin whatever the rounding (the crossing test is exact).
                    let first = (row_of(axis, mn) - 1e-9).ceil().max(0.0) as usize;
                    let last = ((row_of(axis, mx) + 1e-9).floor() as i64).min(fine[axis] as i64 - 1);
                    (first, last)
                };
                let ((b0, b1), (c0, c1)) = (span(b), span(c));
                for fc in c0 as i64..=c1 {
                    for fb in b0 as i64..=b1 {
                        bins[fb as usize + fine[b] * fc as usize].push(t as u32);
                    }
                }
            }
            let mut hits = Vec::new();
            for fc in 0..fine[c] {
                for fb in 0..fine[b] {
                    let (yb, yc) = (at(b, fb as f64 + 2.0 * JITTER[b]), at(c, fc as f64 + 2.0 * JITTER[c]));
                    hits.clear();
                    for &t in &bins[fb + fine[b] * fc] {
                        if let Some(x) = crossing(&tris[t as usize], a, b, c, yb, yc) {
                            hits.push(x);
                        }
                    }
                    hits.sort_by(f64::total_cmp);
                    // Between the 2m-th and (2m+1)-th crossing a ray is inside.
                    for pair in hits.chunks_exact(2) {
                        let first = ((pair[0] - lo[a] as f64) / (0.5 * p) - 1.0).ceil().max(0.0) as usize;
                        let last =
                            (((pair[1] - lo[a] as f64) / (0.5 * p) - 1.0).floor() as i64).min(fine[a] as i64 - 1);
                        for fa in first as i64..=last {
                            let mut f = [0; 3];
                            (f[a], f[b], f[c]) = (fa as usize, fb, fc);
                            votes[index(f)] += 1;
                        }
                    }
                }
            }
        }
        votes
    };
    let inside = |f: IVec3| {
        (0..3).all(|a| f[a] >= 0 && (f[a] as usize) < fine[a])
            && votes[f.x as usize + fine[0] * (f.y as usize + fine[1] * f.z as usize)] >= 2
    };
    let mut points = Vec::new();
    for z in 0..n[2] as i32 {
        for y in 0..n[1] as i32 {
            for x in 0..n[0] as i32 {
                let c = IVec3::new(x, y, z);
                if inside(2 * c) {
                    points.push(c);
                }
            }
        }
    }
    if points.is_empty() {
        return Err(Error::Mesh {
            mesh: what.to_string(),
            message: format!(
                "no lattice point at spacing {p} m lies inside it (its box is {:.4} × {:.4} × {:.4} m); use a \
                 smaller spacing, or check that the mesh is a closed surface",
                size.x, size.y, size.z
            ),
        });
    }
    let link = |c: IVec3, k: usize| inside(2 * c + IVec3::from_array(OFFSETS[k]));
    debug_assert_eq!(OFFSETS.len(), SLOTS);
    let voxel_volume = points.len() as f64 * p.powi(3);
    let lattice = Lattice::sparse(n, Sparse::new(n, points, link));
    let springs = lattice.spring_count(&lattice.full_masks());
    Ok(Voxelization { lattice, spacing, springs, mesh_volume: mesh.signed_volume().abs(), voxel_volume })
}

/// Where the line along axis `a` through (`yb`, `yc`) on axes b, c crosses the triangle, if it
/// does. The ray is inside when it lies on one side of all three edges (either winding). An
/// edge it passes exactly through is decided as if the ray sat at (yb + ε, yc + ε²): the side
/// of the edge function's ε term, or of its ε² term where that is zero (Edelsbrunner and Mücke
/// 1990, simulation of simplicity). An edge's function from the other triangle that shares it
/// is the exact negation (the same two rounded products, subtracted the other way round), so of
/// two triangles either side of a shared edge or around a shared vertex exactly one is hit.
fn crossing(t: &[DVec3; 3], a: usize, b: usize, c: usize, yb: f64, yc: f64) -> Option<f64> {
    let p = |v: DVec3| (v[b] - yb, v[c] - yc);
    let (p0, p1, p2) = (p(t[0]), p(t[1]), p(t[2]));
    let edge = |(x0, y0): (f64, f64), (x1, y1): (f64, f64)| x0 * y1 - x1 * y0;
    // The side of the perturbed ray: w + ε(y0 − y1) + ε²(x1 − x0), never zero for a real edge.
    let side = |p0: (f64, f64), p1: (f64, f64), w: f64| {
        let s = if w != 0.0 {
            w
        } else if p0.1 != p1.1 {
            p0.1 - p1.1
        } else {
            p1.0 - p0.0
        };
        s > 0.0
    };
    let (w0, w1, w2) = (edge(p1, p2), edge(p2, p0), edge(p0, p1));
    let (s0, s1, s2) = (side(p1, p2, w0), side(p2, p0, w1), side(p0, p1, w2));
    let sum = w0 + w1 + w2;
    // A triangle edge-on to the ray (sum 0) has its perturbed sides disagree, but check anyway.
    (s0 == s1 && s1 == s2 && sum != 0.0).then(|| (w0 * t[0][a] + w1 * t[1][a] + w2 * t[2][a]) / sum)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hits of the ray along x through (y, z) = (0.5, 0.5) on `tris` (corners given as (y, z) at x = 1).
    fn hits(tris: &[[(f64, f64); 3]]) -> usize {
        let at = |(y, z): (f64, f64)| DVec3::new(1.0, y, z);
        tris.iter().filter(|t| crossing(&t.map(at), 0, 1, 2, 0.5, 0.5).is_some()).count()
    }

    #[test]
    fn a_ray_exactly_through_a_shared_edge_or_vertex_crosses_once() {
        // A square split along the diagonal through the ray, either winding for either half.
        let (a, b) = ([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)], [(0.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
        let flip = |t: [(f64, f64); 3]| [t[0], t[2], t[1]];
        for pair in [[a, b], [flip(a), b], [a, flip(b)], [flip(a), flip(b)]] {
            assert_eq!(hits(&pair), 1, "{pair:?}");
        }
        // A fan of seven triangles around a vertex on the ray, one of them flipped.
        let rim: Vec<(f64, f64)> = (0..7)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / 7.0 + 0.3;
                (0.5 + t.cos() * (1.0 + 0.1 * k as f64), 0.5 + t.sin())
            })
            .collect();
        let mut fan: Vec<[(f64, f64); 3]> = (0..7).map(|k| [(0.5, 0.5), rim[k], rim[(k + 1) % 7]]).collect();
        assert_eq!(hits(&fan), 1);
        fan[3] = flip(fan[3]);
        assert_eq!(hits(&fan), 1);
        // A triangle edge-on to the ray is never hit.
        assert_eq!(hits(&[[(0.5, 0.0), (0.5, 0.5), (0.5, 1.0)]]), 0);
    }

    #[test]
    fn a_voxelized_sphere_holds_its_volume() {
        let r = 1.0f32;
        let mesh = TriMesh::uv_sphere(r, 64, 128);
        let v = voxelize(&mesh, r / 10.0, "sphere").unwrap();
        let exact = 4.0 / 3.0 * std::f64::consts::PI;
        assert!((v.voxel_volume / exact - 1.0).abs() < 0.03, "N p³ = {} against {exact}", v.voxel_volume);
    }
}
