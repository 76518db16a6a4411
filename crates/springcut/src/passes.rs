//! The passes of one step, per scheme: the one list that both engines step by and profile by
//! (the CPU engine in `src/cpu/mod.rs`, the GPU engine in `src/gpu/step.rs`, each mapping a
//! pass to its kernel or kernels).
//!
//! A step: [`Pass::AdvanceClock`], the scheme's motion (`integrate`, which also meets the
//! walls; XPBD's predict, sweeps and finish, or implicit Euler's right-hand side, conjugate
//! gradients and finish, each followed by `collide_walls`), with contacts on the grid and the
//! contact passes, then the forces of the new state ([`forces`]: springs, the cells' volume
//! term but for XPBD, which projects it as constraints in its sweeps, user forces) and, for
//! velocity Verlet, the second half-kick. The force passes run last, so the accelerations and
//! reach always describe the current state; after the host changed the state, [`forces`] alone
//! brings them up to date.

use crate::params::Integrator;

/// How a step moves the particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scheme {
    /// `integrate`, then for velocity Verlet (`kick`) the second half-kick.
    Explicit { kick: bool },
    /// Predict, `iterations` sweeps of the 24 link colours (then the 8 cell colours of the
    /// volume constraints, when a body has a volume term), velocities from the motion.
    Xpbd { iterations: u32 },
    /// The linearised backward-Euler system by at most `iterations` CG iterations.
    Implicit { iterations: u32 },
}

impl Scheme {
    /// The scheme of `integrator`, with `iterations` (at least one) for the solvers.
    pub(crate) fn of(integrator: Integrator, iterations: u32) -> Self {
        let iterations = iterations.max(1);
        match integrator {
            Integrator::Xpbd => Scheme::Xpbd { iterations },
            Integrator::ImplicitEuler => Scheme::Implicit { iterations },
            Integrator::VelocityVerlet => Scheme::Explicit { kick: true },
            Integrator::SeedVerlet | Integrator::SymplecticEuler | Integrator::ExplicitEuler => {
                Scheme::Explicit { kick: false }
            }
        }
    }

    /// Whether the scheme solves every particle together (XPBD, implicit Euler), so that its
    /// pieces may only sleep all at once.
    pub(crate) fn couples_everything(self) -> bool {
        !matches!(self, Scheme::Explicit { .. })
    }

    /// XPBD's sweeps or implicit Euler's most CG iterations per step (1 for the others).
    pub(crate) fn iterations(self) -> u32 {
        match self {
            Scheme::Explicit { .. } => 1,
            Scheme::Xpbd { iterations } | Scheme::Implicit { iterations } => iterations,
        }
    }

    /// The explicit scheme the profile times in place of this one (it times explicit steps
    /// only): with the half-kick when this one kicks.
    pub(crate) fn profiled(self) -> Self {
        Scheme::Explicit { kick: self == Scheme::Explicit { kick: true } }
    }
}

/// One stage of a step, at the grain both engines share (a GPU pass may be several kernels:
/// the grid's three scans and scatter, the two contact phases, a CG iteration's five).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Pass {
    /// Counts the step and decides which sleep bins sleep during it.
    AdvanceClock,
    /// The explicit integrators: move, walls, watchdog, and each particle into the grid.
    Integrate,
    /// XPBD: start positions, predicted positions from the body and user forces.
    XpbdPredict,
    /// XPBD: every sweep over the 24 link colours, then the 8 cell colours when a body has a
    /// volume term.
    XpbdProject,
    /// XPBD: velocities from the motion.
    XpbdFinish,
    /// Implicit Euler: the right-hand side and the first residual.
    ImplicitRhs,
    /// Implicit Euler: the CG iterations.
    ConjugateGradient,
    /// Implicit Euler: v += Δv, x += dt·v.
    ImplicitFinish,
    /// Walls, watchdog and grid entry for the solvers with their own kernels.
    CollideWalls,
    /// The contact grid: bucket starts and the sorted particles.
    BuildGrid,
    /// Each particle's contacts: who may touch, then their response.
    CollideParticles,
    /// The contact responses applied.
    ApplyContacts,
    /// Spring forces (for XPBD only the body forces), gravity, drag and reach.
    SpringForces,
    /// The lattice cells' volume term (elastic bodies with ν > 1/4), when a body has one; not
    /// for XPBD, which projects it.
    VolumeForces,
    /// User forces, when there are any.
    ExternalForces,
    /// Velocity Verlet's second half-kick with the new accelerations.
    Kick,
}

/// The passes that bring the accelerations and reach up to date with the state, which end
/// every step (of the schemes that take the volume term as a force: [`forces`]).
pub(crate) const FORCES: [Pass; 3] = [Pass::SpringForces, Pass::VolumeForces, Pass::ExternalForces];

/// The force passes of `scheme`: [`FORCES`], but for XPBD without `VolumeForces`, whose sweeps
/// project the cells' volume term as constraints (counted once, not also as a force).
pub(crate) fn forces(scheme: Scheme) -> &'static [Pass] {
    match scheme {
        Scheme::Xpbd { .. } => &[Pass::SpringForces, Pass::ExternalForces],
        Scheme::Explicit { .. } | Scheme::Implicit { .. } => &FORCES,
    }
}

/// The passes of one step of `scheme`, in order, with the contact passes when particles
/// collide.
pub(crate) fn passes(scheme: Scheme, contacts: bool) -> impl Iterator<Item = Pass> + Clone {
    use Pass::*;
    let motion: &[Pass] = match scheme {
        Scheme::Explicit { .. } => &[Integrate],
        Scheme::Xpbd { .. } => &[XpbdPredict, XpbdProject, XpbdFinish, CollideWalls],
        Scheme::Implicit { .. } => &[ImplicitRhs, ConjugateGradient, ImplicitFinish, CollideWalls],
    };
    let contact: &[Pass] = if contacts { &[BuildGrid, CollideParticles, ApplyContacts] } else { &[] };
    let kick: &[Pass] = if scheme == (Scheme::Explicit { kick: true }) { &[Kick] } else { &[] };
    [AdvanceClock].iter().chain(motion).chain(contact).chain(forces(scheme)).chain(kick).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_step_counts_then_moves_then_ends_with_the_forces() {
        let schemes = [
            Scheme::Explicit { kick: false },
            Scheme::Explicit { kick: true },
            Scheme::Xpbd { iterations: 3 },
            Scheme::Implicit { iterations: 3 },
        ];
        for scheme in schemes {
            for contacts in [false, true] {
                let list: Vec<Pass> = passes(scheme, contacts).collect();
                assert_eq!(list[0], Pass::AdvanceClock);
                let at = list.iter().position(|&p| p == Pass::SpringForces).unwrap();
                let force_passes = forces(scheme);
                assert_eq!(list[at..at + force_passes.len()], *force_passes);
                // XPBD's sweeps project the volume term; the others take it as a force.
                let xpbd = matches!(scheme, Scheme::Xpbd { .. });
                assert_eq!(list.contains(&Pass::VolumeForces), !xpbd);
                assert_eq!(list.contains(&Pass::Kick), scheme == Scheme::Explicit { kick: true });
                assert_eq!(list.contains(&Pass::BuildGrid), contacts);
                // Walls (in `integrate` or `collide_walls`) before the contacts.
                let walls = list.iter().position(|&p| matches!(p, Pass::Integrate | Pass::CollideWalls)).unwrap();
                assert!(list.iter().position(|&p| p == Pass::BuildGrid).is_none_or(|g| g == walls + 1));
            }
        }
    }
}
