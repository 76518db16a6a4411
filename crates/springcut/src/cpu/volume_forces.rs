//! CPU twin of `shaders/cell_terms.wgsl` and `shaders/volume_forces.wgsl`: the force of each
//! lattice cell's volume term on its corners, added to the accelerations after
//! `spring_forces`.
//!
//! A cell (minimum corner m, corners m + (a, b, c) with a, b, c ∈ {0, 1}, numbered
//! r = a + 2b + 4c) has the energy ½·κV₀·(J − 1)², J = det F with F the deformation gradient at
//! its centre (one-point quadrature): column α = (1/(4p))·Σ over its 4 edges along α of
//! (x_high − x_low). Corner r's gradient is ∂J/∂x_r = cof(F)·g_r with g_r = (±1, ±1, ±1)/(4p)
//! (− on the low side), so its force is −[κV₀·(J − 1) + c_V·dJ/dt]·cof(F)·g_r with
//! dJ/dt = Σ_α cof(F)_α·Ḟ_α (= Σ_r (cof(F)·g_r)·v_r, Ḟ from the velocities as F from the
//! positions). A cell counts only while intact: its 12 edges and 12 face diagonals alive
//! ([`CORNER_LINKS`]), so a cut that breaks one switches it off.
//!
//! Both engines compute every cell once into a scratch of one [`CellTerm`] per particle, at the
//! cell's minimum corner (its F from its 8 corners in order; `shaders/cell_terms.wgsl`), then
//! each particle gathers over its up to 8 cells in the order of its corner number in them
//! (0..8), skipping those not intact (`shaders/volume_forces.wgsl`): the same operations in the
//! same order, so the engines agree bit for bit (`gpu::tests`; on lavapipe only because the
//! GPU keeps J too, `shaders/cell_terms.wgsl` says why). Pinned, inactive and sleeping particles get nothing (as in `spring_forces`). A
//! mesh body's cells are found by links as on the GPU: corners up the cell's edges and face
//! diagonals from the minimum corner, which a corner reaches down the cell's edges.

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use crate::lattice::{Lattice, Layout, Span};
use crate::state::{State, flags};
use crate::uniforms::{BodyParams, KernelParams};

use super::Sleep;
use super::spring_forces::Accelerations;

/// Particles per parallel task.
const CHUNK: usize = 1024;

/// The links corner r of a cell owns among the cell's 24 (each as the bit of its slot from r):
/// the edges and face diagonals leaving r towards the cell's high sides. A link's two bits
/// always agree, so the cell is intact when every corner has all of its bits
/// (`corner_links` in `shaders/common/cells.wgsl`).
pub(crate) const CORNER_LINKS: [u32; 8] = {
    let mut out = [0u32; 8];
    let mut r = 0;
    while r < 8 {
        let (a, b, c) = (r & 1 == 0, (r >> 1) & 1 == 0, r >> 2 == 0); // true: on the low side
        let mut m = 0u32;
        m |= bit(0, a) | bit(2, b) | bit(4, c); // +x, +y, +z edges
        m |= bit(6, a && b) | bit(8, a && !b); // xy diagonals (+1, ±1, 0)
        m |= bit(10, a && c) | bit(12, a && !c); // xz diagonals (+1, 0, ±1)
        m |= bit(14, b && c) | bit(16, b && !c); // yz diagonals (0, +1, ±1)
        out[r] = m;
        r += 1;
    }
    out
};

/// Slot `k`'s bit when `on`.
const fn bit(k: u32, on: bool) -> u32 {
    if on { 1 << k } else { 0 }
}

/// Corner r of the cell with minimum corner `m`.
pub(crate) fn corner(m: IVec3, r: usize) -> IVec3 {
    m + IVec3::new((r & 1) as i32, ((r >> 1) & 1) as i32, (r >> 2) as i32)
}

pub(crate) fn dot(a: Vec3, b: Vec3) -> f32 {
    a.x * b.x + a.y * b.y + a.z * b.z
}

pub(crate) fn cross(a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)
}

/// (1/(4p))·Σ of the 4 edge differences along each axis of the corner values `x`.
pub(crate) fn gradient(x: &[Vec3; 8], inv4p: f32) -> [Vec3; 3] {
    [
        ((((x[1] - x[0]) + (x[3] - x[2])) + (x[5] - x[4])) + (x[7] - x[6])) * inv4p,
        ((((x[2] - x[0]) + (x[3] - x[1])) + (x[6] - x[4])) + (x[7] - x[5])) * inv4p,
        ((((x[4] - x[0]) + (x[5] - x[1])) + (x[6] - x[2])) + (x[7] - x[3])) * inv4p,
    ]
}

/// One cell's part of its corners' forces: the columns of cof(F) and the pressure
/// κV₀·(J − 1) + c_V·dJ/dt; corner q's force is −pressure·cof(F)·g_q (`CellTerm` in
/// `shaders/common/cells.wgsl`).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct CellTerm {
    cof: [Vec3; 3],
    pressure: f32,
    /// All 24 of the cell's links alive.
    intact: bool,
}

/// Bytes per particle of the cell terms (one cell per particle, at its minimum corner).
pub(crate) const BYTES_PER_PARTICLE: u64 = std::mem::size_of::<CellTerm>() as u64;

/// The corners of the cell with minimum corner `m` (inside the box).
fn box_corners(body: &BodyParams, lattice: &Lattice, m: IVec3) -> [usize; 8] {
    let base = body.base as usize;
    std::array::from_fn(|r| base + lattice.index(corner(m, r)))
}

/// The cell term of the cell with minimum corner `m` (inside the box).
fn box_cell_term(body: &BodyParams, lattice: &Lattice, s: &State, m: IVec3) -> CellTerm {
    cell_term(body, s, box_corners(body, lattice, m))
}

/// The neighbour of `j` in slot `k` when `j`'s bit for it is set (a mesh body's particle).
fn linked(span: &Span, s: &State, j: usize, k: usize) -> Option<usize> {
    let seg = super::slots::segment(span, j).expect("a mesh body's particle");
    (s.masks[j] & (1 << k) != 0).then(|| (j as isize + seg.offsets[k] as isize) as usize)
}

/// A mesh body's cell with minimum corner `m` (a particle index): its corners by links, up the
/// cell's edges and face diagonals from `m` (the far corner through two), as
/// `sparse_cell_corners` in the WGSL; not intact when a link is missing.
fn sparse_cell_term(body: &BodyParams, span: &Span, s: &State, m: usize) -> CellTerm {
    sparse_corners(span, s, m).map_or_else(CellTerm::default, |corners| cell_term(body, s, corners))
}

/// A mesh body's cell with minimum corner `m`: its corners by links (`None` where a link up
/// from `m`, or the far corner's, is missing).
fn sparse_corners(span: &Span, s: &State, m: usize) -> Option<[usize; 8]> {
    if s.masks[m] & CORNER_LINKS[0] != CORNER_LINKS[0] {
        return None;
    }
    let up = |k: usize| linked(span, s, m, k).expect("corner 0 has the bit");
    let c3 = up(6);
    let c7 = linked(span, s, c3, 4)?;
    Some([m, up(0), up(2), c3, up(4), up(10), up(14), c7])
}

/// The corners of the cell whose minimum corner is particle `m` (of a body with a volume
/// term), where that cell exists; whether it is intact is the cell term's.
pub(crate) fn cell_corners(p: &KernelParams, layout: &Layout, s: &State, m: usize) -> Option<[usize; 8]> {
    let b = flags::body_of(s.flags[m]);
    let (body, span) = (&p.bodies[b], &layout.spans()[b]);
    if span.lattice.as_sparse().is_some() {
        return sparse_corners(span, s, m);
    }
    let lattice = Lattice::cuboid(body.dims);
    let c = lattice.coord(m - body.base as usize);
    c.cmplt(high_corner(body)).all().then(|| box_corners(body, &lattice, c))
}

/// The cell term of the cell whose corners are `corners` (corner r = a + 2b + 4c at the minimum
/// corner + (a, b, c)).
fn cell_term(body: &BodyParams, s: &State, corners: [usize; 8]) -> CellTerm {
    let (mut x, mut v) = ([Vec3::ZERO; 8], [Vec3::ZERO; 8]);
    for r in 0..8 {
        let j = corners[r];
        if s.masks[j] & CORNER_LINKS[r] != CORNER_LINKS[r] {
            return CellTerm::default();
        }
        x[r] = s.position(j);
        v[r] = s.velocity(j);
    }
    let inv4p = 1.0 / (4.0 * body.rest[0]);
    let [f0, f1, f2] = gradient(&x, inv4p);
    let [d0, d1, d2] = gradient(&v, inv4p);
    // The columns of cof(F): ∂J/∂F.
    let (c0, c1, c2) = (cross(f1, f2), cross(f2, f0), cross(f0, f1));
    let j = dot(f0, c0);
    let rate = (dot(c0, d0) + dot(c1, d1)) + dot(c2, d2);
    let pressure = body.volume_stiffness * (j - 1.0) + body.volume_damping * rate;
    CellTerm { cof: [c0, c1, c2], pressure, intact: true }
}

/// ∂J/∂x_q = cof(F)·g_q of corner `q`, from the columns `cof` of cof(F).
pub(crate) fn cof_gradient(cof: &[Vec3; 3], q: usize, inv4p: f32) -> Vec3 {
    let [c0, c1, c2] = *cof;
    let sign = |bit: usize| if (q >> bit) & 1 == 1 { 1.0 } else { -1.0 };
    ((c0 * sign(0) + c1 * sign(1)) + c2 * sign(2)) * inv4p
}

/// ∂J/∂x_q of `cell` (cof(F)·g_q): the gradient of its volume ratio at corner `q`.
pub(crate) fn corner_gradient(body: &BodyParams, cell: &CellTerm, q: usize) -> Vec3 {
    cof_gradient(&cell.cof, q, 1.0 / (4.0 * body.rest[0]))
}

/// The force of `cell` on its corner `q`.
fn corner_force(body: &BodyParams, cell: &CellTerm, q: usize) -> Vec3 {
    corner_gradient(body, cell, q) * -cell.pressure
}

impl CellTerm {
    /// Whether the cell counts (all 24 of its links alive).
    pub(crate) fn intact(&self) -> bool {
        self.intact
    }

    /// κV₀·(J − 1) + c_V·J̇.
    #[cfg(test)]
    pub(crate) fn pressure(&self) -> f32 {
        self.pressure
    }
}

/// The corners of the cell whose minimum corner is particle `m` (at `c` in its body's lattice),
/// when that cell exists and is intact: by coordinates in a full box, by links in a mesh body
/// (the corners `sparse_cell_term` finds). XPBD's volume constraint projects it
/// (`xpbd::project_cells`).
pub(crate) fn intact_cell(body: &BodyParams, span: &Span, s: &State, m: usize, c: IVec3) -> Option<[usize; 8]> {
    let corners = if span.lattice.as_sparse().is_some() {
        sparse_corners(span, s, m)?
    } else {
        if !c.cmplt(high_corner(body)).all() {
            return None;
        }
        box_corners(body, &Lattice::cuboid(body.dims), c)
    };
    (0..8).all(|r| s.masks[corners[r]] & CORNER_LINKS[r] == CORNER_LINKS[r]).then_some(corners)
}

/// The cell terms of every cell of the bodies with a volume term, each at its minimum
/// corner's index (`cell_terms` in the WGSL).
fn cell_terms(p: &KernelParams, layout: &Layout, s: &State, cells: &mut Vec<CellTerm>) {
    cells.resize(s.len(), CellTerm::default());
    cells.par_chunks_mut(CHUNK).enumerate().for_each(|(chunk, cells)| {
        for (t, cell) in cells.iter_mut().enumerate() {
            let i = chunk * CHUNK + t;
            let body = &p.bodies[flags::body_of(s.flags[i])];
            *cell = CellTerm::default();
            if body.volume_stiffness <= 0.0 {
                continue;
            }
            let span = &layout.spans()[flags::body_of(s.flags[i])];
            if span.lattice.as_sparse().is_some() {
                *cell = sparse_cell_term(body, span, s, i);
                continue;
            }
            let lattice = Lattice::cuboid(body.dims);
            let m = lattice.coord(i - body.base as usize);
            if m.cmplt(high_corner(body)).all() {
                *cell = box_cell_term(body, &lattice, s, m);
            }
        }
    });
}

/// The largest minimum corner of a cell, + 1 (a cell's minimum corner m has m < this).
fn high_corner(body: &BodyParams) -> IVec3 {
    IVec3::new(body.dims[0] as i32, body.dims[1] as i32, body.dims[2] as i32) - 1
}

/// Σ over the intact cells of particle `i` (of a body with a volume term), in the order of its
/// corner number q in them, of `f(cell's minimum corner, q)`.
pub(crate) fn over_cells(
    p: &KernelParams,
    layout: &Layout,
    s: &State,
    cells: &[CellTerm],
    i: usize,
    mut f: impl FnMut(usize, usize) -> Vec3,
) -> Vec3 {
    let body = &p.bodies[flags::body_of(s.flags[i])];
    let span = &layout.spans()[flags::body_of(s.flags[i])];
    let mut sum = Vec3::ZERO;
    if span.lattice.as_sparse().is_some() {
        // The minimum corner of the cell of which i is corner q: down the cell's edges along
        // x, then y, then z (a missing link: the cell is not intact).
        for q in 0..8 {
            let m = (0..3).filter(|a| (q >> a) & 1 == 1).try_fold(i, |m, a| linked(span, s, m, 2 * a + 1));
            if let Some(m) = m
                && cells[m].intact
            {
                sum += f(m, q);
            }
        }
        return sum;
    }
    let lattice = Lattice::cuboid(body.dims);
    let c = lattice.coord(i - body.base as usize);
    let high = high_corner(body);
    for q in 0..8 {
        let m = c - corner(IVec3::ZERO, q);
        if m.cmplt(IVec3::ZERO).any() || m.cmpge(high).any() {
            continue;
        }
        let m = body.base as usize + lattice.index(m);
        if cells[m].intact {
            sum += f(m, q);
        }
    }
    sum
}

/// The volume force on particle `i` (of a body with a volume term), gathered over its cells.
fn particle_force(p: &KernelParams, layout: &Layout, s: &State, cells: &[CellTerm], i: usize) -> Vec3 {
    let body = &p.bodies[flags::body_of(s.flags[i])];
    over_cells(p, layout, s, cells, i, |m, q| corner_force(body, &cells[m], q))
}

/// Adds each moving particle's volume force × its inverse mass to its acceleration; `cells`
/// is scratch for the cell terms.
pub(crate) fn volume_forces(
    p: &KernelParams,
    layout: &Layout,
    sleep: Sleep<'_>,
    s: &State,
    cells: &mut Vec<CellTerm>,
    acc: &mut Accelerations,
) {
    cell_terms(p, layout, s, cells);
    let cells = &cells[..];
    let [ax, ay, az] = acc;
    ax.par_chunks_mut(CHUNK).zip(ay.par_chunks_mut(CHUNK)).zip(az.par_chunks_mut(CHUNK)).enumerate().for_each(
        |(chunk, ((ax, ay), az))| {
            for t in 0..ax.len() {
                let i = chunk * CHUNK + t;
                let im = s.inv_mass[i];
                let f = s.flags[i];
                if f & flags::ACTIVE == 0 || im == 0.0 || sleep.asleep(i) {
                    continue;
                }
                if p.bodies[flags::body_of(f)].volume_stiffness <= 0.0 {
                    continue;
                }
                let force = particle_force(p, layout, s, cells, i);
                ax[t] += force.x * im;
                ay[t] += force.y * im;
                az[t] += force.z * im;
            }
        },
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::{FULL_MASK, OFFSETS};

    /// Every cell's 24 links (12 edges, 12 face diagonals), found from the geometry: each pair
    /// of corners one edge or one face diagonal apart, owned once by exactly one corner.
    #[test]
    fn corner_links_are_the_cells_edges_and_face_diagonals_once_each() {
        let mut owned = 0;
        for r in 0..8 {
            for t in 0..8 {
                let d = corner(IVec3::ZERO, t) - corner(IVec3::ZERO, r);
                let n2 = d.length_squared();
                // Each pair once: from the end whose offset's first non-zero component is +1.
                let first = [d.x, d.y, d.z].into_iter().find(|&c| c != 0);
                if !(n2 == 1 || n2 == 2) || first != Some(1) {
                    continue;
                }
                let k = OFFSETS.iter().position(|o| IVec3::from_array(*o) == d).unwrap();
                assert_ne!(CORNER_LINKS[r] & (1 << k), 0, "corner {r} owns slot {k} to corner {t}");
                owned += 1;
            }
        }
        assert_eq!(owned, 24);
        assert_eq!(CORNER_LINKS.iter().map(|m| m.count_ones()).sum::<u32>(), 24);
        assert!(CORNER_LINKS.iter().all(|m| m & !FULL_MASK == 0));
    }
}
