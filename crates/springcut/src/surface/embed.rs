//! Binding a surface to the lattice: each vertex rides on the particles around it with fixed
//! weights, so that its position is Σ wᵢ xᵢ as the particles move. A vertex at a particle takes
//! that particle alone; any other takes the particles of the 3 × 3 × 3 block of lattice points
//! around the point nearest it, weighted by the smallest (kernel-weighted) affine weights that
//! reproduce its position: Σ wᵢ = 1 and Σ wᵢ xᵢ = v. Affine weights follow stretching, shearing
//! and rotation of the block exactly and the rest of a deformation to first order, and work
//! where a cell is only partly inside (a mesh body's surface lies up to p/2 beyond its outer
//! particles, in cells the voxelization left part of). Where the 8 heaviest of them reproduce
//! the vertex as well, it keeps only those.

use glam::{DMat4, DVec3, DVec4, IVec3, Vec3};

use crate::lattice::Lattice;

/// The widest block searched: (2·4 + 1)³ points. Wider blocks are tried only where the
/// narrower ones cannot reproduce the vertex (their particles in one plane: a piece's rim).
const MAX_REACH: i32 = 4;

/// Weights below this are dropped (a position error of at most this times the block's size).
const NEGLIGIBLE: f64 = 1e-7;

/// The particles a surface's vertices ride on, in compressed rows: vertex `v`'s particles and
/// weights are `entries[offsets[v]..offsets[v + 1]]`. Particle numbers are the simulation's.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Bindings {
    /// Row starts, one per vertex and one past the end.
    pub offsets: Vec<u32>,
    /// (particle, weight) pairs.
    pub entries: Vec<(u32, f32)>,
}

impl Bindings {
    /// No vertices.
    pub fn new() -> Self {
        Self { offsets: vec![0], entries: Vec::new() }
    }

    /// Number of vertices bound.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Whether no vertex is bound.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Vertex `v`'s (particle, weight) pairs.
    pub fn of(&self, v: usize) -> &[(u32, f32)] {
        &self.entries[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }

    /// Appends a vertex bound to `entries`, stored heaviest first (the first is the particle
    /// the vertex is coloured and grouped by).
    pub fn push(&mut self, entries: &[(u32, f32)]) {
        let start = self.entries.len();
        self.entries.extend_from_slice(entries);
        self.entries[start..].sort_by(|a, b| b.1.total_cmp(&a.1));
        self.offsets.push(self.entries.len() as u32);
    }

    /// Appends a vertex bound to `entries` already heaviest first (another binding's row).
    pub fn push_ordered(&mut self, entries: &[(u32, f32)]) {
        debug_assert!(entries.windows(2).all(|w| w[0].1 >= w[1].1), "heaviest first");
        self.entries.extend_from_slice(entries);
        self.offsets.push(self.entries.len() as u32);
    }

    /// Vertex `v`'s position among particle positions `x` (summed in f64).
    pub fn position(&self, v: usize, x: &[Vec3]) -> Vec3 {
        self.of(v).iter().map(|&(i, w)| x[i as usize].as_dvec3() * w as f64).sum::<DVec3>().as_vec3()
    }

    /// Every vertex's position among particle positions `x` (in parallel: a cut evaluates
    /// the whole surface at each blade step).
    pub fn positions(&self, x: &[Vec3]) -> Vec<Vec3> {
        use rayon::prelude::*;
        (0..self.len()).into_par_iter().with_min_len(4096).map(|v| self.position(v, x)).collect()
    }
}

/// Where a body's lattice sits: particle `c` (lattice coordinates) rests at `first + c·p` and
/// has number `base + lattice.index(c)` in the simulation.
#[derive(Debug, Clone, Copy)]
pub struct Grid<'a> {
    /// The body's lattice.
    pub lattice: &'a Lattice,
    /// Simulation number of the body's first particle.
    pub base: usize,
    /// Rest position of lattice point (0, 0, 0).
    pub first: Vec3,
    /// Spacing p.
    pub spacing: f32,
}

impl Grid<'_> {
    /// The lattice point nearest `v` at rest (it may not be a particle).
    pub fn nearest(&self, v: Vec3) -> IVec3 {
        ((v - self.first) / self.spacing).round().as_ivec3()
    }

    /// Simulation number of the particle at `c`, if the lattice has one there.
    pub fn particle(&self, c: IVec3) -> Option<u32> {
        self.lattice.find(c).map(|i| (self.base + i) as u32)
    }

    /// Lattice coordinates of simulation particle `i` (one of this body's).
    pub fn coord(&self, i: u32) -> IVec3 {
        self.lattice.coord(i as usize - self.base)
    }

    /// The lattice point of a particle that `accept` takes near `v` (at positions `x`): from
    /// `from`, on to whichever of the 26 neighbours is nearer `v`, while one is. A point far
    /// from the particles its triangle's corners ride on (a mesh coarser than the lattice) is
    /// bound around where it is, not around them.
    pub fn walk(&self, v: Vec3, from: IVec3, x: &[Vec3], accept: impl Fn(u32) -> bool) -> IVec3 {
        let distance = |c: IVec3| self.particle(c).filter(|&i| accept(i)).map(|i| x[i as usize].distance_squared(v));
        let (mut at, mut best) = (from, distance(from).unwrap_or(f32::INFINITY));
        loop {
            let mut next = None;
            for d in (0..27).filter(|&k| k != 13).map(|k| IVec3::new(k % 3 - 1, k / 3 % 3 - 1, k / 9 - 1)) {
                if let Some(e) = distance(at + d).filter(|&e| e < best) {
                    (best, next) = (e, Some(at + d));
                }
            }
            match next {
                Some(c) => at = c,
                None => return at,
            }
        }
    }
}

/// Binds a vertex at `v` to the particles around lattice point `around` that `accept` takes,
/// at their positions `x` (the rest positions when a body is made, the current ones when a cut
/// rebinds): those of the 3³ block, or of the next wider block (up to 9³) where the narrower
/// one cannot reproduce `v` (too few of its points are particles, or they lie in a plane, as at
/// a cut piece's rim). `None` when no particle is near; in a piece one layer thick the weights
/// reproduce `v`'s projection on the layer.
pub fn bind(v: Vec3, around: IVec3, grid: &Grid, x: &[Vec3], accept: impl Fn(u32) -> bool) -> Option<Vec<(u32, f32)>> {
    let p = grid.spacing as f64;
    let vd = v.as_dvec3();
    let mut best: Option<(f64, Vec<(u32, f32)>)> = None;
    for reach in 1..=MAX_REACH {
        let mut near = Vec::new();
        for dz in -reach..=reach {
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    if let Some(i) = grid.particle(around + IVec3::new(dx, dy, dz)).filter(|&i| accept(i)) {
                        near.push(i);
                    }
                }
            }
        }
        if let Some(&i) = near.iter().find(|&&i| x[i as usize].as_dvec3().distance(vd) < 1e-6 * p) {
            return Some(vec![(i, 1.0)]);
        }
        if near.is_empty() {
            continue;
        }
        let width = reach as f64 + 1.0;
        let weights = affine_weights(vd, &near, x, p, width);
        let error = |weights: &[(u32, f32)]| {
            let at: DVec3 = weights.iter().map(|&(i, w)| x[i as usize].as_dvec3() * w as f64).sum();
            at.distance(vd) / p
        };
        let error_all = error(&weights);
        if error_all < 1e-4 {
            return Some(fewest(vd, weights, x, p, width, error));
        }
        let error = error_all;
        if best.as_ref().is_none_or(|(e, _)| error < *e) {
            best = Some((error, weights));
        }
    }
    best.map(|(_, w)| w)
}

/// Entries a vertex keeps where that many of its heaviest particles reproduce it as well.
const KEEP: usize = 8;

/// `weights` (which reproduce `v`) cut down to the affine weights of their [`KEEP`] heaviest
/// particles, where those reproduce `v` too and amplify the particles' motion no more (Σ |wᵢ|
/// no larger): the surface is evaluated every frame on the GPU, where each entry costs time.
/// On a 100 k-triangle sphere 32 spacings across this takes the mean from 14.5 entries per
/// vertex to 9.4 (5–50 both) and the mean Σ |wᵢ| from 1.64 to 1.57 (the largest 2.25 both).
fn fewest(
    v: DVec3,
    weights: Vec<(u32, f32)>,
    x: &[Vec3],
    p: f64,
    width: f64,
    error: impl Fn(&[(u32, f32)]) -> f64,
) -> Vec<(u32, f32)> {
    if weights.len() <= KEEP {
        return weights;
    }
    let mut heaviest = weights.clone();
    heaviest.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    let kept: Vec<u32> = heaviest[..KEEP].iter().map(|e| e.0).collect();
    let fewer = affine_weights(v, &kept, x, p, width);
    let spread = |w: &[(u32, f32)]| w.iter().map(|e| e.1.abs()).sum::<f32>();
    if error(&fewer) < 1e-4 && spread(&fewer) <= spread(&weights) { fewer } else { weights }
}

/// The smallest kernel-weighted affine weights of particles `near` (at `x`) for the point `v`:
/// minimise Σ wᵢ²/φᵢ subject to Σ wᵢ (1, dᵢ) = (1, 0), dᵢ = (xᵢ − v)/p, with the kernel
/// φ = Π (`width` − |d|) per axis (floored: positive over the block). The solution is
/// wᵢ = φᵢ (1, dᵢ)·λ with M λ = (1, 0), M = Σ φᵢ (1, dᵢ)(1, dᵢ)ᵀ; a small ridge keeps M
/// invertible when the particles lie in a plane.
fn affine_weights(v: DVec3, near: &[u32], x: &[Vec3], p: f64, width: f64) -> Vec<(u32, f32)> {
    let d: Vec<DVec3> = near.iter().map(|&i| (x[i as usize].as_dvec3() - v) / p).collect();
    let phi: Vec<f64> =
        d.iter().map(|d| (DVec3::splat(width) - d.abs()).max(DVec3::splat(0.05)).element_product()).collect();
    let mut m = DMat4::ZERO;
    for (d, &f) in d.iter().zip(&phi) {
        let a = DVec4::new(1.0, d.x, d.y, d.z);
        m += DMat4::from_cols(a * a.x, a * a.y, a * a.z, a * a.w) * f;
    }
    let trace = m.x_axis.x + m.y_axis.y + m.z_axis.z + m.w_axis.w;
    m += DMat4::from_diagonal(DVec4::splat(1e-12 * trace));
    let lambda = m.inverse() * DVec4::X;
    let weights = d.iter().zip(&phi).map(|(d, &f)| f * DVec4::new(1.0, d.x, d.y, d.z).dot(lambda));
    let mut out: Vec<(u32, f64)> = near.iter().copied().zip(weights).filter(|(_, w)| w.abs() > NEGLIGIBLE).collect();
    // Renormalise what dropping the negligible weights took from Σ wᵢ = 1.
    let sum: f64 = out.iter().map(|(_, w)| w).sum();
    out.iter_mut().for_each(|(_, w)| *w /= sum);
    out.into_iter().map(|(i, w)| (i, w as f32)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::Lattice;

    fn cube() -> Lattice {
        Lattice::cuboid([4, 4, 4])
    }

    fn rest(grid: &Grid) -> Vec<Vec3> {
        (0..grid.lattice.len()).map(|i| grid.first + grid.lattice.coord(i).as_vec3() * grid.spacing).collect()
    }

    #[test]
    fn a_bound_vertex_is_where_it_was_and_follows_an_affine_motion_exactly() {
        let lattice = cube();
        let grid = Grid { lattice: &lattice, base: 0, first: Vec3::new(1.0, 2.0, 3.0), spacing: 0.1 };
        let x = rest(&grid);
        // An affine map: stretch, shear, rotate, move.
        let map = glam::Affine3A::from_mat3_translation(
            glam::Mat3::from_cols(Vec3::new(1.2, 0.1, 0.0), Vec3::new(-0.2, 0.9, 0.3), Vec3::new(0.05, 0.0, 1.1)),
            Vec3::new(0.3, -0.2, 0.5),
        );
        let moved: Vec<Vec3> = x.iter().map(|&p| map.transform_point3(p)).collect();
        for v in [Vec3::new(1.13, 2.17, 3.21), Vec3::new(1.0, 2.0, 3.0), Vec3::new(1.29, 2.31, 3.05)] {
            let b = bind(v, grid.nearest(v), &grid, &x, |_| true).unwrap();
            let sum: f32 = b.iter().map(|(_, w)| w).sum();
            assert!((sum - 1.0).abs() < 1e-6, "weights sum to {sum}");
            let at = |x: &[Vec3]| b.iter().map(|&(i, w)| x[i as usize] * w).sum::<Vec3>();
            assert!(at(&x).distance(v) < 1e-6, "{v}: bound at {}", at(&x));
            let expected = map.transform_point3(v);
            assert!(at(&moved).distance(expected) < 1e-5, "{v}: moved to {} not {expected}", at(&moved));
        }
    }

    #[test]
    fn only_accepted_particles_are_used_and_the_position_is_still_reproduced() {
        let lattice = cube();
        let grid = Grid { lattice: &lattice, base: 10, first: Vec3::ZERO, spacing: 1.0 };
        let mut x = vec![Vec3::ZERO; 10];
        x.extend(rest(&grid));
        // Only the particles with x ≤ 1 (a cut at x = 1.5 took the others away).
        let v = Vec3::new(1.4, 1.5, 1.5);
        let left = |i: u32| x[i as usize].x <= 1.0;
        let b = bind(v, grid.nearest(v), &grid, &x, left).unwrap();
        assert!(b.iter().all(|&(i, _)| left(i)));
        let at = b.iter().map(|&(i, w)| x[i as usize] * w).sum::<Vec3>();
        assert!(at.distance(v) < 1e-5, "{at}");
        assert!(bind(v, IVec3::splat(10), &grid, &x, left).is_none(), "no particle near");
    }
}
