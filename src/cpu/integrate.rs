//! CPU twin of `shaders/integrate.wgsl`: advances positions and velocities by one step from
//! the accelerations of the spring pass.

use rayon::prelude::*;

use crate::params::{GpuParams, Integrator};
use crate::state::{State, flags};

use super::spring_forces::Accelerations;

/// Particles per parallel task for the element-wise passes.
pub(crate) const CHUNK: usize = 4096;

pub(crate) fn integrate(p: &GpuParams, integrator: Integrator, s: &mut State, acc: &Accelerations) {
    let dt = p.gravity_dt[3];
    let State { pos, vel, inv_mass, flags: f, .. } = s;
    let [px, py, pz] = pos;
    let [vx, vy, vz] = vel;
    px.par_chunks_mut(CHUNK)
        .zip(py.par_chunks_mut(CHUNK))
        .zip(pz.par_chunks_mut(CHUNK))
        .zip(vx.par_chunks_mut(CHUNK))
        .zip(vy.par_chunks_mut(CHUNK))
        .zip(vz.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (((((px, py), pz), vx), vy), vz))| {
            let base = c * CHUNK;
            for t in 0..px.len() {
                let i = base + t;
                if inv_mass[i] == 0.0 || f[i] & flags::ACTIVE == 0 {
                    continue;
                }
                let a = [acc[0][i], acc[1][i], acc[2][i]];
                for (axis, (x, v)) in [(&mut px[t], &mut vx[t]), (&mut py[t], &mut vy[t]), (&mut pz[t], &mut vz[t])]
                    .into_iter()
                    .enumerate()
                {
                    step_axis(integrator, dt, x, v, a[axis]);
                }
            }
        });
}

/// One coordinate of one particle; the same expressions as the WGSL `switch`.
#[inline(always)]
fn step_axis(integrator: Integrator, dt: f32, x: &mut f32, v: &mut f32, a: f32) {
    match integrator {
        Integrator::SeedVerlet => {
            *x = *x + *v * dt + 0.5 * a * dt * dt;
            *v += a * dt;
        }
        Integrator::SymplecticEuler => {
            *v += a * dt;
            *x += *v * dt;
        }
    }
}
