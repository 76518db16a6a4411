//! CPU twin of `shaders/collide_walls.wgsl` and `shaders/common/walls.wgsl`: puts particles
//! that left the room back on the wall and applies the wall impulse (restitution on the normal
//! velocity, Coulomb friction on the tangential), then checks the state for divergence (the
//! watchdog). `integrate` calls the same per-particle functions in its own pass.

use rayon::prelude::*;

use crate::state::{State, flags};
use crate::uniforms::KernelParams;

use super::Sleep;

/// What the watchdog saw: 0 healthy, 1 a speed over the limit, 2 a non-finite value.
pub(crate) type Verdict = u32;

pub(crate) const EXPLODED: Verdict = 1;
pub(crate) const NON_FINITE: Verdict = 2;

/// Returns the watchdog's verdict and the sleep bins that moved.
pub(crate) fn collide_walls(p: &KernelParams, sleep: Sleep<'_>, s: &mut State) -> (Verdict, u32) {
    let State { pos, vel, inv_mass, flags: f, .. } = s;
    super::chunks(pos, vel)
        .map(|c| {
            let (mut verdict, mut moving) = (0, 0);
            for t in 0..c.x[0].len() {
                let i = c.base + t;
                if inv_mass[i] == 0.0 || f[i] & flags::ACTIVE == 0 || sleep.asleep(i) {
                    continue;
                }
                let mut x = [c.x[0][t], c.x[1][t], c.x[2][t]];
                let mut v = [c.v[0][t], c.v[1][t], c.v[2][t]];
                verdict = verdict.max(collide_with_walls(p, &mut x, &mut v));
                moving |= sleep.moving(i, v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
                for axis in 0..3 {
                    c.x[axis][t] = x[axis];
                    c.v[axis][t] = v[axis];
                }
            }
            (verdict, moving)
        })
        .reduce(|| (0, 0), |a, b| (a.0.max(b.0), a.1 | b.1))
}

/// One particle: back on the wall with the wall impulse, then the watchdog's verdict.
#[inline(always)]
pub(crate) fn collide_with_walls(p: &KernelParams, x: &mut [f32; 3], v: &mut [f32; 3]) -> Verdict {
    let (lo, hi) = (&p.room_min, &p.room_max);
    let (e, mu) = (p.wall_restitution, p.wall_friction);
    for axis in 0..3 {
        if x[axis] < lo[axis] {
            x[axis] = lo[axis];
            if v[axis] < 0.0 {
                wall_impulse(v, axis, e, mu);
            }
        }
        if x[axis] > hi[axis] {
            x[axis] = hi[axis];
            if v[axis] > 0.0 {
                wall_impulse(v, axis, e, mu);
            }
        }
    }
    watchdog(*x, *v, p.speed_limit)
}

/// Reflects the normal velocity (the component on `axis`, pointing out of the room) scaled by
/// the restitution `e`, and takes μ times the normal impulse (1 + e)·|vn| off the tangential
/// speed, never reversing it.
#[inline(always)]
fn wall_impulse(v: &mut [f32; 3], axis: usize, e: f32, mu: f32) {
    let vn = v[axis];
    v[axis] = -e * vn;
    let (t1, t2) = ((axis + 1) % 3, (axis + 2) % 3);
    let vt = (v[t1] * v[t1] + v[t2] * v[t2]).sqrt();
    if vt > 0.0 {
        let scale = (1.0 - mu * (1.0 + e) * vn.abs() / vt).max(0.0);
        v[t1] *= scale;
        v[t2] *= scale;
    }
}

#[inline(always)]
pub(crate) fn watchdog(x: [f32; 3], v: [f32; 3], v_limit: f32) -> Verdict {
    let finite = x.iter().chain(v.iter()).all(|c| c.is_finite());
    if !finite {
        NON_FINITE
    } else if v[0] * v[0] + v[1] * v[1] + v[2] * v[2] > v_limit * v_limit {
        EXPLODED
    } else {
        0
    }
}
