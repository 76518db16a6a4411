//! CPU twin of `shaders/integrate.wgsl`: advances positions and velocities by one step from
//! the accelerations of the spring pass, then resolves the walls and runs the watchdog in the
//! same pass (`collide_walls::collide_with_walls`).

use rayon::prelude::*;

use crate::params::Integrator;
use crate::state::{State, flags};
use crate::uniforms::KernelParams;

use super::Sleep;
use super::collide_walls::{EXPLODED, NON_FINITE, Verdict, collide_with_walls};
use super::spring_forces::Accelerations;

/// Returns the watchdog's verdict and the sleep bins that moved.
///
/// Per chunk: which particles move, then the update axis by axis over straight slices (a
/// select keeps the others; it vectorises), then one loop for the walls (only particles outside
/// the room take the scalar wall response), the watchdog and the sleep bins. Every particle goes
/// through the same floating-point operations, in the same order, as in the WGSL kernel.
pub(crate) fn integrate(
    p: &KernelParams,
    sleep: Sleep<'_>,
    integrator: Integrator,
    s: &mut State,
    acc: &Accelerations,
) -> (Verdict, u32) {
    let dt = p.dt;
    match integrator {
        Integrator::SeedVerlet => pass(p, sleep, s, acc, |x, v, a| (x + v * dt + 0.5 * a * dt * dt, v + a * dt)),
        Integrator::SymplecticEuler => pass(p, sleep, s, acc, |x, v, a| {
            let v = v + a * dt;
            (x + v * dt, v)
        }),
        Integrator::ExplicitEuler => pass(p, sleep, s, acc, |x, v, a| (x + v * dt, v + a * dt)),
        Integrator::VelocityVerlet => pass(p, sleep, s, acc, |x, v, a| {
            let v = v + 0.5 * a * dt;
            (x + v * dt, v)
        }),
        // Their own kernels: `cpu::xpbd`, `cpu::implicit`.
        Integrator::Xpbd | Integrator::ImplicitEuler => (0, 0),
    }
}

fn pass(
    p: &KernelParams,
    sleep: Sleep<'_>,
    s: &mut State,
    acc: &Accelerations,
    step: impl Fn(f32, f32, f32) -> (f32, f32) + Sync,
) -> (Verdict, u32) {
    let dt = p.dt;
    let (lo, hi) = (&p.room_min, &p.room_max);
    let limit2 = p.speed_limit * p.speed_limit;
    // With contacts on, surface particles are judged over the whole step by
    // `collide_particles` (a contact may still push them back).
    let contacts = p.contacts();
    let State { pos, vel, inv_mass, flags: f, masks, .. } = s;
    super::chunks(pos, vel)
        .map(|c| {
            let (base, n) = (c.base, c.x[0].len());
            let mut moves = [false; super::CHUNK];
            for (t, m) in moves[..n].iter_mut().enumerate() {
                let i = base + t;
                *m = inv_mass[i] != 0.0 && f[i] & flags::ACTIVE != 0 && !sleep.asleep(i);
            }
            let moves = &moves[..n];
            let track = sleep.speed > 0.0;
            // Start-of-step positions, for the sleep bins' displacement test only.
            let before: [Vec<f32>; 3] = std::array::from_fn(|axis| if track { c.x[axis].to_vec() } else { Vec::new() });
            // The update (a select keeps the particles that do not move), then per particle
            // whether it left the room, its speed² and whether it is finite: straight loops
            // over slices, which vectorise.
            let mut outside = [false; super::CHUNK];
            let mut speed2 = [0.0f32; super::CHUNK];
            let mut bad = [false; super::CHUNK];
            for axis in 0..3 {
                let (x, v, a) = (&mut *c.x[axis], &mut *c.v[axis], &acc[axis][base..base + n]);
                for ((x, v), (&a, &m)) in x.iter_mut().zip(v.iter_mut()).zip(a.iter().zip(moves)) {
                    let (nx, nv) = step(*x, *v, a);
                    *x = if m { nx } else { *x };
                    *v = if m { nv } else { *v };
                }
                let (l, h) = (lo[axis], hi[axis]);
                let lanes = x.iter().zip(v.iter()).zip(outside.iter_mut().zip(speed2.iter_mut()).zip(bad.iter_mut()));
                for ((&x, &v), ((out, s2), bad)) in lanes {
                    *out |= (x < l) | (x > h);
                    *s2 += v * v;
                    *bad |= !(x.is_finite() & v.is_finite());
                }
            }
            // The watchdog on every moving particle inside the room (the same verdict as the
            // per-particle test: any non-finite value wins over any speed over the limit) ...
            let (mut nonfinite, mut fast) = (false, false);
            for t in 0..n {
                let inside = moves[t] & !outside[t] & sleep.judges(base + t);
                nonfinite |= inside & bad[t];
                fast |= inside & (speed2[t] > limit2);
                outside[t] &= moves[t];
            }
            let mut verdict = if nonfinite {
                NON_FINITE
            } else if fast {
                EXPLODED
            } else {
                0
            };
            // ... and the walls, with their own watchdog, on those outside.
            for t in (0..n).filter(|&t| outside[t]) {
                let mut x = [c.x[0][t], c.x[1][t], c.x[2][t]];
                let mut v = [c.v[0][t], c.v[1][t], c.v[2][t]];
                let walls = collide_with_walls(p, &mut x, &mut v);
                verdict = if sleep.judges(base + t) { verdict.max(walls) } else { verdict };
                for axis in 0..3 {
                    c.x[axis][t] = x[axis];
                    c.v[axis][t] = v[axis];
                }
            }
            let mut moving = 0;
            if track {
                for t in (0..n).filter(|&t| moves[t]) {
                    let i = base + t;
                    if contacts && super::grid::surface(f[i], masks[i]) {
                        continue;
                    }
                    let d = [c.x[0][t] - before[0][t], c.x[1][t] - before[1][t], c.x[2][t] - before[2][t]];
                    // The displacement's speed, as `integrate.wgsl` measures it.
                    moving |= sleep.moving(base + t, (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) / (dt * dt));
                }
            }
            (verdict, moving)
        })
        .reduce(|| (0, 0), |a, b| (a.0.max(b.0), a.1 | b.1))
}
