//! CPU twin of `shaders/integrate.wgsl`: advances positions and velocities by one step from
//! the accelerations of the spring pass, then resolves the walls and runs the watchdog in the
//! same pass (`collide_walls::collide_with_walls`).

use rayon::prelude::*;

use crate::params::{GpuParams, Integrator};
use crate::state::{State, flags};

use super::Sleep;
use super::collide_walls::{Verdict, collide_with_walls};
use super::spring_forces::Accelerations;

/// Returns the watchdog's verdict and the sleep bins that moved.
pub(crate) fn integrate(
    p: &GpuParams,
    sleep: Sleep<'_>,
    integrator: Integrator,
    s: &mut State,
    acc: &Accelerations,
) -> (Verdict, u32) {
    let dt = p.gravity_dt[3];
    let State { pos, vel, inv_mass, flags: f, .. } = s;
    super::chunks(pos, vel)
        .map(|c| {
            let (mut verdict, mut moving) = (0, 0);
            for t in 0..c.x[0].len() {
                let i = c.base + t;
                if inv_mass[i] == 0.0 || f[i] & flags::ACTIVE == 0 || sleep.asleep(i) {
                    continue;
                }
                let x0 = [c.x[0][t], c.x[1][t], c.x[2][t]];
                let mut x = x0;
                let mut v = [c.v[0][t], c.v[1][t], c.v[2][t]];
                for axis in 0..3 {
                    step_axis(integrator, dt, &mut x[axis], &mut v[axis], acc[axis][i]);
                }
                verdict = verdict.max(collide_with_walls(p, &mut x, &mut v));
                moving |= sleep.moving(i, [x[0] - x0[0], x[1] - x0[1], x[2] - x0[2]], dt);
                for axis in 0..3 {
                    c.x[axis][t] = x[axis];
                    c.v[axis][t] = v[axis];
                }
            }
            (verdict, moving)
        })
        .reduce(|| (0, 0), |a, b| (a.0.max(b.0), a.1 | b.1))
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
