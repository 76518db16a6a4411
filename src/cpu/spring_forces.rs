//! CPU twin of `shaders/spring_forces.wgsl`: the acceleration of every particle from its alive
//! links, gravity and drag, and its reach (longest alive link), on the current state.
//!
//! The GPU runs one thread per particle over its 24 slots; here the outer loop runs over rows
//! of the lattice (one x-line each, in parallel) and slots, and the inner loop over the
//! particles of the row. Along a row, slot `k`'s neighbours are the contiguous run
//! `i + offset_k`, so the inner loop reads straight slices and vectorises. Each particle still
//! adds its slots in the order 0..24, the order of the GPU loop, so both sum the same terms in
//! the same order.

use rayon::prelude::*;

use crate::lattice::{self, Lattice, OFFSETS, SLOTS};
use crate::params::GpuParams;
use crate::state::{State, flags};

/// Accelerations, struct of arrays.
pub(crate) type Accelerations = [Vec<f32>; 3];

/// Returns the longest alive link of the body.
pub(crate) fn spring_forces(
    p: &GpuParams,
    lattice: &Lattice,
    s: &State,
    acc: &mut Accelerations,
    reach: &mut [f32],
) -> f32 {
    let [nx, ny, nz] = lattice.dims.map(|d| d as usize);
    let [ax, ay, az] = acc;
    ax.par_chunks_mut(nx)
        .zip(ay.par_chunks_mut(nx))
        .zip(az.par_chunks_mut(nx))
        .zip(reach.par_chunks_mut(nx))
        .enumerate()
        .map(|(row, (((ax, ay), az), reach))| {
            let (iy, iz) = ((row % ny) as i32, (row / ny) as i32);
            let base = row * nx;
            ax.fill(0.0);
            ay.fill(0.0);
            az.fill(0.0);
            reach.fill(0.0);
            for k in 0..SLOTS {
                let [dx, dy, dz] = OFFSETS[k];
                let (jy, jz) = (iy + dy, iz + dz);
                if jy < 0 || jy >= ny as i32 || jz < 0 || jz >= nz as i32 {
                    continue;
                }
                // Particles of this row whose slot-k neighbour lies inside the lattice.
                let lo = (-dx).max(0) as usize;
                let hi = (nx as i32 - dx.max(0)).max(lo as i32) as usize;
                if hi <= lo {
                    continue;
                }
                let family = lattice::family(k) as usize;
                let rest = p.rest[family];
                // XPBD enforces the springs as constraints: here only the reach and body forces.
                let xpbd = p.mode[0] == crate::params::Integrator::Xpbd.code();
                let stiffness = if xpbd { 0.0 } else { p.stiffness_damping[family] };
                let damping = if xpbd { 0.0 } else { p.stiffness_damping[3] };
                let bit = k as u32;
                let i0 = base + lo;
                let j0 = (i0 as isize + lattice.index_offset(k)) as usize;
                let len = hi - lo;
                row_links(
                    Run { i0, j0, len, bit, rest, stiffness, damping },
                    s,
                    (&mut ax[lo..hi], &mut ay[lo..hi], &mut az[lo..hi], &mut reach[lo..hi]),
                );
            }
            finish_row(p, s, base, (ax, ay, az), reach);
            reach.iter().fold(0.0f32, |m, &r| m.max(r))
        })
        .reduce(|| 0.0, f32::max)
}

/// One slot over a contiguous run of a row.
struct Run {
    i0: usize,
    j0: usize,
    len: usize,
    /// The slot's bit: a link's two bits always agree, so the own bit says whether it is alive.
    bit: u32,
    rest: f32,
    stiffness: f32,
    damping: f32,
}

#[inline(always)]
fn row_links(r: Run, s: &State, (fx, fy, fz, reach): (&mut [f32], &mut [f32], &mut [f32], &mut [f32])) {
    let n = r.len;
    let (xi, yi, zi) = (&s.pos[0][r.i0..][..n], &s.pos[1][r.i0..][..n], &s.pos[2][r.i0..][..n]);
    let (xj, yj, zj) = (&s.pos[0][r.j0..][..n], &s.pos[1][r.j0..][..n], &s.pos[2][r.j0..][..n]);
    let (ui, vi, wi) = (&s.vel[0][r.i0..][..n], &s.vel[1][r.i0..][..n], &s.vel[2][r.i0..][..n]);
    let (uj, vj, wj) = (&s.vel[0][r.j0..][..n], &s.vel[1][r.j0..][..n], &s.vel[2][r.j0..][..n]);
    let mi = &s.masks[r.i0..][..n];
    let (fx, fy, fz, reach) = (&mut fx[..n], &mut fy[..n], &mut fz[..n], &mut reach[..n]);
    for t in 0..n {
        let alive = (mi[t] >> r.bit) & 1;
        let (dx, dy, dz) = (xj[t] - xi[t], yj[t] - yi[t], zj[t] - zi[t]);
        let length = (dx * dx + dy * dy + dz * dz).sqrt();
        let inv_length = if length > 0.0 { 1.0 / length } else { 0.0 };
        let (ux, uy, uz) = (dx * inv_length, dy * inv_length, dz * inv_length);
        let closing = (uj[t] - ui[t]) * ux + (vj[t] - vi[t]) * uy + (wj[t] - wi[t]) * uz;
        let f = r.stiffness * (length - r.rest) + r.damping * closing;
        let f = if alive != 0 { f } else { 0.0 };
        let l = if alive != 0 { length } else { 0.0 };
        reach[t] = if l > reach[t] { l } else { reach[t] };
        fx[t] += f * ux;
        fy[t] += f * uy;
        fz[t] += f * uz;
    }
}

/// Turns the row's spring forces into accelerations and adds gravity and drag; inactive
/// particles have neither acceleration nor reach.
fn finish_row(
    p: &GpuParams,
    s: &State,
    base: usize,
    (ax, ay, az): (&mut [f32], &mut [f32], &mut [f32]),
    reach: &mut [f32],
) {
    let g = &p.gravity_dt;
    let w = &p.wind_drag;
    let drag = w[3];
    for t in 0..ax.len() {
        let i = base + t;
        let im = s.inv_mass[i];
        let active = s.flags[i] & flags::ACTIVE != 0;
        if !active {
            reach[t] = 0.0;
        }
        let moving = im > 0.0 && active;
        let a = [
            ax[t] * im + g[0] - drag * (s.vel[0][i] - w[0]),
            ay[t] * im + g[1] - drag * (s.vel[1][i] - w[1]),
            az[t] * im + g[2] - drag * (s.vel[2][i] - w[2]),
        ];
        let a = if moving { a } else { [0.0; 3] };
        ax[t] = a[0];
        ay[t] = a[1];
        az[t] = a[2];
    }
}
