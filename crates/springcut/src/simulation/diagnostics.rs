//! Measurements of a running simulation: centroid, energies, contacts, the implicit solver's
//! last solve, where a step's time goes and what it costs in memory.

use glam::{DVec3, Vec3};

use super::Simulation;
use crate::error::Error;
use crate::report::{ContactReport, Energy, SolverReport};

impl Simulation {
    /// Mean position of the active particles.
    pub fn centroid(&self) -> Result<Vec3, Error> {
        let p = self.positions()?;
        let (sum, n) = (0..p.len())
            .filter(|&i| self.active(i))
            .fold((DVec3::ZERO, 0usize), |(sum, n), i| (sum + p[i].as_dvec3(), n + 1));
        Ok((sum / n.max(1) as f64).as_vec3())
    }

    /// Kinetic, gravitational and elastic energy, summed in f64.
    pub fn energy(&self) -> Result<Energy, Error> {
        let (x, v) = (self.positions()?, self.velocities()?);
        Ok(crate::energy::energy(&self.scene, &self.layout, self.engine.masks(), self.engine.flags(), &x, &v))
    }

    /// Implicit Euler's last solve: CG iterations that changed the solution, and the residual
    /// relative to the right-hand side in the Jacobi (mass) norm (√(r·M⁻¹r / b·M⁻¹b)); `None` for the other integrators.
    pub fn solver_report(&self) -> Result<Option<SolverReport>, Error> {
        self.engine.solver_report()
    }

    /// Contact pairs and the deepest overlap in the last step (zeros with collisions off).
    pub fn contacts(&self) -> Result<ContactReport, Error> {
        self.engine.contacts()
    }

    /// Contacts of each particle in the last step, for checking one engine against the other:
    /// 0 for particles that did not move in it (inactive, pinned or asleep).
    pub fn contact_counts(&self) -> Result<Vec<u32>, Error> {
        let mut counts = self.engine.contact_counts()?;
        let labels = self.engine.labels();
        for (i, c) in counts.iter_mut().enumerate() {
            let asleep = self.asleep != 0 && self.asleep & crate::cpu::sleep_bin(labels[i]) != 0;
            if !self.active(i) || self.is_pinned(i) || asleep {
                *c = 0;
            }
        }
        Ok(counts)
    }

    /// Seconds per call of each kernel (GPU) or pass (CPU) of an explicit step, each run
    /// `repeats` times on its own: where a step's time goes. Consumes the simulation, whose
    /// state the out-of-order passes leave meaningless.
    pub fn profile(mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error> {
        // Warms pipelines and caches; how the state evolves does not matter here.
        match self.step(1) {
            Ok(()) | Err(Error::Diverged { .. }) => {}
            Err(e) => return Err(e),
        }
        self.engine.profile(repeats)
    }

    /// Bytes a step must move per particle at the least, each element of the state read or
    /// written once: with [`Simulation::particle_count`] and a step's time, the memory bandwidth
    /// a step achieves. `None` for XPBD and implicit Euler (it depends on their iterations).
    pub fn traffic_per_particle_step(&self) -> Option<u64> {
        self.engine.traffic_per_particle_step()
    }

    /// Bytes of engine memory per particle (GPU buffers on the GPU engine, arrays on the CPU).
    pub fn bytes_per_particle(&self) -> u64 {
        self.engine.bytes_per_particle()
    }
}
