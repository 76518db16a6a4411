//! [`Simulation`]: the facade over one engine. It validates what the caller passes, keeps the
//! step count and the watchdog's verdict, and forwards the rest to the engine, which owns the
//! state; beside it only the bodies' surfaces (`Surfaces`, in `surfaces.rs`) and its
//! own bookkeeping. Building and the choice of engine live in `builder.rs`, cutting and pieces
//! in `cutting.rs`, user forces in `user_forces.rs`, measurements in `diagnostics.rs`.

mod builder;
mod cutting;
mod diagnostics;
mod snapshot;
mod surfaces;
mod user_forces;

pub use builder::SimulationBuilder;

use std::collections::BTreeMap;

use glam::Vec3;

use crate::backend::Backend;
use crate::engine::Engine;
use crate::error::Error;
use crate::geometry::Ray;
use crate::lattice::Layout;
use crate::params::SimParams;
use crate::report::{AdapterInfo, EngineChoice, Hit};
use crate::scene::Scene;
use crate::state::{State, flags};
use crate::uniforms::KernelParams;
use surfaces::Surfaces;
use user_forces::UserForce;

/// Every sleep bin: all pieces asleep.
const ALL_BINS: u32 = u32::MAX;

/// A running simulation of one scene.
///
/// ```
/// use springcut::{Backend, Scene, Simulation};
///
/// let scene = Scene::from_toml_str(r#"
///     [room]
///     min = [0, 0, 0]
///     max = [2, 2, 2]
///     [[body]]
///     size = [0.4, 0.4, 0.4]
///     spacing = 0.1
///     origin = [0.8, 0.5, 0.8]
/// "#)?;
/// let mut sim = Simulation::new(&scene, Backend::Cpu)?;
/// sim.step(200)?; // 0.1 s at the default dt
/// assert_eq!(sim.particle_count(), 125);
/// assert!(sim.centroid()?.y < 0.7, "it falls");
/// # Ok::<(), springcut::Error>(())
/// ```
pub struct Simulation {
    scene: Scene,
    layout: Layout,
    params: KernelParams,
    engine: Box<dyn Engine>,
    choice: EngineChoice,
    steps: u64,
    diverged: Option<(u64, u32)>,
    /// The user's forces and drags by particle, merged per particle before upload.
    external: BTreeMap<u32, UserForce>,
    /// Radius of a particle's sphere for picking.
    pick_radius: f32,
    /// Pieces after the last labelling (one per body while nothing is cut).
    piece_count: usize,
    /// Sleep bins asleep after the last step.
    asleep: u32,
    /// Steps the engine computed (see [`Simulation::steps_computed`]).
    computed: u64,
    /// The bodies' surfaces and the slits in progress.
    surfaces: Surfaces,
    /// The ranks it is split across, as its builder was given them: a restored engine is split
    /// alike.
    pub(crate) cluster: builder::Cluster,
}

impl Simulation {
    /// Builds a simulation of `scene` on `backend`.
    pub fn new(scene: &Scene, backend: Backend) -> Result<Self, Error> {
        Self::builder().backend(backend).build(scene)
    }

    /// Runs on the caller's own wgpu device and queue.
    #[cfg(feature = "gpu")]
    pub fn with_device(
        scene: &Scene,
        device: wgpu::Device,
        queue: wgpu::Queue,
        info: wgpu::AdapterInfo,
    ) -> Result<Self, Error> {
        Self::builder().context(crate::gpu::context::GpuContext::from_device(device, queue, info)).build(scene)
    }

    /// Options beyond the scene.
    pub fn builder() -> SimulationBuilder {
        SimulationBuilder::default()
    }

    fn from_parts(
        scene: Scene,
        layout: Layout,
        params: KernelParams,
        engine: Box<dyn Engine>,
        choice: EngineChoice,
        surfaces: Vec<crate::surface::embedded::Surface>,
    ) -> Self {
        Self {
            surfaces: Surfaces::new(surfaces),
            pick_radius: 0.5 * scene.min_spacing(),
            piece_count: scene.bodies.len(),
            scene,
            layout,
            params,
            engine,
            choice,
            steps: 0,
            diverged: None,
            external: BTreeMap::new(),
            asleep: 0,
            computed: 0,
            cluster: builder::Cluster::default(),
        }
    }

    /// Moves the simulation onto the engine `options` choose (a backend, or a caller's device),
    /// carrying the whole state over: positions, velocities, cuts, pieces, user forces, the
    /// step count. On failure the simulation stays on its engine, untouched.
    pub fn switch_engine(&mut self, options: SimulationBuilder) -> Result<(), Error> {
        let mut state = State::from_scene(&self.scene, &self.layout);
        state.set_positions(&self.positions()?);
        state.set_velocities(&self.velocities()?);
        state.masks.copy_from_slice(self.engine.masks());
        state.flags.copy_from_slice(self.engine.flags());
        let (mut engine, choice) = options.open(&self.scene, &self.layout, self.params, state)?;
        if self.piece_count != self.scene.bodies.len() || self.engine.labels() != engine.labels() {
            engine.label_pieces()?;
        }
        self.engine = engine;
        self.choice = choice;
        self.upload_external();
        Ok(())
    }

    /// Advances `n` integration steps of `dt`. On the GPU all steps are recorded into as few
    /// submissions as possible and only the watchdog and sleep status (144 bytes) is read back.
    ///
    /// Once every piece sleeps a step changes nothing, and the engines compute none: where the
    /// last piece falls asleep during the call, the rest of it is free (only time passes), and
    /// the state after `step(n)` equals that after `n` calls of `step(1)`, bit for bit.
    ///
    /// Returns [`Error::Diverged`] once the state has gone non-finite or exploded; the state is
    /// then garbage and stays so (rebuild the simulation with a smaller dt).
    pub fn step(&mut self, n: u64) -> Result<(), Error> {
        if let Some((step, kind)) = self.diverged {
            return Err(self.diverged_error(step, kind));
        }
        if self.asleep == ALL_BINS {
            // Everything rests, and nothing wakes by itself: no work, only time passes.
            self.steps = self.steps.saturating_add(n);
            return Ok(());
        }
        let stepped = self.engine.step(n)?;
        self.computed += stepped.ran;
        self.asleep = stepped.asleep;
        if let Some((step, kind)) = stepped.diverged {
            // The clock stops at the step that went wrong: the ones after it were not done
            // (the CPU engine stops there; the GPU engine's later steps only carry garbage).
            let done = if step > self.steps && step - self.steps <= n { step - self.steps } else { n };
            self.steps += done;
            self.diverged = Some((step, kind));
            return Err(self.diverged_error(step, kind));
        }
        self.steps += n;
        Ok(())
    }

    /// The error for a state the watchdog rejected at `step`, with a dt that would be stable.
    fn diverged_error(&self, step: u64, kind: u32) -> Error {
        let sim = &self.scene.sim;
        let stability = self.scene.stability(sim.integrator);
        let reason = match kind {
            crate::cpu::NON_FINITE => "a position or velocity became non-finite".to_string(),
            crate::cpu::EXPLODED => format!("a particle moved faster than {:.3e} m/s", self.params.speed_limit),
            _ => "the watchdog saw an invalid state".to_string(),
        };
        let reason = match stability.no_step_reason(sim.integrator) {
            Some(why) => format!("{reason} ({why})"),
            None => format!("{reason} (stability bound for {}: dt < {:.3e} s)", sim.integrator, stability.critical_dt),
        };
        Error::Diverged { step, dt: sim.dt, suggested_dt: stability.suggested_dt(sim.dt), reason }
    }

    /// Wakes every sleeping piece; it continues from exactly the state it fell asleep in.
    /// Grabbing, pushing, cutting or replacing the state does this by itself.
    pub fn wake(&mut self) {
        self.asleep = 0;
        self.engine.wake(self.steps);
    }

    /// Whether every piece sleeps, so that a step costs nothing.
    pub fn is_resting(&self) -> bool {
        self.asleep == ALL_BINS
    }

    /// The sleep bins (pieces hashed by label, `label % 32`) that sleep now.
    pub fn sleeping_bins(&self) -> u32 {
        self.asleep
    }

    /// Positions of every particle (inactive ones included, where they were left).
    pub fn positions(&self) -> Result<Vec<Vec3>, Error> {
        self.engine.positions()
    }

    /// Velocities of every particle.
    pub fn velocities(&self) -> Result<Vec<Vec3>, Error> {
        self.engine.velocities()
    }

    /// Overwrites every position (one per particle).
    pub fn set_positions(&mut self, positions: &[Vec3]) -> Result<(), Error> {
        self.check_len("positions", positions)?;
        let velocities = self.velocities()?;
        self.replace_motion(positions, &velocities)
    }

    /// Overwrites every velocity (one per particle; pinned particles stay at rest).
    pub fn set_velocities(&mut self, velocities: &[Vec3]) -> Result<(), Error> {
        self.check_len("velocities", velocities)?;
        let positions = self.positions()?;
        self.replace_motion(&positions, velocities)
    }

    fn check_len(&self, field: &str, v: &[Vec3]) -> Result<(), Error> {
        if v.len() != self.particle_count() {
            return Err(Error::field(
                field,
                format!("has {} entries; the simulation has {} particles", v.len(), self.particle_count()),
            ));
        }
        if let Some(i) = v.iter().position(|p| !p.is_finite()) {
            return Err(Error::field(format!("{field}[{i}]"), format!("must be finite, got {}", v[i])));
        }
        Ok(())
    }

    fn replace_motion(&mut self, positions: &[Vec3], velocities: &[Vec3]) -> Result<(), Error> {
        self.wake();
        self.engine.set_motion(positions, velocities)
    }

    /// The alive mask of every particle: bit k set when slot k's link is alive.
    pub fn alive_masks(&self) -> &[u32] {
        self.engine.masks()
    }

    /// Flag bits of every particle, for the renderer.
    #[cfg(feature = "gpu")]
    pub(crate) fn particle_flags(&self) -> &[u32] {
        self.engine.flags()
    }

    /// Whether a particle takes part in the simulation (removed pieces' particles do not).
    pub fn is_active(&self, particle: u32) -> Result<bool, Error> {
        Ok(self.engine.flags()[self.check_particle(particle)?] & flags::ACTIVE != 0)
    }

    /// Whether a particle is selected.
    pub fn is_selected(&self, particle: u32) -> Result<bool, Error> {
        Ok(self.engine.flags()[self.check_particle(particle)?] & flags::SELECTED != 0)
    }

    fn active(&self, i: usize) -> bool {
        self.engine.flags()[i] & flags::ACTIVE != 0
    }

    /// The active particle whose sphere (radius [`Simulation::pick_radius`]) the ray meets
    /// first; the smallest index among equally near ones. On the GPU engine one pass leaves a
    /// nearest candidate per thread for the host to reduce, on the CPU engine its twin scans.
    pub fn pick(&self, ray: &Ray) -> Result<Option<Hit>, Error> {
        self.engine.pick(ray, self.pick_radius)
    }

    /// Radius of each particle's sphere for picking (default half the spacing).
    pub fn pick_radius(&self) -> f32 {
        self.pick_radius
    }

    /// Sets the picking radius.
    pub fn set_pick_radius(&mut self, radius: f32) -> Result<(), Error> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Error::field("pick_radius", format!("must be a positive finite length, got {radius}")));
        }
        self.pick_radius = radius;
        Ok(())
    }

    fn check_particle(&self, particle: u32) -> Result<usize, Error> {
        let count = self.particle_count() as u32;
        if particle >= count {
            return Err(Error::NoSuchParticle { index: particle, count });
        }
        Ok(particle as usize)
    }

    /// Toggles the selected flag of a particle (the renderer colours it); returns the new state.
    pub fn toggle_selected(&mut self, particle: u32) -> Result<bool, Error> {
        let i = self.check_particle(particle)?;
        let bits = self.engine.flags()[i] ^ flags::SELECTED;
        self.engine.set_flags(i, bits);
        Ok(bits & flags::SELECTED != 0)
    }

    /// The selected particles, in index order.
    pub fn selected(&self) -> Vec<u32> {
        let f = self.engine.flags();
        (0..f.len()).filter(|&i| f[i] & flags::SELECTED != 0).map(|i| i as u32).collect()
    }

    /// Number of particles, (x/p+1)(y/p+1)(z/p+1) summed over the bodies.
    pub fn particle_count(&self) -> usize {
        self.layout.len()
    }

    /// Alive springs, each counted once.
    pub fn spring_count(&self) -> usize {
        self.layout.spring_count(self.engine.masks())
    }

    /// The body (index into [`Scene::bodies`]) a particle belongs to.
    pub fn body_of(&self, particle: u32) -> Result<usize, Error> {
        Ok(self.layout.body_of(self.check_particle(particle)?))
    }

    fn is_pinned(&self, i: usize) -> bool {
        let (b, _) = self.layout.coord(i);
        let span = &self.layout.spans()[b];
        self.scene.bodies[b].is_pinned(&span.lattice, i - span.base)
    }

    /// The adapter of the GPU engine, or the software adapter `Auto` passed over.
    pub fn adapter_info(&self) -> Option<&AdapterInfo> {
        self.choice.adapter.as_ref()
    }

    /// Which engine runs and why.
    pub fn engine_choice(&self) -> &EngineChoice {
        &self.choice
    }

    /// How the scene is split across ranks, when it is
    /// ([`SimulationBuilder::communicator`]); `None` for one process.
    pub fn distribution(&self) -> Option<crate::report::DistributionReport> {
        self.engine.distribution()
    }

    /// Steps taken so far.
    pub fn steps_taken(&self) -> u64 {
        self.steps
    }

    /// Steps the engine computed (on the GPU: recorded) so far: [`Simulation::steps_taken`]
    /// less those taken while every piece slept, which cost nothing. The step in which the last
    /// piece fell asleep counts.
    pub fn steps_computed(&self) -> u64 {
        self.computed
    }

    /// Simulated time in seconds.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.scene.sim.dt as f64
    }

    /// The scene as given (with `dt = "auto"` resolved).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Time stepping in use.
    pub fn sim_params(&self) -> SimParams {
        self.scene.sim
    }

    /// Every body's lattice and the range of particle indices it owns.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The device and queue of the GPU engine (`None` on the CPU engine), for a renderer that
    /// shares them.
    #[cfg(feature = "gpu")]
    pub fn gpu_context(&self) -> Option<&crate::gpu::context::GpuContext> {
        self.engine.gpu_view().map(|v| v.context)
    }

    /// The GPU engine's particle records (position, mask, flags) and force records (with the
    /// piece labels), for drawing without a readback.
    #[cfg(feature = "gpu")]
    pub(crate) fn gpu_buffers(&self) -> Option<[&wgpu::Buffer; 2]> {
        self.engine.gpu_view().map(|v| [v.particles, v.forces])
    }
}
