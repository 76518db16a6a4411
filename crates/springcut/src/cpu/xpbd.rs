//! CPU twin of `shaders/xpbd_predict.wgsl`, `xpbd_project.wgsl` and `xpbd_finish.wgsl`: the
//! same colours in the same order and the same arithmetic per link. Within a colour no two
//! links share a particle, so the corrections are computed in parallel from the positions and
//! then applied.

use glam::IVec3;
use rayon::prelude::*;

use crate::lattice::{self, Layout, OFFSETS};
use crate::state::{State, flags};
use crate::uniforms::KernelParams;

/// Links per particle with a multiplier: the even slots.
pub(crate) const LINKS: usize = 12;
/// Link colours (two per direction).
pub(crate) const COLOURS: u32 = 24;
/// Particles from which a colour's links are evaluated in parallel.
const PARALLEL_FROM: usize = 8192;

/// The XPBD working state: positions at the start of the step and one multiplier per link.
#[derive(Debug, Clone)]
pub(crate) struct Xpbd {
    pub(crate) prev: [Vec<f32>; 3],
    pub(crate) lambda: Vec<f32>,
    /// One colour's corrections, kept between colours so no sweep allocates.
    updates: Vec<Update>,
}

/// (i, j, multiplier slot, Δλ, ∇C) of one link.
type Update = (usize, usize, usize, f32, [f32; 3]);

impl Xpbd {
    pub(crate) fn new(n: usize) -> Self {
        Self { prev: [vec![0.0; n], vec![0.0; n], vec![0.0; n]], lambda: vec![0.0; n * LINKS], updates: Vec::new() }
    }
}

/// Mirrors `xpbd_colour_of` in `shaders/common/lattice.wgsl`.
pub(crate) fn colour_of(c: IVec3, k: usize) -> u32 {
    let o = OFFSETS[k];
    let axis = if o[0] != 0 {
        0
    } else if o[1] != 0 {
        1
    } else {
        2
    };
    let parity = ((c[axis] / o[axis].abs()) as u32) & 1;
    k as u32 + parity
}

pub(crate) fn predict(p: &KernelParams, s: &mut State, acc: &[Vec<f32>; 3], x: &mut Xpbd) {
    let dt = p.dt;
    x.lambda.par_iter_mut().for_each(|l| *l = 0.0);
    for axis in 0..3 {
        x.prev[axis].copy_from_slice(&s.pos[axis]);
    }
    let State { pos, vel, inv_mass, flags: f, .. } = s;
    super::chunks(pos, vel).for_each(|c| {
        for t in 0..c.x[0].len() {
            let i = c.base + t;
            if inv_mass[i] == 0.0 || f[i] & flags::ACTIVE == 0 {
                continue;
            }
            for axis in 0..3 {
                let v = c.v[axis][t] + acc[axis][i] * dt;
                c.v[axis][t] = v;
                c.x[axis][t] += v * dt;
            }
        }
    });
}

pub(crate) fn project(p: &KernelParams, layout: &Layout, s: &mut State, x: &mut Xpbd, colour: u32) {
    let k = (colour & !1) as usize;
    let family = lattice::family(k) as usize;
    let dt = p.dt;
    let (pos, prev, lambda, updates) = (&s.pos, &x.prev, &x.lambda, &mut x.updates);
    let (masks, fl, inv_mass) = (&s.masks, &s.flags, &s.inv_mass);
    let link = |i: usize| {
        if fl[i] & flags::ACTIVE == 0 {
            return None;
        }
        // Colours follow the body's own coordinates: links of a colour still share no particle.
        let (b, c) = layout.coord(i);
        let (span, body) = (&layout.spans()[b], &p.bodies[b]);
        let lattice = &span.lattice;
        // A weighted body's link has its share of the family's stiffness and damping
        // (compliance 1 / (w·k)); w is a power of two, so w·k and w·c are exact.
        let weight = if body.weighted != 0 { lattice.link_weight(c, k) } else { 1.0 };
        let stiffness = weight * body.stiffness[family];
        if stiffness <= 0.0 || colour_of(c, k) != colour || (masks[i] >> k) & 1 == 0 {
            return None;
        }
        let j = super::slots::neighbour(span, i, c, k)?;
        let alpha = 1.0 / (stiffness * dt * dt);
        let gamma = (weight * body.damping[family]) / (stiffness * dt);
        let rest = body.rest[family];
        let w = inv_mass[i] + inv_mass[j];
        if w == 0.0 || fl[j] & flags::ACTIVE == 0 {
            return None;
        }
        let d = [pos[0][i] - pos[0][j], pos[1][i] - pos[1][j], pos[2][i] - pos[2][j]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if len == 0.0 {
            return None;
        }
        let inv = 1.0 / len;
        let g = [d[0] * inv, d[1] * inv, d[2] * inv];
        let moved: [f32; 3] = std::array::from_fn(|a| (pos[a][i] - prev[a][i]) - (pos[a][j] - prev[a][j]));
        let rate = g[0] * moved[0] + g[1] * moved[1] + g[2] * moved[2];
        let slot = i * LINKS + k / 2;
        let lam = lambda[slot];
        let dl = (-(len - rest) - alpha * lam - gamma * rate) / ((1.0 + gamma) * w + alpha);
        Some((i, j, slot, dl, g))
    };
    // 24 colours × iterations per step: small bodies are not worth a parallel pass each.
    updates.clear();
    if s.len() >= PARALLEL_FROM {
        updates.par_extend((0..s.len()).into_par_iter().filter_map(link));
    } else {
        updates.extend((0..s.len()).filter_map(link));
    }
    for &(i, j, slot, dl, g) in x.updates.iter() {
        x.lambda[slot] += dl;
        let (wi, wj) = (s.inv_mass[i], s.inv_mass[j]);
        for a in 0..3 {
            s.pos[a][i] += g[a] * (wi * dl);
            s.pos[a][j] -= g[a] * (wj * dl);
        }
    }
}

pub(crate) fn finish(p: &KernelParams, s: &mut State, x: &Xpbd) {
    let inv_dt = 1.0 / p.dt;
    let State { pos, vel, inv_mass, flags: f, .. } = s;
    super::chunks(pos, vel).for_each(|c| {
        for t in 0..c.x[0].len() {
            let i = c.base + t;
            if inv_mass[i] == 0.0 || f[i] & flags::ACTIVE == 0 {
                continue;
            }
            for axis in 0..3 {
                c.v[axis][t] = (c.x[axis][t] - x.prev[axis][i]) * inv_dt;
            }
        }
    });
}
