//! The particle state as the host holds it: struct of arrays, built from a scene, the form
//! both engines start from and the CPU engine steps in place.

use glam::Vec3;

use crate::lattice::Lattice;
use crate::scene::Scene;

/// Flag bits per particle (`FLAG_*` in `shaders/common/params.wgsl`).
pub(crate) mod flags {
    /// The particle takes part in the simulation; inactive ones cost nothing and link to nothing.
    pub(crate) const ACTIVE: u32 = 1;
    /// Selected by the user (the renderer colours it).
    pub(crate) const SELECTED: u32 = 2;
}

/// Positions, velocities, inverse masses, alive masks and flags of every particle.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct State {
    pub(crate) pos: [Vec<f32>; 3],
    pub(crate) vel: [Vec<f32>; 3],
    /// 0 for pinned particles.
    pub(crate) inv_mass: Vec<f32>,
    pub(crate) masks: Vec<u32>,
    pub(crate) flags: Vec<u32>,
}

impl State {
    /// The rest state of the scene's body.
    pub(crate) fn from_scene(scene: &Scene, lattice: &Lattice) -> Self {
        let body = scene.body();
        let n = lattice.len();
        let inv = 1.0 / body.particle_mass(lattice);
        let mut pos = [Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n)];
        let mut inv_mass = Vec::with_capacity(n);
        for i in 0..n {
            let p = body.rest_position(lattice, i);
            for a in 0..3 {
                pos[a].push(p[a]);
            }
            inv_mass.push(if body.is_pinned(lattice, i) { 0.0 } else { inv });
        }
        let vel =
            std::array::from_fn(|a| (0..n).map(|i| if inv_mass[i] > 0.0 { body.velocity[a] } else { 0.0 }).collect());
        Self { pos, vel, inv_mass, masks: lattice.full_masks(), flags: vec![flags::ACTIVE; n] }
    }

    pub(crate) fn len(&self) -> usize {
        self.inv_mass.len()
    }

    pub(crate) fn position(&self, i: usize) -> Vec3 {
        Vec3::new(self.pos[0][i], self.pos[1][i], self.pos[2][i])
    }

    pub(crate) fn velocity(&self, i: usize) -> Vec3 {
        Vec3::new(self.vel[0][i], self.vel[1][i], self.vel[2][i])
    }

    pub(crate) fn positions(&self) -> Vec<Vec3> {
        (0..self.len()).map(|i| self.position(i)).collect()
    }

    pub(crate) fn velocities(&self) -> Vec<Vec3> {
        (0..self.len()).map(|i| self.velocity(i)).collect()
    }

    /// Positions with the topology word (mask, flags, pinned), the GPU's particle records.
    #[cfg(feature = "gpu")]
    pub(crate) fn gpu_particles(&self) -> Vec<crate::params::GpuParticle> {
        (0..self.len())
            .map(|i| crate::params::GpuParticle {
                x: self.position(i).to_array(),
                bits: crate::params::topology_word(self.masks[i], self.flags[i], self.inv_mass[i] == 0.0),
            })
            .collect()
    }

    /// Velocities with a zero reach, the GPU's motion records.
    #[cfg(feature = "gpu")]
    pub(crate) fn gpu_motions(&self) -> Vec<crate::params::GpuMotion> {
        (0..self.len()).map(|i| crate::params::GpuMotion { v: self.velocity(i).to_array(), reach: 0.0 }).collect()
    }

    pub(crate) fn set_positions(&mut self, p: &[Vec3]) {
        for (i, v) in p.iter().enumerate() {
            for a in 0..3 {
                self.pos[a][i] = v[a];
            }
        }
    }

    pub(crate) fn set_velocities(&mut self, v: &[Vec3]) {
        for (i, w) in v.iter().enumerate() {
            for a in 0..3 {
                self.vel[a][i] = if self.inv_mass[i] > 0.0 { w[a] } else { 0.0 };
            }
        }
    }
}
