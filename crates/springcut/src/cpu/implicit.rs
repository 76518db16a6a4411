//! CPU twin of the implicit-Euler kernels (`implicit_rhs`, `cg_apply`, `cg_reduce`,
//! `cg_update`, `cg_direction`, `implicit_finish`): the same arithmetic per particle, and the
//! reductions add in the GPU's order (256 strided partial sums, then a tree), so both engines
//! take the same CG steps.

use glam::Vec3;
use rayon::prelude::*;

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
/// (Jacobi), Δv = 0, and the CG scalars for r·z.
pub(crate) fn implicit_rhs(p: &KernelParams, l: &Layout, state: &State, acc: &[Vec<f32>; 3], x: &mut Implicit) {
    let dt = p.dt;
    x.r.par_iter_mut().enumerate().for_each(|(i, b)| {
        *b = Vec3::ZERO;
        if !free(state, i) {
            return;
        }
        let vi = Vec3::new(state.vel[0][i], state.vel[1][i], state.vel[2][i]);
        let mut kv = Vec3::ZERO;
        over_links(p, l, state, i, |j, u, g, k, _| {
            let vj = Vec3::new(state.vel[0][j], state.vel[1][j], state.vel[2][j]);
            kv += link(vi - vj, u, g, k, 0.0, 1.0);
        });
        let a = Vec3::new(acc[0][i], acc[1][i], acc[2][i]);
        *b = dt * (a * (1.0 / state.inv_mass[i]) - dt * kv);
    });
    x.dv.iter_mut().for_each(|v| *v = Vec3::ZERO);
    x.p.par_iter_mut().enumerate().for_each(|(i, z)| *z = x.r[i] * jacobi(p, state, i));
    x.dots.par_iter_mut().enumerate().for_each(|(i, d)| *d = dot(x.r[i], x.p[i]));
    let sum = reduce(&x.dots);
    x.cg = crate::uniforms::CgScalars { rr: sum, rr0: sum, done: (sum == 0.0) as u32, ..Default::default() };
}

/// At most `iterations` CG iterations (`cg_apply`, `cg_reduce`, `cg_update`, `cg_reduce`,
/// `cg_direction` each), until the residual fell by the tolerance.
pub(crate) fn conjugate_gradient(p: &KernelParams, l: &Layout, state: &State, x: &mut Implicit, iterations: u32) {
    let dt = p.dt;
    let tol = p.tolerance;
    for _ in 0..iterations {
        if x.cg.done == 1 {
            break; // α = 0 from here on: the GPU's remaining iterations change nothing
        }
        // Ap and p·Ap.
        let (pv, drag) = (&x.p, p.drag);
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
            *y = sum;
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
