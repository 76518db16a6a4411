//! The particle state as the host holds it: struct of arrays, built from a scene, the form
//! both engines start from and the CPU engine steps in place.

use glam::Vec3;

use crate::lattice::Layout;
use crate::scene::Scene;

/// Flag bits per particle (`FLAG_*` in `shaders/common/params.wgsl`).
pub(crate) mod flags {
    /// The particle takes part in the simulation; inactive ones cost nothing and link to nothing.
    pub(crate) const ACTIVE: u32 = 1;
    /// Selected by the user (the renderer colours it).
    pub(crate) const SELECTED: u32 = 2;
    /// The body index sits in bits 4..8 (bits 28..31 of the GPU's topology word).
    pub(crate) const BODY_SHIFT: u32 = 4;

    /// The body a particle's flags name.
    pub(crate) const fn body_of(flags: u32) -> usize {
        (flags >> BODY_SHIFT) as usize
    }

    /// The flags of an active particle of body `b`.
    pub(crate) const fn active_in(b: usize) -> u32 {
        ACTIVE | ((b as u32) << BODY_SHIFT)
    }
}

/// Positions, velocities, inverse masses, alive masks and flags of every particle.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct State {
    pub(crate) pos: [Vec<f32>; 3],
    pub(crate) vel: [Vec<f32>; 3],
    /// Per particle: 0 for pinned ones; else the body's interior inverse mass
    /// (`BodyParams.inverse_mass`), divided by the particle's share of cells
    /// ([`crate::Lattice::mass_weight`]: × 1, 2, 4 or 8, exact) when the body is weighted, the
    /// value `particle_inverse_mass` in `shaders/common/mass.wgsl` computes on the GPU.
    pub(crate) inv_mass: Vec<f32>,
    pub(crate) masks: Vec<u32>,
    pub(crate) flags: Vec<u32>,
}

impl State {
    /// The rest state of the scene's bodies, laid out by `layout` (`Scene::layout`).
    pub(crate) fn from_scene(scene: &Scene, layout: &Layout) -> Self {
        let n = layout.len();
        let mut s = Self {
            pos: std::array::from_fn(|_| Vec::with_capacity(n)),
            vel: std::array::from_fn(|_| Vec::with_capacity(n)),
            inv_mass: Vec::with_capacity(n),
            masks: layout.full_masks(),
            flags: Vec::with_capacity(n),
        };
        for (b, (body, span)) in scene.bodies.iter().zip(layout.spans()).enumerate() {
            let lattice = &span.lattice;
            let inv = 1.0 / body.particle_mass(lattice);
            let weighted = body.constants(lattice).weighted;
            for i in 0..lattice.len() {
                let p = body.rest_position(lattice, i);
                let pinned = body.is_pinned(lattice, i);
                for a in 0..3 {
                    s.pos[a].push(p[a]);
                    s.vel[a].push(if pinned { 0.0 } else { body.velocity[a] });
                }
                let free = if weighted { inv / lattice.mass_weight(lattice.coord(i)) } else { inv };
                s.inv_mass.push(if pinned { 0.0 } else { free });
                s.flags.push(flags::active_in(b));
            }
        }
        s
    }

    /// Piece labels of the intact bodies, what the labelling would find: each body is one
    /// piece, labelled by its first particle (`params.bodies[b].base`).
    pub(crate) fn initial_labels(&self, params: &crate::uniforms::KernelParams) -> Vec<u32> {
        self.flags.iter().map(|&f| params.bodies[flags::body_of(f)].base).collect()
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
    pub(crate) fn particle_records(&self) -> Vec<crate::uniforms::ParticleRecord> {
        (0..self.len())
            .map(|i| crate::uniforms::ParticleRecord {
                x: self.position(i).to_array(),
                bits: crate::uniforms::topology_word(self.masks[i], self.flags[i], self.inv_mass[i] == 0.0),
            })
            .collect()
    }

    /// Velocities with a zero reach, the GPU's motion records.
    #[cfg(feature = "gpu")]
    pub(crate) fn motion_records(&self) -> Vec<crate::uniforms::MotionRecord> {
        (0..self.len()).map(|i| crate::uniforms::MotionRecord { v: self.velocity(i).to_array(), reach: 0.0 }).collect()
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
