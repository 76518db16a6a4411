//! CPU twin of the implicit-Euler kernels (`implicit_rhs`, `cg_apply`, `cg_reduce`,
//! `cg_update`, `cg_direction`, `implicit_finish`): the same arithmetic per particle, and the
//! reductions add in the GPU's order (256 strided partial sums, then a tree), so both engines
//! take the same CG steps.
//!
//! The volume term is implicit too, in its Gauss–Newton form: a cell's stiffness block is
//! κV₀·∇J ∇Jᵀ and its damping block c_V·∇J ∇Jᵀ (∇J over its 8 corners at the step's start,
//! positive semi-definite however crushed or inverted the cell is; the exact Hessian adds
//! κV₀(J − 1)·∇²J, which is indefinite). So the stable step no longer depends on κ, which grows
//! without bound as ν → 1/2. Each product computes every intact cell's Σ_r ∇_r J·p_r once
//! (`cell_sums`, at its minimum corner) and each particle gathers ∇_q J·(coefficient·sum) over
//! its cells in the order of its corner number q, ∇J from the volume pass's cell terms: the
//! GPU's `cg_cell_sums` and `cg_apply`, the same operations in the same order.

use glam::Vec3;
use rayon::prelude::*;

use super::volume_forces::{CellTerm, cell_corners, corner_gradient, over_cells};
use crate::lattice::{self, Layout, SLOTS};
use crate::state::{State, flags};
use crate::uniforms::KernelParams;

/// Threads of the GPU reduction (`REDUCE` in `shaders/cg_reduce.wgsl`).
const REDUCE: usize = 256;

/// The solver's vectors and scalars (`struct CgScalars` in `shaders/common/params.wgsl`).
#[derive(Debug, Clone)]
pub(crate) struct Implicit {
    dv: Vec<Vec3>,
    r: Vec<Vec3>,
    p: Vec<Vec3>,
    ap: Vec<Vec3>,
    dots: Vec<f32>,
    /// Per cell (at its minimum corner), Σ_r ∇_r J·(the vector being multiplied).
    cell_sums: Vec<f32>,
    /// The velocities as vectors, for the right-hand side's cell sums (kept between steps).
    velocities: Vec<Vec3>,
    /// Per particle, the axes the solve holds on a wall (0) and leaves free (1): `wall_filter`.
    filter: Vec<Vec3>,
    pub(crate) cg: crate::uniforms::CgScalars,
}

impl Implicit {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            dv: vec![Vec3::ZERO; n],
            r: vec![Vec3::ZERO; n],
            p: vec![Vec3::ZERO; n],
            ap: vec![Vec3::ZERO; n],
            dots: vec![0.0; n],
            cell_sums: Vec::new(),
            velocities: Vec::new(),
            filter: vec![Vec3::ONE; n],
            cg: Default::default(),
        }
    }
}

/// Mirrors `implicit_link` in `shaders/common/params.wgsl`.
fn link(d: Vec3, u: Vec3, g: f32, k: f32, c: f32, dt: f32) -> Vec3 {
    let ud = u.x * d.x + u.y * d.y + u.z * d.z;
    let along = ud * u;
    (dt * c) * along + (dt * dt * k) * (along + g * (d - along))
}

fn position(s: &State, i: usize) -> Vec3 {
    Vec3::new(s.pos[0][i], s.pos[1][i], s.pos[2][i])
}

/// Σ over particle i's alive links of `f(j, u, g, stiffness, damping)`, in slot order, with a
/// weighted body's link stiffness and damping × its weight.
fn over_links(p: &KernelParams, layout: &Layout, s: &State, i: usize, mut f: impl FnMut(usize, Vec3, f32, f32, f32)) {
    let (b, c) = layout.coord(i);
    let (span, body) = (&layout.spans()[b], &p.bodies[b]);
    let l = &span.lattice;
    let weighted = body.weighted != 0;
    let xi = position(s, i);
    for k in 0..SLOTS {
        if (s.masks[i] >> k) & 1 == 0 {
            continue;
        }
        let Some(j) = super::slots::neighbour(span, i, c, k) else { continue };
        let family = lattice::family(k) as usize;
        let e = position(s, j) - xi;
        let len = (e.x * e.x + e.y * e.y + e.z * e.z).sqrt();
        if len == 0.0 {
            continue;
        }
        let u = e * (1.0 / len);
        let g = (1.0 - body.rest[family] / len).max(0.0);
        // A weighted body's link has its share of the family's stiffness and damping.
        let w = if weighted { l.link_weight(c, k) } else { 1.0 };
        f(j, u, g, w * body.stiffness[family], w * body.damping[family]);
    }
}

fn free(s: &State, i: usize) -> bool {
    s.inv_mass[i] != 0.0 && s.flags[i] & flags::ACTIVE != 0
}

/// The axes along which a particle at `x` with velocity `v` and acceleration `a` rests on a
/// wall of the room during the solve (Baraff and Witkin's filter): at or beyond it, and pushed
/// into it or not moving away. Per axis 1 free, 0 held (`wall_filter` in
/// `shaders/common/jacobi.wgsl`, which says why).
fn wall_filter(p: &KernelParams, x: Vec3, v: Vec3, a: Vec3) -> Vec3 {
    let (lo, hi) = (Vec3::from_array(p.room_min), Vec3::from_array(p.room_max));
    Vec3::from_array(std::array::from_fn(|k| {
        let low = x[k] <= lo[k] && (a[k] < 0.0 || v[k] <= 0.0);
        let high = x[k] >= hi[k] && (a[k] > 0.0 || v[k] >= 0.0);
        if low || high { 0.0 } else { 1.0 }
    }))
}

/// Per cell, at its minimum corner's index, Σ_r ∇_r J·`values`[corner r] over its 8 corners in
/// corner order (J̇ for the velocities; a cell's part of the CG product for a direction); 0 for
/// a cell not intact and a particle that is no cell's minimum corner. Empty without a volume
/// term (`cells` empty).
fn cell_sums(p: &KernelParams, l: &Layout, s: &State, cells: &[CellTerm], values: &[Vec3], out: &mut Vec<f32>) {
    out.resize(cells.len(), 0.0);
    out.par_iter_mut().enumerate().with_min_len(1024).for_each(|(m, o)| {
        *o = 0.0;
        let cell = &cells[m];
        let body = &p.bodies[flags::body_of(s.flags[m])];
        if !cell.intact() || body.volume_stiffness <= 0.0 {
            return;
        }
        let Some(corners) = cell_corners(p, l, s, m) else { return };
        let mut sum = 0.0f32;
        for (r, &j) in corners.iter().enumerate() {
            sum += dot(corner_gradient(body, cell, r), values[j]);
        }
        *o = sum;
    });
}

/// Particle i's part of a volume product: Σ over its cells of ∇_q J·(`coefficient`·sum).
fn volume_row(
    p: &KernelParams,
    l: &Layout,
    s: &State,
    cells: &[CellTerm],
    sums: &[f32],
    i: usize,
    coefficient: f32,
) -> Vec3 {
    let body = &p.bodies[flags::body_of(s.flags[i])];
    over_cells(p, l, s, cells, i, |m, q| corner_gradient(body, &cells[m], q) * (coefficient * sums[m]))
}

/// The Jacobi preconditioner's inverse diagonal: 1 / (m·(1 + dt·drag)), the mass part of the
/// matrix (1 for pinned and inactive particles, whose rows are the identity). Without it, one
/// CG step scales every body's Δv by one α, too much for heavy particles and too little for
/// light ones, and a few iterations on bodies of unequal masses gain energy; with it, a rigid
/// motion (gravity) is exact after the first (`jacobi` in `shaders/common/params.wgsl`).
fn jacobi(p: &KernelParams, s: &State, i: usize) -> f32 {
    if free(s, i) { s.inv_mass[i] / (1.0 + p.dt * p.drag) } else { 1.0 }
}

fn dot(a: Vec3, b: Vec3) -> f32 {
    a.x * b.x + a.y * b.y + a.z * b.z
}

/// The sum of `dots` in the GPU's order.
fn reduce(dots: &[f32]) -> f32 {
    let mut partial = [0.0f32; REDUCE];
    for (t, slot) in partial.iter_mut().enumerate() {
        let mut s = 0.0f32;
        let mut i = t;
        while i < dots.len() {
            s += dots[i];
            i += REDUCE;
        }
        *slot = s;
    }
    let mut stride = REDUCE / 2;
    while stride > 0 {
        for t in 0..stride {
            partial[t] += partial[t + stride];
        }
        stride /= 2;
    }
    partial[0]
}

/// `implicit_rhs` and the first `cg_reduce`: b = dt·(m·a − dt·K·v), r = b, p = z = D⁻¹·r
/// (Jacobi), Δv = 0, and the CG scalars for r·z. K has the links' and the cells' blocks
/// (`cells`: the volume pass's cell terms at these positions; empty without a volume term).
pub(crate) fn implicit_rhs(
    p: &KernelParams,
    l: &Layout,
    state: &State,
    acc: &[Vec<f32>; 3],
    cells: &[CellTerm],
    x: &mut Implicit,
) {
    let dt = p.dt;
    if !cells.is_empty() {
        x.velocities.clear();
        x.velocities.extend((0..state.len()).map(|i| Vec3::new(state.vel[0][i], state.vel[1][i], state.vel[2][i])));
    }
    cell_sums(p, l, state, cells, &x.velocities, &mut x.cell_sums);
    let sums = &x.cell_sums;
    x.r.par_iter_mut().zip(x.filter.par_iter_mut()).enumerate().for_each(|(i, (b, filter))| {
        *b = Vec3::ZERO;
        *filter = Vec3::ONE;
        if !free(state, i) {
            return;
        }
        let vi = Vec3::new(state.vel[0][i], state.vel[1][i], state.vel[2][i]);
        let mut kv = Vec3::ZERO;
        over_links(p, l, state, i, |j, u, g, k, _| {
            let vj = Vec3::new(state.vel[0][j], state.vel[1][j], state.vel[2][j]);
            kv += link(vi - vj, u, g, k, 0.0, 1.0);
        });
        let stiffness = p.bodies[flags::body_of(state.flags[i])].volume_stiffness;
        if !cells.is_empty() && stiffness > 0.0 {
            kv += volume_row(p, l, state, cells, sums, i, stiffness);
        }
        let a = Vec3::new(acc[0][i], acc[1][i], acc[2][i]);
        *filter = wall_filter(p, position(state, i), vi, a);
        *b = dt * (a * (1.0 / state.inv_mass[i]) - dt * kv) * *filter;
    });
    // A held axis ends the step at rest on the wall (Δv = −v there; the others start at 0).
    let (dv, filter) = (&mut x.dv, &x.filter);
    dv.par_iter_mut().enumerate().for_each(|(i, d)| {
        let v = Vec3::new(state.vel[0][i], state.vel[1][i], state.vel[2][i]);
        *d = -v * (Vec3::ONE - filter[i]);
    });
    x.p.par_iter_mut().enumerate().for_each(|(i, z)| *z = x.r[i] * jacobi(p, state, i));
    x.dots.par_iter_mut().enumerate().for_each(|(i, d)| *d = dot(x.r[i], x.p[i]));
    let sum = reduce(&x.dots);
    x.cg = crate::uniforms::CgScalars { rr: sum, rr0: sum, done: (sum == 0.0) as u32, ..Default::default() };
}

/// At most `iterations` CG iterations (`cg_apply`, `cg_reduce`, `cg_update`, `cg_reduce`,
/// `cg_direction` each), until the residual fell by the tolerance.
pub(crate) fn conjugate_gradient(
    p: &KernelParams,
    l: &Layout,
    state: &State,
    cells: &[CellTerm],
    x: &mut Implicit,
    iterations: u32,
) {
    let dt = p.dt;
    let tol = p.tolerance;
    for _ in 0..iterations {
        if x.cg.done == 1 {
            break; // α = 0 from here on: the GPU's remaining iterations change nothing
        }
        // Ap and p·Ap.
        cell_sums(p, l, state, cells, &x.p, &mut x.cell_sums);
        let (pv, drag, sums, filter) = (&x.p, p.drag, &x.cell_sums, &x.filter);
        x.ap.par_iter_mut().enumerate().for_each(|(i, y)| {
            let vi = pv[i];
            if !free(state, i) {
                *y = vi;
                return;
            }
            let mut sum = vi * ((1.0 / state.inv_mass[i]) * (1.0 + dt * drag));
            over_links(p, l, state, i, |j, u, g, k, c| {
                sum += link(vi - pv[j], u, g, k, c, dt);
            });
            let body = &p.bodies[flags::body_of(state.flags[i])];
            if !cells.is_empty() && body.volume_stiffness > 0.0 {
                let coefficient = dt * body.volume_damping + dt * dt * body.volume_stiffness;
                sum += volume_row(p, l, state, cells, sums, i, coefficient);
            }
            // The axes held on a wall stay out of the solve.
            *y = sum * filter[i];
        });
        x.dots.par_iter_mut().enumerate().for_each(|(i, d)| {
            let (v, y) = (x.p[i], x.ap[i]);
            *d = v.x * y.x + v.y * y.y + v.z * y.z;
        });
        let pap = reduce(&x.dots);
        x.cg.pap = pap;
        x.cg.alpha = if x.cg.done == 1 || pap <= 0.0 { 0.0 } else { x.cg.rr / pap };
        let alpha = x.cg.alpha;
        // Update.
        for i in 0..state.len() {
            x.dv[i] += alpha * x.p[i];
            let ri = x.r[i] - alpha * x.ap[i];
            x.r[i] = ri;
            x.dots[i] = dot(ri, ri * jacobi(p, state, i));
        }
        let sum = reduce(&x.dots);
        x.cg.iterations += 1;
        x.cg.beta = if x.cg.rr <= 0.0 { 0.0 } else { sum / x.cg.rr };
        x.cg.rr = sum;
        if sum <= tol * tol * x.cg.rr0 {
            x.cg.done = 1;
            x.cg.beta = 0.0;
        }
        // Direction.
        let beta = x.cg.beta;
        for i in 0..state.len() {
            x.p[i] = x.r[i] * jacobi(p, state, i) + beta * x.p[i];
        }
    }
}

/// `implicit_finish`: v += Δv, x += dt·v (the walls and force passes follow, as for every
/// integrator).
pub(crate) fn implicit_finish(p: &KernelParams, s: &mut State, x: &Implicit) {
    let dt = p.dt;
    for i in 0..s.len() {
        if !free(s, i) {
            continue;
        }
        for a in 0..3 {
            let v = s.vel[a][i] + x.dv[i][a];
            s.vel[a][i] = v;
            s.pos[a][i] += v * dt;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::Sleep;
    use crate::cpu::volume_forces::volume_forces;
    use crate::{BodyDesc, Material, Scene};

    /// A ν = 0.45 body (a volume term), its state, params and layout, the particles moved by a
    /// fixed pseudo-random field of `scale` metres; a mesh-free box of 4 × 3 × 3 particles.
    fn body(scale: f32) -> (KernelParams, Layout, State) {
        let body = BodyDesc::cuboid([0.3, 0.2, 0.2], 0.1).unwrap().with_material(Material::elastic(1e5, 0.45, 1000.0));
        let scene = Scene::new(body);
        let layout = scene.layout().unwrap();
        let mut p = KernelParams::new(&scene, &layout);
        p.dt = 1.0;
        let mut s = State::from_scene(&scene, &layout);
        let mut seed = 0x9e37_79b9_u32;
        let mut noise = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            (seed as f32 / u32::MAX as f32 - 0.5) * 2.0 * scale
        };
        for i in 0..s.len() {
            for a in 0..3 {
                s.pos[a][i] += noise();
            }
        }
        (p, layout, s)
    }

    /// The volume term's force on every particle (from the CPU's force pass).
    fn forces(p: &KernelParams, l: &Layout, s: &State, cells: &mut Vec<CellTerm>) -> Vec<Vec3> {
        let mut acc = [vec![0.0; s.len()], vec![0.0; s.len()], vec![0.0; s.len()]];
        let labels = vec![0; s.len()];
        volume_forces(p, l, Sleep::new(p, 0, &labels), s, cells, &mut acc);
        (0..s.len()).map(|i| Vec3::new(acc[0][i], acc[1][i], acc[2][i]) / s.inv_mass[i]).collect()
    }

    /// The product's volume blocks, K·δ with K = Σ cells κV₀·∇J ∇Jᵀ, against the force's
    /// derivative by central differences: the same at rest (where the Gauss–Newton form is the
    /// whole Hessian, J = 1), and against κV₀·∇J·(dJ along δ) by differences of J when deformed.
    #[test]
    fn the_volume_blocks_are_the_forces_derivative() {
        for (scale, exact) in [(0.0, true), (0.01, false)] {
            let (p, l, s) = body(scale);
            let mut cells = Vec::new();
            forces(&p, &l, &s, &mut cells);
            let n = s.len();
            let delta: Vec<Vec3> = (0..n)
                .map(|i| Vec3::new((i % 3) as f32 - 1.0, ((i / 3) % 2) as f32, 0.5 - (i % 5) as f32 * 0.2))
                .collect();
            let mut sums = Vec::new();
            cell_sums(&p, &l, &s, &cells, &delta, &mut sums);
            let stiffness = p.bodies[0].volume_stiffness;
            let k_delta: Vec<Vec3> = (0..n).map(|i| volume_row(&p, &l, &s, &cells, &sums, i, stiffness)).collect();
            let eps = 1e-4f32;
            let moved = |sign: f32| {
                let mut t = s.clone();
                for i in 0..n {
                    for a in 0..3 {
                        t.pos[a][i] += sign * eps * delta[i][a];
                    }
                }
                t
            };
            let (plus, minus) = (moved(1.0), moved(-1.0));
            let want: Vec<Vec3> = if exact {
                // −∂f/∂x·δ by differences of the force.
                let (fp, fm) = (forces(&p, &l, &plus, &mut Vec::new()), forces(&p, &l, &minus, &mut Vec::new()));
                (0..n).map(|i| -(fp[i] - fm[i]) / (2.0 * eps)).collect()
            } else {
                // κV₀·∇_q J·(J(x + εδ) − J(x − εδ))/(2ε), summed over each particle's cells; J by
                // its pressure at rest velocities (pressure = κV₀(J − 1)).
                let (mut cp, mut cm) = (Vec::new(), Vec::new());
                forces(&p, &l, &plus, &mut cp);
                forces(&p, &l, &minus, &mut cm);
                let body = &p.bodies[0];
                (0..n)
                    .map(|i| {
                        over_cells(&p, &l, &s, &cells, i, |m, q| {
                            let dj = (cp[m].pressure() - cm[m].pressure()) / stiffness / (2.0 * eps);
                            corner_gradient(body, &cells[m], q) * (stiffness * dj)
                        })
                    })
                    .collect()
            };
            let largest = want.iter().map(|v| v.length()).fold(0.0, f32::max);
            assert!(largest > 0.0);
            for i in 0..n {
                let off = (k_delta[i] - want[i]).length();
                assert!(off < 2e-3 * largest, "scale {scale}, particle {i}: {} against {}", k_delta[i], want[i]);
            }
        }
    }
}
