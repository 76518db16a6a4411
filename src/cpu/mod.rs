//! The CPU engine: the reference the GPU is tested against and the engine for machines without
//! a fast adapter. One file per kernel, named and shaped like its WGSL twin.

mod collide_walls;
mod external_forces;
mod integrate;
mod spring_forces;

pub(crate) use collide_walls::{EXPLODED, NON_FINITE, Verdict};

use rayon::prelude::*;

use crate::lattice::Lattice;
use crate::params::{GpuExternalForce, GpuParams, Integrator};
use crate::state::State;

/// Particles per parallel task for the element-wise passes.
const CHUNK: usize = 4096;

/// Mutable positions and velocities of a run of particles, starting at particle `base`.
pub(crate) struct Chunk<'a> {
    pub(crate) base: usize,
    pub(crate) x: [&'a mut [f32]; 3],
    pub(crate) v: [&'a mut [f32]; 3],
}

/// Positions and velocities split into chunks for the element-wise kernels.
pub(crate) fn chunks<'a>(
    pos: &'a mut [Vec<f32>; 3],
    vel: &'a mut [Vec<f32>; 3],
) -> impl IndexedParallelIterator<Item = Chunk<'a>> {
    let [px, py, pz] = pos;
    let [vx, vy, vz] = vel;
    px.par_chunks_mut(CHUNK)
        .zip(py.par_chunks_mut(CHUNK))
        .zip(pz.par_chunks_mut(CHUNK))
        .zip(vx.par_chunks_mut(CHUNK))
        .zip(vy.par_chunks_mut(CHUNK))
        .zip(vz.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, (((((px, py), pz), vx), vy), vz))| Chunk { base: c * CHUNK, x: [px, py, pz], v: [vx, vy, vz] })
}

/// The CPU engine's state and scratch.
pub(crate) struct CpuEngine {
    pub(crate) lattice: Lattice,
    pub(crate) params: GpuParams,
    pub(crate) integrator: Integrator,
    pub(crate) state: State,
    acc: spring_forces::Accelerations,
    pub(crate) external: Vec<GpuExternalForce>,
}

impl CpuEngine {
    pub(crate) fn new(lattice: Lattice, params: GpuParams, integrator: Integrator, state: State) -> Self {
        let n = state.len();
        Self {
            lattice,
            params,
            integrator,
            state,
            acc: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            external: Vec::new(),
        }
    }

    /// Runs `n` steps; returns the index (0-based, within this call) of the first step whose
    /// state the watchdog rejected, with its verdict.
    pub(crate) fn step(&mut self, n: u64) -> Option<(u64, Verdict)> {
        for s in 0..n {
            spring_forces::spring_forces(&self.params, &self.lattice, &self.state, &mut self.acc);
            external_forces::external_forces(&self.external, &self.state, &mut self.acc);
            integrate::integrate(&self.params, self.integrator, &mut self.state, &self.acc);
            let verdict = collide_walls::collide_walls(&self.params, &mut self.state);
            if verdict != 0 {
                return Some((s, verdict));
            }
        }
        None
    }
}
