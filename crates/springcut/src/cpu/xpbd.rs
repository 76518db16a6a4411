//! CPU twin of `shaders/xpbd_predict.wgsl`, `xpbd_project.wgsl`, `xpbd_volume.wgsl` and
//! `xpbd_finish.wgsl`: the same colours in the same order and the same arithmetic per link and
//! per cell. Within a colour no two links (no two cells) share a particle, so the corrections
//! are computed in parallel from the positions and then applied.

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use super::volume_forces::{cof_gradient, cross, dot, gradient, intact_cell};
use crate::lattice::{self, Layout, OFFSETS};
use crate::state::{State, flags};
use crate::uniforms::KernelParams;

/// Links per particle with a multiplier: the even slots.
pub(crate) const LINKS: usize = 12;
/// Multipliers per particle (`XPBD_MULTIPLIERS` in `shaders/common/params.wgsl`): its 12
/// links' and, in slot [`CELL`], that of the cell whose minimum corner it is.
pub(crate) const MULTIPLIERS: usize = LINKS + 1;
/// The multiplier slot of a particle's cell (its volume constraint).
const CELL: usize = LINKS;
/// Link colours (two per direction; `XPBD_LINK_COLOURS` in the WGSL).
pub(crate) const COLOURS: u32 = 24;
/// Cell colours: the parities of the minimum corner's three coordinates. Two cells of a colour
/// have minimum corners an even, non-zero distance apart on some axis, so they share no corner.
pub(crate) const CELL_COLOURS: u32 = 8;
/// Particles from which a colour's links are evaluated in parallel.
const PARALLEL_FROM: usize = 8192;

/// The XPBD working state: positions at the start of the step and one multiplier per link and
/// per cell ([`MULTIPLIERS`] per particle).
#[derive(Debug, Clone)]
pub(crate) struct Xpbd {
    pub(crate) prev: [Vec<f32>; 3],
    pub(crate) lambda: Vec<f32>,
    /// One colour's corrections, kept between colours so no sweep allocates.
    updates: Vec<Update>,
    /// One cell colour's corrections, likewise.
    cell_updates: Vec<CellUpdate>,
}

/// (i, j, multiplier slot, Δλ, ∇C) of one link.
type Update = (usize, usize, usize, f32, [f32; 3]);

/// (minimum corner, the 8 corners, Δλ, ∇_r C of each corner) of one cell.
type CellUpdate = (usize, [usize; 8], f32, [Vec3; 8]);

/// Bytes of one cell's correction (one cell colour's are kept between colours).
pub(crate) const CELL_UPDATE_BYTES: u64 = std::mem::size_of::<CellUpdate>() as u64;

impl Xpbd {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            prev: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            lambda: vec![0.0; n * MULTIPLIERS],
            updates: Vec::new(),
            cell_updates: Vec::new(),
        }
    }
}

/// Mirrors `xpbd_cell_colour` in `shaders/xpbd_volume.wgsl`: the colour of the cell with
/// minimum corner `m`.
pub(crate) fn cell_colour_of(m: IVec3) -> u32 {
    (m.x & 1) as u32 + 2 * (m.y & 1) as u32 + 4 * (m.z & 1) as u32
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

/// `shaders/xpbd_walls.wgsl`: each moving particle's position clamped into the room, after each
/// sweep (the walls as constraints inside the solve).
pub(crate) fn walls(p: &KernelParams, s: &mut State) {
    let State { pos, inv_mass, flags: f, .. } = s;
    for (a, axis) in pos.iter_mut().enumerate() {
        let (lo, hi) = (p.room_min[a], p.room_max[a]);
        for (i, x) in axis.iter_mut().enumerate() {
            if inv_mass[i] != 0.0 && f[i] & flags::ACTIVE != 0 {
                *x = x.clamp(lo, hi);
            }
        }
    }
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
        let slot = i * MULTIPLIERS + k / 2;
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

/// One colour of a sweep over the cells' volume constraints C = J − 1 (after the link colours,
/// only for bodies with a volume term): compliance α̃ = 1/(κV₀·dt²), damping
/// γ = c_V/(κV₀·dt) as the links' γ = c/(k·dt), and
/// Δλ = (−C − α̃λ − γ·∇C·(x − x_prev)) / ((1 + γ)·Σ_r w_r|∇_r C|² + α̃), x_r += w_r·∇_r C·Δλ
/// with ∇_r C = cof(F)·g_r (`volume_forces`). A cell counts while intact (its 24 links
/// alive); its multiplier sits in its minimum corner's slot [`CELL`].
pub(crate) fn project_cells(p: &KernelParams, layout: &Layout, s: &mut State, x: &mut Xpbd, colour: u32) {
    let dt = p.dt;
    let (prev, lambda, updates) = (&x.prev, &x.lambda, &mut x.cell_updates);
    let state = &*s;
    let (pos, fl, inv_mass) = (&state.pos, &state.flags, &state.inv_mass);
    let cell = |i: usize| {
        if fl[i] & flags::ACTIVE == 0 {
            return None;
        }
        let (b, c) = layout.coord(i);
        let body = &p.bodies[b];
        if body.volume_stiffness <= 0.0 || cell_colour_of(c) != colour {
            return None;
        }
        let corners = intact_cell(body, &layout.spans()[b], state, i, c)?;
        let at = |q: usize| Vec3::new(pos[0][q], pos[1][q], pos[2][q]);
        let xs: [Vec3; 8] = std::array::from_fn(|r| at(corners[r]));
        let inv4p = 1.0 / (4.0 * body.rest[0]);
        let [f0, f1, f2] = gradient(&xs, inv4p);
        // The columns of cof(F): ∂J/∂F.
        let cof = [cross(f1, f2), cross(f2, f0), cross(f0, f1)];
        let j = dot(f0, cof[0]);
        let grads: [Vec3; 8] = std::array::from_fn(|r| cof_gradient(&cof, r, inv4p));
        let (mut rate, mut w) = (0.0f32, 0.0f32);
        for r in 0..8 {
            let q = corners[r];
            let wq = if fl[q] & flags::ACTIVE != 0 { inv_mass[q] } else { 0.0 };
            let moved = xs[r] - Vec3::new(prev[0][q], prev[1][q], prev[2][q]);
            rate += dot(grads[r], moved);
            w += wq * dot(grads[r], grads[r]);
        }
        if w == 0.0 {
            return None;
        }
        let alpha = 1.0 / (body.volume_stiffness * dt * dt);
        let gamma = body.volume_damping / (body.volume_stiffness * dt);
        let lam = lambda[i * MULTIPLIERS + CELL];
        let dl = (-(j - 1.0) - alpha * lam - gamma * rate) / ((1.0 + gamma) * w + alpha);
        Some((i, corners, dl, grads))
    };
    updates.clear();
    if s.len() >= PARALLEL_FROM {
        updates.par_extend((0..s.len()).into_par_iter().filter_map(cell));
    } else {
        updates.extend((0..s.len()).filter_map(cell));
    }
    for &(i, corners, dl, grads) in x.cell_updates.iter() {
        x.lambda[i * MULTIPLIERS + CELL] += dl;
        for (r, &q) in corners.iter().enumerate() {
            let wq = if s.flags[q] & flags::ACTIVE != 0 { s.inv_mass[q] } else { 0.0 };
            let g = grads[r];
            s.pos[0][q] += g.x * (wq * dl);
            s.pos[1][q] += g.y * (wq * dl);
            s.pos[2][q] += g.z * (wq * dl);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BodyDesc, Material, Scene};

    /// One cell (a 2×2×2 body) compressed by 0.9 on every axis about its centre, at rest: F =
    /// 0.9·I, J = 0.729, cof(F) = 0.81·I, so ∇_r C = 0.81·(±1, ±1, ±1)/(4p) and, with no motion
    /// since the step began and λ = 0, Δλ = (1 − J) / ((1 + γ)·Σ_r w_r|∇_r C|² + α̃). One
    /// projection of colour 0 gives exactly that, moves each corner by w_r·∇_r C·Δλ (outwards)
    /// and stores Δλ in the minimum corner's cell slot; the other colours have no cell.
    #[test]
    fn one_cell_projection_is_the_hand_computed_step() {
        let (p, dt) = (0.1f32, 0.01f32);
        let material = Material::elastic(1.0e5, 0.45, 1000.0).with_viscosity(50.0);
        let mut scene = Scene::new(BodyDesc::cuboid([p; 3], p).unwrap().with_material(material));
        scene.sim.dt = dt;
        let layout = scene.layout().unwrap();
        let params = KernelParams::new(&scene, &layout);
        let mut s = State::from_scene(&scene, &layout);
        assert_eq!(s.len(), 8);
        let centre: Vec3 = (0..8).map(|i| s.position(i)).sum::<Vec3>() / 8.0;
        for i in 0..8 {
            let x = centre + (s.position(i) - centre) * 0.9;
            for a in 0..3 {
                s.pos[a][i] = x[a];
            }
        }
        let mut x = Xpbd::new(8);
        for a in 0..3 {
            x.prev[a].copy_from_slice(&s.pos[a]);
        }
        let before: Vec<Vec3> = (0..8).map(|i| s.position(i)).collect();
        for colour in 1..CELL_COLOURS {
            project_cells(&params, &layout, &mut s, &mut x, colour);
        }
        assert!((0..8).all(|i| s.position(i) == before[i]), "only colour 0 has a cell");
        project_cells(&params, &layout, &mut s, &mut x, 0);

        let body = &params.bodies[0];
        let (kv, cv) = (body.volume_stiffness as f64, body.volume_damping as f64);
        assert!(kv > 0.0 && cv > 0.0);
        let (p, dt) = (p as f64, dt as f64);
        let alpha = 1.0 / (kv * dt * dt);
        let gamma = cv / (kv * dt);
        let g = 0.81 / (4.0 * p); // each component of ∇_r C, up to its sign
        let w: f64 = (0..8).map(|r| s.inv_mass[r] as f64 * 3.0 * g * g).sum();
        let expected = (1.0 - 0.729) / ((1.0 + gamma) * w + alpha);
        let dl = x.lambda[CELL] as f64;
        assert!((dl - expected).abs() <= 1e-5 * expected, "Δλ {dl} vs {expected}");
        assert!(x.lambda.iter().enumerate().all(|(k, &l)| k == CELL || l == 0.0));
        for r in 0..8 {
            let sign = Vec3::new(
                if r & 1 == 1 { 1.0 } else { -1.0 },
                if (r >> 1) & 1 == 1 { 1.0 } else { -1.0 },
                if r >> 2 == 1 { 1.0 } else { -1.0 },
            );
            let step = sign.as_dvec3() * (s.inv_mass[r] as f64 * g * expected);
            let moved = (s.position(r) - before[r]).as_dvec3();
            assert!((moved - step).length() <= 1e-4 * step.length(), "corner {r}: moved {moved}, expected {step}");
        }
    }
}
