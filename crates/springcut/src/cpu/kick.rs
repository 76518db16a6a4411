//! CPU twin of `shaders/kick.wgsl`: velocity Verlet's second half-kick with the new
//! accelerations.

use rayon::prelude::*;

use crate::state::{State, flags};
use crate::uniforms::KernelParams;

use super::Sleep;
use super::spring_forces::Accelerations;

pub(crate) fn kick(p: &KernelParams, sleep: Sleep<'_>, s: &mut State, acc: &Accelerations) {
    let dt = p.dt;
    let State { vel, inv_mass, flags: f, .. } = s;
    for (axis, v) in vel.iter_mut().enumerate() {
        v.par_iter_mut().enumerate().for_each(|(i, v)| {
            if inv_mass[i] != 0.0 && f[i] & flags::ACTIVE != 0 && !sleep.asleep(i) {
                *v += 0.5 * acc[axis][i] * dt;
            }
        });
    }
}
