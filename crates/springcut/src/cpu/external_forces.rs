//! CPU twin of `shaders/external_forces.wgsl`: user forces on a few particles (constant, or a
//! spring towards a target: dragging). The list holds each particle at most once.

use crate::state::{State, flags};
use crate::uniforms::ExternalForce;

use super::spring_forces::Accelerations;

pub(crate) fn external_forces(forces: &[ExternalForce], s: &State, acc: &mut Accelerations) {
    for f in forces {
        let i = f.index as usize;
        let im = s.inv_mass[i];
        if s.flags[i] & flags::ACTIVE == 0 {
            continue;
        }
        for a in 0..3 {
            let force = f.force[a] + f.stiffness * (f.anchor[a] - s.pos[a][i]);
            acc[a][i] += force * im;
        }
    }
}
