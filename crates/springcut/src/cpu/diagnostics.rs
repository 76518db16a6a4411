//! The CPU engine's [`Diagnostics`]: its contacts and solver as the last step left them, the
//! time of each pass, and its memory and traffic per particle.

use super::{CpuEngine, grid, volume_forces, xpbd};
use crate::engine::Diagnostics;
use crate::error::Error;
use crate::params::Integrator;
use crate::passes::{Pass, passes};
use crate::report::{ContactReport, SolverReport};

impl Diagnostics for CpuEngine {
    fn contacts(&self) -> Result<ContactReport, Error> {
        let s = self.contact_stats;
        Ok(ContactReport { pairs: s.pairs, max_penetration: s.max_penetration })
    }

    /// Contacts per particle in the last step.
    fn contact_counts(&self) -> Result<Vec<u32>, Error> {
        let mut counts = vec![0; self.state.len()];
        for r in &self.contacts.responses {
            counts[r.particle as usize] = r.count;
        }
        Ok(counts)
    }

    fn solver_report(&self) -> Result<Option<SolverReport>, Error> {
        Ok(self.implicit.as_ref().map(|x| SolverReport::from_cg(x.cg.iterations, x.cg.rr, x.cg.rr0)))
    }

    /// Seconds per call of each pass of an explicit step, averaged over `repeats` real steps
    /// (the passes of `crate::passes` in their order, each timed on its own, under the names
    /// of [`profile_name`]).
    fn profile(&mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error> {
        self.refresh();
        let scheme = self.scheme.profiled();
        let timed: Vec<(Pass, &'static str)> = passes(scheme, self.params.contacts())
            .filter(|&pass| pass != Pass::VolumeForces || self.params.volume())
            .filter_map(|pass| Some((pass, profile_name(pass)?)))
            .collect();
        let mut out: Vec<(&'static str, f64)> = Vec::new();
        for &(_, name) in &timed {
            if !out.iter().any(|&(n, _)| n == name) {
                out.push((name, 0.0));
            }
        }
        for _ in 0..repeats {
            for &(pass, name) in &timed {
                let t = std::time::Instant::now();
                self.run(scheme, pass);
                let elapsed = t.elapsed().as_secs_f64();
                out.iter_mut().find(|(n, _)| *n == name).expect("listed above").1 += elapsed;
            }
        }
        for (_, t) in &mut out {
            *t /= repeats as f64;
        }
        Ok(out)
    }

    /// Bytes of memory per particle: positions, velocities, accelerations (3 × 12), inverse
    /// mass, mask, flags, reach and sleep label (5 × 4); with contacts at most 76 more (grid,
    /// sorted points, responses, start positions); XPBD adds start positions and 13 multipliers
    /// (64), implicit Euler four vectors and a dot-product term (52); a volume term its cell
    /// terms (44), or for XPBD one cell colour's corrections (an eighth of the cells').
    fn bytes_per_particle(&self) -> u64 {
        // At most: the grid (16), the sorted points (16), the responses (32, if every surface
        // particle touched something; pairs found once add one side per pair until they are
        // summed, a step's scratch that this leaves out) and the start positions (12).
        let contacts = if self.params.contacts() { grid::Grid::BYTES_PER_PARTICLE + 16 + 32 + 12 } else { 0 };
        let volume = match (self.params.volume(), self.integrator) {
            (false, _) => 0,
            (true, Integrator::Xpbd) => xpbd::CELL_UPDATE_BYTES.div_ceil(xpbd::CELL_COLOURS as u64),
            (true, _) => volume_forces::BYTES_PER_PARTICLE,
        };
        // Mesh bodies: the lattice's segment and row tables, each particle's segment number and
        // the spring pass's plan, spread over every particle (rounded up).
        let n = self.state.len().max(1) as u64;
        let segments: u64 = self
            .layout
            .spans()
            .iter()
            .filter_map(|s| s.lattice.as_sparse())
            .map(|s| {
                (std::mem::size_of_val(s.segments()) + std::mem::size_of_val(s.segment_of()) + s.rows_bytes()) as u64
            })
            .sum::<u64>()
            + self.springs.bytes() as u64;
        36 + 20
            + segments.div_ceil(n)
            + contacts
            + volume
            + match self.integrator {
                Integrator::Xpbd => 12 + 4 * xpbd::MULTIPLIERS as u64,
                Integrator::ImplicitEuler => 4 * 12 + 4,
                _ => 0,
            }
    }

    /// Bytes a step must move per particle at the least (as the GPU engine counts them):
    /// `integrate` reads x, v, a, inverse mass and flags (44) and writes x, v (24);
    /// `spring_forces` reads x, v, mask, inverse mass and flags (36) and writes a and reach (16);
    /// velocity Verlet's kick reads v, a, inverse mass, flags (32) and writes v (12);
    /// `volume_forces`, when a body has a volume term, reads x, v, a, mask, inverse mass and
    /// flags (48) and writes a (12).
    fn traffic_per_particle_step(&self) -> Option<u64> {
        let volume = if self.params.volume() { 48 + 12 } else { 0 };
        match self.integrator {
            Integrator::Xpbd | Integrator::ImplicitEuler => None,
            Integrator::VelocityVerlet => Some(44 + 24 + 36 + 16 + 32 + 12 + volume),
            Integrator::SeedVerlet | Integrator::SymplecticEuler | Integrator::ExplicitEuler => {
                Some(44 + 24 + 36 + 16 + volume)
            }
        }
    }
}

/// The name the CPU profile times a pass under: its kernel's, except that the grid's build is
/// "grid", the contacts applied count with "collide_particles" and the user forces with
/// "spring_forces" (one group each, as the CPU profile always reported them); `None` for the
/// sleep clock, which is bookkeeping of 32 bins and not timed.
fn profile_name(pass: Pass) -> Option<&'static str> {
    Some(match pass {
        Pass::AdvanceClock => return None,
        Pass::Integrate => "integrate",
        Pass::XpbdPredict => "xpbd_predict",
        Pass::XpbdProject => "xpbd_project",
        Pass::XpbdFinish => "xpbd_finish",
        Pass::ImplicitRhs => "implicit_rhs",
        Pass::ConjugateGradient => "conjugate_gradient",
        Pass::ImplicitFinish => "implicit_finish",
        Pass::CollideWalls => "collide_walls",
        Pass::BuildGrid => "grid",
        Pass::CollideParticles | Pass::ApplyContacts => "collide_particles",
        Pass::SpringForces | Pass::ExternalForces => "spring_forces",
        Pass::VolumeForces => "volume_forces",
        Pass::Kick => "kick",
    })
}
