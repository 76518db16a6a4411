//! CPU twin of `shaders/integrate.wgsl`: advances positions and velocities by one step from
//! the accelerations of the spring pass.

use rayon::prelude::*;

use crate::params::{GpuParams, Integrator};
use crate::state::{State, flags};

use super::spring_forces::Accelerations;

pub(crate) fn integrate(p: &GpuParams, integrator: Integrator, s: &mut State, acc: &Accelerations) {
    let dt = p.gravity_dt[3];
    let State { pos, vel, inv_mass, flags: f, .. } = s;
    super::chunks(pos, vel).for_each(|c| {
        let [x, v] = [c.x, c.v];
        for t in 0..x[0].len() {
            let i = c.base + t;
            if inv_mass[i] == 0.0 || f[i] & flags::ACTIVE == 0 {
                continue;
            }
            for axis in 0..3 {
                step_axis(integrator, dt, &mut x[axis][t], &mut v[axis][t], acc[axis][i]);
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
        Integrator::ExplicitEuler => {
            *x += *v * dt;
            *v += a * dt;
        }
        Integrator::VelocityVerlet => {
            *v += 0.5 * a * dt;
            *x += *v * dt;
        }
        Integrator::Xpbd | Integrator::ImplicitEuler => {} // their own kernels: `cpu::xpbd`, `cpu::implicit`
    }
}
