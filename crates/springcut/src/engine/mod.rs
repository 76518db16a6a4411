//! The engine layer: [`Engine`], the one interface of the CPU twin (`src/cpu/`) and the wgpu
//! engine (`src/gpu/`), and what both keep alike. Each engine owns its state — positions,
//! velocities, alive masks, flags, labels, sleep clock, user forces — and changes it only
//! through these methods; the facade ([`crate::Simulation`]) holds no copy of it.
//!
//! The interface has two parts: the stepping core here (steps, the state read and written,
//! cuts and labels, user forces, picking) and the measurements in [`Diagnostics`]
//! (`diagnostics.rs`), which no step depends on. `bookkeeping.rs` holds what both engines
//! track the same way: whether the accelerations and reach describe the state
//! ([`Freshness`]) and the sleep clock ([`SleepClock`]).

mod bookkeeping;
mod diagnostics;

pub(crate) use bookkeeping::{Freshness, SleepClock, recorded};
pub(crate) use diagnostics::Diagnostics;

use glam::Vec3;

use crate::blade::Region;
use crate::error::Error;
use crate::geometry::Ray;
use crate::report::Hit;
use crate::snapshot::EngineState;
use crate::uniforms::{CutStats, ExternalForce};

/// What a run of steps ended with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Stepped {
    /// The first step the watchdog rejected (1-based, counted from the start of the
    /// simulation) and its verdict (`cpu::EXPLODED` or `cpu::NON_FINITE`).
    pub(crate) diverged: Option<(u64, u32)>,
    /// The sleep bins asleep after the last step.
    pub(crate) asleep: u32,
    /// Steps the engine computed (on the GPU: recorded): fewer than asked where every bin fell
    /// asleep during the call, after which a step changes nothing.
    pub(crate) ran: u64,
}

/// A simulation engine: steps, reads and edits the state it owns (and is measured through its
/// [`Diagnostics`]).
pub(crate) trait Engine: Diagnostics + Send + Sync {
    /// Runs `n` steps.
    fn step(&mut self, n: u64) -> Result<Stepped, Error>;

    /// Wakes every sleep bin as of step `steps` (the facade's count, which includes the steps
    /// it skipped while everything slept); the next step recomputes the sleepers' forces.
    fn wake(&mut self, steps: u64);

    /// Positions of every particle.
    fn positions(&self) -> Result<Vec<Vec3>, Error>;

    /// Velocities of every particle.
    fn velocities(&self) -> Result<Vec<Vec3>, Error>;

    /// Replaces every position and velocity (pinned particles keep zero velocity).
    fn set_motion(&mut self, positions: &[Vec3], velocities: &[Vec3]) -> Result<(), Error>;

    /// The alive mask of every particle (bit k: slot k's link is alive).
    fn masks(&self) -> &[u32];

    /// The flag bits of every particle (`state::flags`).
    fn flags(&self) -> &[u32];

    /// Replaces one particle's flags (selection).
    fn set_flags(&mut self, particle: usize, flags: u32);

    /// Takes particles out of the simulation: inactive, linked to nothing. The caller passes a
    /// whole piece, so every link's two bits stay equal.
    fn deactivate(&mut self, particles: &[usize]) -> Result<(), Error>;

    /// Everything the next step reads, in the form both engines share (for a snapshot).
    fn export_state(&self) -> Result<EngineState, Error>;

    /// Replaces everything [`Engine::export_state`] gives (the caller checked that `state`
    /// holds this engine's particle count); the user forces are set apart.
    fn import_state(&mut self, state: &EngineState) -> Result<(), Error>;

    /// Breaks the alive links crossing `region` (culled when `culling`), returns the counters.
    fn cut(&mut self, region: &Region, culling: bool) -> Result<CutStats, Error>;

    /// Labels the pieces after the topology changed (each particle gets its piece's smallest
    /// index, inactive ones `cpu::NO_LABEL`); the sleep bins and the renderer follow the new
    /// labels.
    fn label_pieces(&mut self) -> Result<(), Error>;

    /// The piece label of every particle as of the last labelling (each body's first index
    /// while nothing is cut).
    fn labels(&self) -> &[u32];

    /// Replaces the user forces (constant forces and drag springs).
    fn set_external_forces(&mut self, forces: &[ExternalForce]);

    /// The active particle whose sphere of `radius` the ray meets first: a query of the state
    /// the app makes on every click, so part of the core rather than a measurement.
    fn pick(&self, ray: &Ray, radius: f32) -> Result<Option<Hit>, Error>;

    /// The GPU engine's device and the buffers the renderer draws from (`None` on the CPU).
    /// How the engine splits the scene across ranks (`crate::distributed`); `None` for one
    /// process.
    fn distribution(&self) -> Option<crate::report::DistributionReport> {
        None
    }

    #[cfg(feature = "gpu")]
    fn gpu_view(&self) -> Option<GpuView<'_>> {
        None
    }
}

/// What a renderer sharing the GPU engine's device reads: the device and queue, the particle
/// records (position, mask, flags) and the force records (with the piece labels).
#[cfg(feature = "gpu")]
#[derive(Clone, Copy)]
pub(crate) struct GpuView<'a> {
    pub(crate) context: &'a crate::gpu::context::GpuContext,
    pub(crate) particles: &'a wgpu::Buffer,
    pub(crate) forces: &'a wgpu::Buffer,
}
