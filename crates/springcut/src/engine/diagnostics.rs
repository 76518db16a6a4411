//! [`Diagnostics`]: what an engine reports about its last steps and its costs. No step reads
//! any of it; the facade's `diagnostics.rs` and `springcut bench` do.

use crate::error::Error;
use crate::report::{ContactReport, SolverReport};

/// An engine's measurements: contacts, the implicit solver's last solve, where a step's time
/// goes, and what the state costs in memory and traffic.
pub(crate) trait Diagnostics {
    /// Contact pairs and the deepest overlap in the last step.
    fn contacts(&self) -> Result<ContactReport, Error>;

    /// Contacts of each particle in the last step (for the particles that moved in it).
    fn contact_counts(&self) -> Result<Vec<u32>, Error>;

    /// Implicit Euler's last solve (`None` for the other integrators).
    fn solver_report(&self) -> Result<Option<SolverReport>, Error>;

    /// Seconds per call of each pass of a step, each run `repeats` times; leaves the state
    /// meaningless.
    fn profile(&mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error>;

    /// Bytes of engine memory per particle.
    fn bytes_per_particle(&self) -> u64;

    /// Bytes a step must move per particle at the least (`None` for XPBD and implicit Euler,
    /// whose traffic depends on their iterations).
    fn traffic_per_particle_step(&self) -> Option<u64>;
}
