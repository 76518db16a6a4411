//! A headless run and its JSON line (`springcut run --json`), the base of every step case.

use std::time::Instant;

use glam::Vec3;
use serde::Serialize;

use springcut::Error;
use springcut::Scene;
use springcut::{Backend, Energy, Simulation};

/// `cpu` or `gpu`: the engine `sim` runs on, as the JSON lines name it.
pub fn engine_name(sim: &Simulation) -> &'static str {
    sim.engine_choice().engine.name()
}

/// The JSON line of `springcut run --json`: the run's size, speed and end state.
///
/// Single-precision quantities are written widened to f64, as the line always has been.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// Particles in the scene.
    pub particles: usize,
    /// Springs in the scene.
    pub springs: usize,
    /// Steps done: those asked for, or up to and including the one that diverged.
    pub steps: u64,
    /// Steps asked for.
    pub steps_requested: u64,
    /// Of `steps`, those the engine computed (the rest passed while everything slept).
    pub steps_computed: u64,
    /// Where and why the watchdog stopped the run; `None` (null) when it did not.
    pub diverged: Option<Box<Divergence>>,
    /// Time step, seconds.
    pub dt: f64,
    /// The integrator's kebab-case name.
    pub integrator: &'static str,
    /// [`engine_name`].
    pub backend: &'static str,
    /// The GPU adapter in use, or the one `auto` passed over.
    pub adapter: Option<String>,
    /// Wall-clock seconds of the steps.
    pub seconds: f64,
    /// Particles × steps / seconds; `None` (null) for a run that diverged, whose time went
    /// partly into steps of garbage.
    pub particle_steps_per_s: Option<f64>,
    /// Mean position of the active particles, metres.
    pub centroid: [f64; 3],
    /// Joules.
    pub kinetic_energy: f64,
    /// Joules.
    pub elastic_energy: f64,
    /// Joules.
    pub gravity_energy: f64,
    /// Whether the run stayed finite: no divergence, and every position and velocity finite
    /// (for the step cases, as the caller judged it).
    pub finite: bool,
    /// Whether every particle is asleep.
    pub resting: bool,
    /// The fastest particle, m/s.
    pub max_speed: f64,
    /// Particle pairs in contact in the last step (0 where the engine cannot say).
    pub contacts: u32,
    /// The deepest overlap of two collision spheres, metres.
    pub max_penetration: f64,
    /// Under `mpirun`: how the scene is split across the ranks, the halo and its exchanges
    /// (`None`, null, in one process).
    pub distribution: Option<springcut::DistributionReport>,
}

impl RunReport {
    /// Reads the report of `sim` after `steps` steps that took `seconds`.
    pub fn of(sim: &Simulation, steps: u64, seconds: f64, finite: bool) -> Result<Self, Error> {
        let params = &sim.scene().sim;
        let energy = sim.energy()?;
        let contacts = sim.contacts().unwrap_or_default();
        Ok(Self {
            particles: sim.particle_count(),
            springs: sim.spring_count(),
            steps,
            steps_requested: steps,
            steps_computed: steps,
            diverged: None,
            dt: params.dt.into(),
            integrator: params.integrator.name(),
            backend: engine_name(sim),
            adapter: sim.adapter_info().map(|a| a.name.clone()),
            seconds,
            particle_steps_per_s: Some(particle_steps_per_s(sim, steps, seconds)),
            centroid: sim.centroid()?.as_dvec3().to_array(),
            kinetic_energy: energy.kinetic,
            elastic_energy: energy.elastic,
            gravity_energy: energy.gravity,
            finite,
            resting: sim.is_resting(),
            // In f64: an f32 speed of components near 1e20 squares to infinity (written as null).
            max_speed: sim.velocities()?.iter().map(|v| v.as_dvec3().length()).fold(0.0f64, f64::max),
            contacts: contacts.pairs,
            max_penetration: contacts.max_penetration.into(),
            distribution: sim.distribution(),
        })
    }
}

/// Where a run diverged (boxed in [`RunReport`]: most runs do not).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Divergence {
    /// The step (1-based, counted from the start) where the watchdog stopped the run.
    pub step: u64,
    /// What the watchdog saw then, with the advice (the error's message).
    pub reason: String,
}

/// A scene stepped headless and timed (`springcut run`).
pub struct HeadlessRun {
    /// The simulation after the run.
    pub sim: Simulation,
    /// Steps done in this run: all of those asked for, or up to and including the one that
    /// diverged (a resumed simulation's earlier steps are not counted).
    pub steps: u64,
    /// Steps asked for.
    pub requested: u64,
    /// Of [`HeadlessRun::steps`], those the engine computed: the others passed while every
    /// piece slept, costing nothing, and count for no throughput.
    pub computed: u64,
    /// Wall-clock seconds they took.
    pub seconds: f64,
    /// The divergence that stopped the run early, if one did.
    pub diverged: Option<Error>,
    /// Mean position of the active particles at the end.
    pub centroid: Vec3,
    /// Energies at the end.
    pub energy: Energy,
    /// Whether every position and velocity is finite at the end.
    all_finite: bool,
}

impl HeadlessRun {
    /// Builds the simulation of `scene` on `backend` and times `steps` steps of it. A divergence
    /// is a result (in [`HeadlessRun::diverged`]); any other error is returned.
    pub fn new(scene: &Scene, backend: Backend, steps: u64) -> Result<Self, Error> {
        Self::of(crate::cluster::builder().backend(backend).build(scene)?, steps)
    }

    /// As [`HeadlessRun::new`] on a simulation the caller built (one resumed from a
    /// [`springcut::Snapshot`], say): times `steps` more steps of it.
    pub fn of(mut sim: Simulation, steps: u64) -> Result<Self, Error> {
        let (taken_before, computed_before) = (sim.steps_taken(), sim.steps_computed());
        let start = Instant::now();
        let outcome = sim.step(steps);
        let seconds = start.elapsed().as_secs_f64();
        let diverged = match outcome {
            Ok(()) => None,
            Err(e @ Error::Diverged { .. }) => Some(e),
            Err(e) => return Err(e),
        };
        let (energy, centroid) = (sim.energy()?, sim.centroid()?);
        let finite = sim.positions()?.iter().chain(&sim.velocities()?).all(|v| v.is_finite());
        let done = sim.steps_taken() - taken_before;
        let computed = sim.steps_computed() - computed_before;
        Ok(Self {
            sim,
            steps: done,
            requested: steps,
            computed,
            seconds,
            diverged,
            centroid,
            energy,
            all_finite: finite,
        })
    }

    /// No divergence, every position and velocity finite, and a finite centroid and energy.
    pub fn finite(&self) -> bool {
        self.diverged.is_none() && self.all_finite && self.centroid.is_finite() && self.energy.total().is_finite()
    }

    /// Particles × steps computed / wall-clock seconds; `None` for a run that diverged (the time
    /// went partly into steps of garbage, and no throughput is claimed for them) or that
    /// computed no step (everything slept: no work was timed).
    pub fn particle_steps_per_s(&self) -> Option<f64> {
        (self.diverged.is_none() && self.computed > 0)
            .then(|| particle_steps_per_s(&self.sim, self.computed, self.seconds))
    }

    /// The JSON line of `springcut run --json`.
    pub fn report(&self) -> Result<RunReport, Error> {
        let mut report = RunReport::of(&self.sim, self.steps, self.seconds, self.finite())?;
        report.steps_requested = self.requested;
        report.steps_computed = self.computed;
        report.particle_steps_per_s = self.particle_steps_per_s();
        if let Some(e @ Error::Diverged { step, .. }) = &self.diverged {
            report.diverged = Some(Box::new(Divergence { step: *step, reason: e.to_string() }));
        }
        Ok(report)
    }
}

fn particle_steps_per_s(sim: &Simulation, steps: u64, seconds: f64) -> f64 {
    sim.particle_count() as f64 * steps as f64 / seconds
}
