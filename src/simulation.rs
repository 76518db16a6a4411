//! `Simulation`: the facade that builds the state from a scene, picks an engine and steps it.

use std::collections::BTreeMap;

use glam::{DVec3, Vec3};
use serde::Deserialize;

use crate::blade::{Blade, CutMode, Region};
use crate::cpu::{self, CpuEngine};
use crate::error::Error;
use crate::lattice::{self, Layout, SLOTS};
use crate::params::SimParams;
use crate::scene::Scene;
use crate::stability::Stability;
use crate::state::{State, flags};
use crate::uniforms::{ExternalForce, KernelParams};

/// Which engine to run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Backend {
    /// The wgpu engine on any adapter, software ones included.
    Gpu,
    /// The CPU engine (rayon).
    Cpu,
    /// A hardware GPU when there is one, otherwise the CPU engine (which outruns software
    /// adapters such as lavapipe: see the README's benchmark table).
    #[default]
    Auto,
}

impl Backend {
    /// The names [`Backend::from_str`](std::str::FromStr) accepts.
    pub const NAMES: &'static [&'static str] = &["gpu", "cpu", "auto"];

    /// Parses `gpu`, `cpu` or `auto`.
    #[deprecated(since = "0.2.0", note = "use `str::parse::<Backend>()`")]
    pub fn from_name(name: &str) -> Option<Self> {
        name.parse().ok()
    }
}

impl std::str::FromStr for Backend {
    type Err = crate::error::ParseNameError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        match name {
            "gpu" => Ok(Backend::Gpu),
            "cpu" => Ok(Backend::Cpu),
            "auto" => Ok(Backend::Auto),
            _ => Err(crate::error::ParseNameError::new("backend", name, Self::NAMES)),
        }
    }
}

/// The engine a simulation runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    /// The CPU engine.
    Cpu,
    /// The wgpu engine.
    Gpu,
}

/// What was chosen and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EngineChoice {
    /// The engine running the simulation.
    pub engine: Engine,
    /// The GPU adapter in use (for the GPU engine) or the one passed over (for the CPU engine
    /// under `Auto`).
    pub adapter: Option<AdapterInfo>,
    /// One sentence on why.
    pub reason: String,
}

/// What is known about a GPU adapter, without depending on wgpu's types.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterInfo {
    /// Adapter name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub name: String,
    /// Graphics API: Vulkan, Metal, Dx12, Gl.
    pub backend: String,
    /// Discrete, integrated, virtual, CPU (software) or other.
    pub device_type: String,
    /// True for software rasterisers.
    pub software: bool,
}

/// What a cut did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CutReport {
    /// Particles whose links were examined (the rest were culled).
    pub particles_tested: u32,
    /// Link tests performed; each end of a link tests it, so a brute-force cut reports twice the
    /// alive links.
    pub links_tested: u32,
    /// Links broken, each counted once.
    pub links_cut: u32,
    /// Pieces after the cut.
    pub pieces: usize,
}

/// A connected set of particles joined by alive links.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    /// The piece's label: its smallest particle index (what [`Simulation::piece_labels`] holds
    /// for each of its particles).
    pub label: u32,
    /// Its particles, in index order.
    pub particles: Vec<u32>,
    /// Mean position of its particles.
    pub centroid: Vec3,
}

/// What a pick found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// The particle.
    pub particle: u32,
    /// Distance along the ray to its sphere.
    pub distance: f32,
}

/// The user forces on one particle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct UserForce {
    force: Vec3,
    target: Vec3,
    stiffness: f32,
}

/// Energies of the body in joules.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energy {
    /// Σ ½ m v².
    pub kinetic: f64,
    /// Σ −m g·x: m·|g|·y for gravity along −y, zero at y = 0.
    pub gravity: f64,
    /// Σ ½ k (L − L₀)² over alive springs, each once.
    pub elastic: f64,
}

impl Energy {
    /// Kinetic plus potential.
    pub fn total(&self) -> f64 {
        self.kinetic + self.gravity + self.elastic
    }
}

enum Runner {
    Cpu(Box<CpuEngine>),
    #[cfg(feature = "gpu")]
    Gpu(Box<crate::gpu::GpuEngine>),
}

/// The particle contacts of the last step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactReport {
    /// Pairs of particles in contact, each counted once.
    pub pairs: u32,
    /// The deepest overlap of two collision spheres, in metres.
    pub max_penetration: f32,
}

/// What an iterative solver achieved in the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverReport {
    /// Iterations that changed the solution.
    pub iterations: u32,
    /// The residual relative to the right-hand side.
    pub relative_residual: f32,
}

/// How far behind the blade's plane, in lattice spacings, the cut decides sides (see
/// `Simulation::cut_region`).
const CUT_PLANE_OFFSET: f32 = 0.01;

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
/// assert!(sim.centroid().y < 0.7, "it falls");
/// # Ok::<(), springcut::Error>(())
/// ```
pub struct Simulation {
    scene: Scene,
    layout: Layout,
    params: KernelParams,
    /// Host mirror of the alive masks (the GPU copy changes only when the host says so).
    masks: Vec<u32>,
    /// Host mirror of the flags.
    flags: Vec<u32>,
    runner: Runner,
    choice: EngineChoice,
    steps: u64,
    diverged: Option<(u64, u32)>,
    external: BTreeMap<u32, UserForce>,
    /// Radius of a particle's sphere for picking.
    pick_radius: f32,
    /// Piece labels after the last cut that broke links (`None` while uncut or stale).
    labels: Option<Vec<u32>>,
    /// Pieces after the last cut (one per body while nothing is cut).
    piece_count: usize,
    sleep: Sleep,
}

/// The host's side of sleeping (the engines decide which bins sleep, step by step; see
/// `sleep_bin` in `shaders/common/params.wgsl`): the bins asleep after the last step.
#[derive(Debug, Clone, Copy, Default)]
struct Sleep {
    asleep: u32,
}

impl Sleep {
    const ALL: u32 = u32::MAX;
}

/// Options beyond the scene: which engine, an existing device, shader checks.
#[derive(Default)]
pub struct SimulationBuilder {
    backend: Backend,
    #[cfg(feature = "gpu")]
    context: Option<crate::gpu::context::GpuContext>,
    checked_shaders: bool,
}

impl SimulationBuilder {
    /// The engine to use (default `Auto`).
    pub fn backend(mut self, backend: Backend) -> Self {
        self.backend = backend;
        self
    }

    /// Runs on the caller's device and queue (implies the GPU engine).
    #[cfg(feature = "gpu")]
    pub fn context(mut self, context: crate::gpu::context::GpuContext) -> Self {
        self.context = Some(context);
        self.backend = Backend::Gpu;
        self
    }

    /// Keeps wgpu's runtime bounds checks in the kernels (slower; for testing the unchecked
    /// build against).
    pub fn checked_shaders(mut self, checked: bool) -> Self {
        self.checked_shaders = checked;
        self
    }

    /// Validates the scene, builds the state and opens the engine.
    pub fn build(self, scene: &Scene) -> Result<Simulation, Error> {
        scene.validate()?;
        // `dt = "auto"` follows the body it is built for.
        let scene = &Scene { sim: scene.sim.resolved(scene)?, ..scene.clone() };
        let layout = scene.layout()?;
        check_host_memory(layout.len() as u64)?;
        let params = KernelParams::new(scene, &layout);
        let (runner, choice, state) = self.open(scene, &layout, params)?;
        Ok(Simulation {
            scene: scene.clone(),
            layout,
            params,
            masks: state.masks,
            flags: state.flags,
            runner,
            choice,
            steps: 0,
            diverged: None,
            external: BTreeMap::new(),
            pick_radius: 0.5 * scene.min_spacing(),
            labels: None,
            piece_count: scene.bodies.len(),
            sleep: Sleep::default(),
        })
    }

    /// Opens the engine; returns it with the initial topology (masks, flags) for the host
    /// mirror.
    #[cfg(feature = "gpu")]
    fn open(
        self,
        scene: &Scene,
        layout: &Layout,
        params: KernelParams,
    ) -> Result<(Runner, EngineChoice, Topology), Error> {
        use crate::gpu::{GpuEngine, context};
        let cpu = |reason: String, adapter| {
            let state = State::from_scene(scene, layout);
            let topology = Topology::of(&state);
            let engine = CpuEngine::new(layout.clone(), params, scene.sim.integrator, state);
            Ok((Runner::Cpu(Box::new(engine)), EngineChoice { engine: Engine::Cpu, adapter, reason }, topology))
        };
        let gpu = |ctx: context::GpuContext, reason: String| {
            // Refuse before allocating anything, so an oversized lattice costs no memory.
            crate::gpu::buffers::check_fits(&ctx.device, layout.len() as u64)?;
            let adapter = Some(adapter_info(&ctx.info));
            let state = State::from_scene(scene, layout);
            let topology = Topology::of(&state);
            let engine = GpuEngine::new(ctx, params, &state, self.checked_shaders)?;
            Ok((Runner::Gpu(Box::new(engine)), EngineChoice { engine: Engine::Gpu, adapter, reason }, topology))
        };
        if let Some(ctx) = self.context.clone() {
            return gpu(ctx, "the caller supplied a device".into());
        }
        match self.backend {
            Backend::Cpu => cpu("the CPU engine was asked for".into(), None),
            Backend::Gpu => {
                let ctx = context::GpuContext::new()?;
                let name = ctx.info.name.clone();
                gpu(ctx, format!("the GPU engine was asked for; adapter {name}"))
            }
            Backend::Auto => match context::best_adapter() {
                Err(e) => cpu(format!("no GPU adapter ({e})"), None),
                Ok(adapter) => {
                    let info = adapter.get_info();
                    if info.device_type == wgpu::DeviceType::Cpu {
                        let reason = format!(
                            "the only adapter, {}, is a software rasteriser, slower than the CPU engine",
                            info.name
                        );
                        cpu(reason, Some(adapter_info(&info)))
                    } else {
                        let ctx = context::GpuContext::open(&adapter)?;
                        let reason = format!("hardware adapter {} ({:?})", info.name, info.device_type);
                        gpu(ctx, reason)
                    }
                }
            },
        }
    }

    #[cfg(not(feature = "gpu"))]
    fn open(
        self,
        scene: &Scene,
        layout: &Layout,
        params: KernelParams,
    ) -> Result<(Runner, EngineChoice, Topology), Error> {
        if self.backend == Backend::Gpu {
            return Err(Error::NoAdapter("springcut was built without the `gpu` feature".into()));
        }
        let state = State::from_scene(scene, layout);
        let topology = Topology::of(&state);
        let engine = CpuEngine::new(layout.clone(), params, scene.sim.integrator, state);
        let reason = "built without the `gpu` feature".to_string();
        Ok((Runner::Cpu(Box::new(engine)), EngineChoice { engine: Engine::Cpu, adapter: None, reason }, topology))
    }
}

/// Alive masks and flags: what the host mirrors of the topology.
struct Topology {
    masks: Vec<u32>,
    flags: Vec<u32>,
}

impl Topology {
    fn of(state: &State) -> Self {
        Self { masks: state.masks.clone(), flags: state.flags.clone() }
    }
}

/// Host bytes per particle at the peak of building a simulation: the state (48), its GPU
/// layout while uploading (40), the topology mirror (8) and a readback (16).
const HOST_BYTES_PER_PARTICLE: u64 = 112;

/// Refuses lattices the host cannot hold, instead of aborting on a failed allocation.
fn check_host_memory(particles: u64) -> Result<(), Error> {
    let need = particles * HOST_BYTES_PER_PARTICLE;
    let Some(available) = available_memory() else { return Ok(()) };
    if need > available {
        return Err(Error::TooLarge {
            particles,
            message: format!(
                "it needs about {:.1} GiB of host memory and {:.1} GiB is available; increase the spacing",
                need as f64 / (1u64 << 30) as f64,
                available as f64 / (1u64 << 30) as f64
            ),
        });
    }
    Ok(())
}

/// `MemAvailable` from `/proc/meminfo`, where there is one.
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(feature = "gpu")]
fn adapter_info(info: &wgpu::AdapterInfo) -> AdapterInfo {
    AdapterInfo {
        name: info.name.clone(),
        backend: format!("{:?}", info.backend),
        device_type: format!("{:?}", info.device_type),
        software: info.device_type == wgpu::DeviceType::Cpu,
    }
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

    /// Advances `n` integration steps of `dt`. On the GPU all steps are recorded into as few
    /// submissions as possible and only the 16-byte watchdog status is read back.
    ///
    /// Returns [`Error::Diverged`] once the state has gone non-finite or exploded; the state is
    /// then garbage and stays so (rebuild the simulation with a smaller dt).
    pub fn step(&mut self, n: u64) -> Result<(), Error> {
        if let Some((step, kind)) = self.diverged {
            return Err(self.diverged_error(step, kind));
        }
        if self.sleep.asleep == Sleep::ALL {
            // Everything rests, and nothing wakes by itself: no work, only time passes.
            self.steps = self.steps.saturating_add(n);
            return Ok(());
        }
        let (bad, asleep) = match &mut self.runner {
            Runner::Cpu(e) => (e.step(n).map(|(s, kind)| (self.steps + s + 1, kind)), e.asleep),
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => {
                let status = e.step(n)?;
                let bad =
                    (status.first_bad_step != u32::MAX).then_some((status.first_bad_step as u64, status.bad_kind));
                (bad, status.asleep)
            }
        };
        self.steps += n;
        self.sleep.asleep = asleep;
        if let Some((step, kind)) = bad {
            self.diverged = Some((step, kind));
            return Err(self.diverged_error(step, kind));
        }
        Ok(())
    }

    /// Wakes every sleeping piece; it continues from exactly the state it fell asleep in.
    /// Grabbing, pushing, cutting or replacing the state does this by itself.
    pub fn wake(&mut self) {
        self.sleep.asleep = 0;
        let steps = self.steps;
        match &mut self.runner {
            Runner::Cpu(e) => e.wake(steps),
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.wake(steps),
        }
    }

    /// Whether every piece sleeps, so that a step costs nothing.
    pub fn is_resting(&self) -> bool {
        self.sleep.asleep == Sleep::ALL
    }

    /// The sleep bins (pieces hashed by label, `label % 32`) that sleep now.
    pub fn sleeping_bins(&self) -> u32 {
        self.sleep.asleep
    }

    fn diverged_error(&self, step: u64, kind: u32) -> Error {
        let sim = &self.scene.sim;
        let stability = Stability::of_scene(&self.scene, sim.integrator);
        let reason = match kind {
            cpu::NON_FINITE => "a position or velocity became non-finite".to_string(),
            cpu::EXPLODED => format!("a particle moved faster than {:.3e} m/s", self.params.speed_limit),
            _ => "the watchdog saw an invalid state".to_string(),
        };
        let reason = if stability.critical_dt == 0.0 {
            format!(
                "{reason} ({} without damping gains energy at every dt; add damping or use symplectic-euler)",
                sim.integrator
            )
        } else {
            format!("{reason} (stability bound for {}: dt < {:.3e} s)", sim.integrator, stability.critical_dt)
        };
        Error::Diverged { step, dt: sim.dt, suggested_dt: stability.suggested_dt(sim.dt), reason }
    }

    /// Positions of every particle (inactive ones included, where they were left).
    ///
    /// # Panics
    /// If the GPU device is lost during the readback; use [`Simulation::try_positions`] to get
    /// that as an error.
    pub fn positions(&self) -> Vec<Vec3> {
        self.try_positions().expect("reading positions back from the GPU")
    }

    /// Positions, with GPU failures as errors.
    pub fn try_positions(&self) -> Result<Vec<Vec3>, Error> {
        match &self.runner {
            Runner::Cpu(e) => Ok(e.state.positions()),
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.positions(),
        }
    }

    /// Velocities of every particle.
    ///
    /// # Panics
    /// If the GPU device is lost during the readback (see [`Simulation::try_velocities`]).
    pub fn velocities(&self) -> Vec<Vec3> {
        self.try_velocities().expect("reading velocities back from the GPU")
    }

    /// Velocities, with GPU failures as errors.
    pub fn try_velocities(&self) -> Result<Vec<Vec3>, Error> {
        match &self.runner {
            Runner::Cpu(e) => Ok(e.state.velocities()),
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.velocities(),
        }
    }

    /// Overwrites every position (one per particle).
    pub fn set_positions(&mut self, positions: &[Vec3]) -> Result<(), Error> {
        self.check_len("positions", positions)?;
        let velocities = self.try_velocities()?;
        self.replace_state(positions, &velocities)
    }

    /// Overwrites every velocity (one per particle; pinned particles stay at rest).
    pub fn set_velocities(&mut self, velocities: &[Vec3]) -> Result<(), Error> {
        self.check_len("velocities", velocities)?;
        let positions = self.try_positions()?;
        self.replace_state(&positions, velocities)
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

    fn replace_state(&mut self, positions: &[Vec3], velocities: &[Vec3]) -> Result<(), Error> {
        self.wake();
        match &mut self.runner {
            Runner::Cpu(e) => {
                e.state.set_positions(positions);
                e.state.set_velocities(velocities);
                e.stale = true;
                e.reach_valid = false;
            }
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => {
                let mut state = State::from_scene(&self.scene, &self.layout);
                state.masks.clone_from(&self.masks);
                state.flags.clone_from(&self.flags);
                state.set_positions(positions);
                state.set_velocities(velocities);
                e.upload_state(&state);
            }
        }
        Ok(())
    }

    /// Breaks every alive link that crosses the blade's rectangle for `mode` (the blade body
    /// for `Discrete`, body plus the last step's sweep for `Swept`), culling particles that
    /// provably cannot be cut; then labels the pieces.
    pub fn cut(&mut self, blade: &Blade, mode: CutMode) -> Result<CutReport, Error> {
        self.cut_region(&blade.region(mode), true)
    }

    /// As [`Simulation::cut`] without culling: every particle tests every alive link. The
    /// reference the culled cut must equal, and the baseline of its benchmark.
    pub fn cut_brute_force(&mut self, blade: &Blade, mode: CutMode) -> Result<CutReport, Error> {
        self.cut_region(&blade.region(mode), false)
    }

    /// Moves the blade one step Δs edge first and cuts what the move covers.
    pub fn advance_blade(&mut self, blade: &mut Blade, mode: CutMode) -> Result<CutReport, Error> {
        let region = blade.step(mode)?;
        self.cut_region(&region, true)
    }

    fn cut_region(&mut self, region: &Region, culling: bool) -> Result<CutReport, Error> {
        // Particles lying on the blade's plane (a blade placed along a lattice plane, as typed
        // or predefined blades often are) would be judged by the sign of rounding noise, which
        // changes between steps: one step cuts a particle's links to one side, a later one its
        // links to the other, and the halves stay joined through links tested at neither. The
        // decision plane therefore sits a hundredth of the spacing behind the blade, where no
        // particle of an axis- or diagonal-aligned lattice plane lies.
        let region = region.shifted_back(CUT_PLANE_OFFSET * self.scene.min_spacing());
        let stats = match &mut self.runner {
            Runner::Cpu(e) => e.cut(&region, culling),
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.cut(&region, culling)?,
        };
        if stats.links_cut > 0 {
            self.wake();
            self.masks = match &self.runner {
                Runner::Cpu(e) => e.state.masks.clone(),
                #[cfg(feature = "gpu")]
                Runner::Gpu(e) => e.masks()?,
            };
            self.labels = None;
        }
        let pieces = self.count_pieces()?;
        self.piece_count = pieces;
        Ok(CutReport {
            particles_tested: stats.particles_tested,
            links_tested: stats.links_tested,
            links_cut: stats.links_cut,
            pieces,
        })
    }

    fn count_pieces(&mut self) -> Result<usize, Error> {
        if self.labels.is_none() {
            self.labels = Some(self.compute_labels()?);
        }
        let labels = self.labels.as_ref().expect("just computed");
        // The CPU engine's sleep bins follow the new labels (the GPU's labels buffer already did).
        match &mut self.runner {
            Runner::Cpu(e) => e.sleep_labels.clone_from(labels),
            #[cfg(feature = "gpu")]
            Runner::Gpu(_) => {}
        }
        Ok(labels.iter().enumerate().filter(|&(i, &l)| l == i as u32).count())
    }

    fn compute_labels(&self) -> Result<Vec<u32>, Error> {
        match &self.runner {
            Runner::Cpu(e) => Ok(e.labels()),
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.labels(),
        }
    }

    /// Piece label of every particle: the smallest particle index of its piece (`u32::MAX`
    /// for inactive particles). On the GPU engine the same labels stay in a storage buffer for
    /// the renderer.
    pub fn piece_labels(&self) -> Result<Vec<u32>, Error> {
        match &self.labels {
            Some(l) => Ok(l.clone()),
            None => self.compute_labels(),
        }
    }

    /// Number of pieces, as counted after the last cut (no GPU work: cheap every frame).
    pub fn piece_count(&self) -> usize {
        self.piece_count
    }

    /// The connected pieces, ordered by label.
    pub fn pieces(&self) -> Result<Vec<Piece>, Error> {
        let labels = self.piece_labels()?;
        let positions = self.try_positions()?;
        let mut pieces: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        for (i, &l) in labels.iter().enumerate() {
            if l != cpu::NO_LABEL {
                pieces.entry(l).or_default().push(i as u32);
            }
        }
        Ok(pieces
            .into_iter()
            .map(|(label, particles)| {
                let sum: DVec3 = particles.iter().map(|&i| positions[i as usize].as_dvec3()).sum();
                let centroid = (sum / particles.len() as f64).as_vec3();
                Piece { label, particles, centroid }
            })
            .collect())
    }

    /// Removes the piece labelled `label` (see [`Simulation::piece_labels`]) from the
    /// simulation: its particles become inactive, link to nothing, are no longer drawn and cost
    /// nothing but the flag test each kernel makes. Returns how many particles it had.
    pub fn remove_piece(&mut self, label: u32) -> Result<usize, Error> {
        let labels = self.piece_labels()?;
        let members: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] == label && self.is_active(i)).collect();
        if members.is_empty() {
            return Err(Error::field("piece", format!("no piece has label {label}; see Simulation::pieces")));
        }
        // A piece has no alive link to any other particle, so clearing its own bits keeps every
        // link's two bits equal.
        for &i in &members {
            self.flags[i] &= !flags::ACTIVE;
            self.masks[i] = 0;
            self.external.remove(&(i as u32));
        }
        match &mut self.runner {
            Runner::Cpu(e) => {
                e.state.flags.clone_from(&self.flags);
                e.state.masks.clone_from(&self.masks);
            }
            #[cfg(feature = "gpu")]
            Runner::Gpu(_) => {} // replace_state uploads the mirrors
        }
        let (x, v) = (self.try_positions()?, self.try_velocities()?);
        self.replace_state(&x, &v)?;
        self.upload_external();
        self.labels = None;
        self.piece_count = self.count_pieces()?;
        Ok(members.len())
    }

    /// The device and queue of the GPU engine (`None` on the CPU engine), for a renderer that
    /// shares them.
    #[cfg(feature = "gpu")]
    pub fn gpu_context(&self) -> Option<&crate::gpu::context::GpuContext> {
        match &self.runner {
            Runner::Gpu(e) => Some(&e.ctx),
            Runner::Cpu(_) => None,
        }
    }

    /// The GPU engine's particle records (position, mask, flags) and acceleration records (with
    /// the piece labels), for drawing without a readback.
    #[cfg(feature = "gpu")]
    pub(crate) fn gpu_buffers(&self) -> Option<[&wgpu::Buffer; 2]> {
        match &self.runner {
            Runner::Gpu(e) => Some(e.render_buffers()),
            Runner::Cpu(_) => None,
        }
    }

    /// Flag bits of every particle (bit 0 active, bit 1 selected).
    pub fn flags(&self) -> &[u32] {
        &self.flags
    }

    /// The alive mask of every particle: bit k set when slot k's link is alive.
    pub fn alive_masks(&self) -> &[u32] {
        &self.masks
    }

    /// The active particle whose sphere (radius [`Simulation::pick_radius`]) the ray meets
    /// first; the smallest index among equally near ones. On the GPU engine one pass leaves a
    /// nearest candidate per thread for the host to reduce, on the CPU engine its twin scans.
    pub fn pick(&self, ray: &crate::interaction::Ray) -> Option<Hit> {
        let found = match &self.runner {
            Runner::Cpu(e) => cpu::pick_nearest(&e.state, ray, self.pick_radius),
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.pick(ray, self.pick_radius).ok().flatten(),
        };
        found.map(|(particle, distance)| Hit { particle, distance })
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
        self.flags[i] ^= flags::SELECTED;
        #[cfg(feature = "gpu")]
        let pinned = self.is_pinned(i);
        match &mut self.runner {
            Runner::Cpu(e) => e.state.flags[i] = self.flags[i],
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => {
                e.set_topology(i, crate::uniforms::topology_word(self.masks[i], self.flags[i], pinned));
            }
        }
        Ok(self.flags[i] & flags::SELECTED != 0)
    }

    /// The selected particles, in index order.
    pub fn selected(&self) -> Vec<u32> {
        (0..self.flags.len()).filter(|&i| self.flags[i] & flags::SELECTED != 0).map(|i| i as u32).collect()
    }

    /// Applies a constant force (newtons) to one particle until replaced or cleared; a zero
    /// force removes it.
    pub fn set_external_force(&mut self, particle: u32, force: Vec3) -> Result<(), Error> {
        self.check_particle(particle)?;
        if !force.is_finite() {
            return Err(Error::field("force", format!("must be finite, got {force}")));
        }
        let entry = UserForce { force, ..self.external.get(&particle).copied().unwrap_or_default() };
        self.set_user_force(particle, entry);
        Ok(())
    }

    /// Pulls one particle towards `target` by a spring of `stiffness` N/m (dragging); stiffness
    /// 0 releases it.
    pub fn set_drag(&mut self, particle: u32, target: Vec3, stiffness: f32) -> Result<(), Error> {
        self.check_particle(particle)?;
        if !target.is_finite() {
            return Err(Error::field("drag target", format!("must be finite, got {target}")));
        }
        if !(stiffness.is_finite() && stiffness >= 0.0) {
            return Err(Error::field("drag strength", format!("must be finite and >= 0 N/m, got {stiffness}")));
        }
        let entry = UserForce { target, stiffness, ..self.external.get(&particle).copied().unwrap_or_default() };
        self.set_user_force(particle, entry);
        Ok(())
    }

    fn set_user_force(&mut self, particle: u32, entry: UserForce) {
        if entry.force == Vec3::ZERO && entry.stiffness == 0.0 {
            self.external.remove(&particle);
        } else {
            self.external.insert(particle, entry);
        }
        self.upload_external();
    }

    /// Removes every external force.
    pub fn clear_external_forces(&mut self) {
        self.external.clear();
        self.upload_external();
    }

    fn upload_external(&mut self) {
        self.wake();
        let list: Vec<ExternalForce> = self
            .external
            .iter()
            .map(|(&index, f)| ExternalForce {
                force: f.force.to_array(),
                index,
                anchor: f.target.to_array(),
                stiffness: f.stiffness,
            })
            .collect();
        match &mut self.runner {
            Runner::Cpu(e) => {
                e.external = list;
                e.stale = true; // the next step's accelerations include the user forces
            }
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.set_external_forces(&list),
        }
    }

    /// Number of particles, (x/p+1)(y/p+1)(z/p+1) summed over the bodies.
    pub fn particle_count(&self) -> usize {
        self.layout.len()
    }

    /// Alive springs, each counted once.
    pub fn spring_count(&self) -> usize {
        self.layout.spring_count(&self.masks)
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

    /// Mean position of the active particles.
    pub fn centroid(&self) -> Vec3 {
        let p = self.positions();
        let mut sum = DVec3::ZERO;
        let mut n = 0usize;
        for (i, q) in p.iter().enumerate() {
            if self.is_active(i) {
                sum += q.as_dvec3();
                n += 1;
            }
        }
        (sum / n.max(1) as f64).as_vec3()
    }

    fn is_active(&self, i: usize) -> bool {
        self.flags[i] & flags::ACTIVE != 0
    }

    /// Kinetic, gravitational and elastic energy, summed in f64.
    pub fn energy(&self) -> Energy {
        let (x, v) = (self.positions(), self.velocities());
        let g = self.scene.forces.gravity.as_dvec3();
        let mut e = Energy::default();
        for (b, span) in self.layout.spans().iter().enumerate() {
            let body = &self.params.bodies[b];
            let m = 1.0 / body.inverse_mass as f64;
            for i in span.range().filter(|&i| self.is_active(i)) {
                e.kinetic += 0.5 * m * v[i].as_dvec3().length_squared();
                e.gravity -= m * g.dot(x[i].as_dvec3());
                for k in (0..SLOTS).step_by(2) {
                    if let Some(j) = self.layout.link_alive(&self.masks, i, k) {
                        let family = lattice::family(k) as usize;
                        let stretch = (x[j] - x[i]).as_dvec3().length() - body.rest[family] as f64;
                        e.elastic += 0.5 * body.stiffness[family] as f64 * stretch * stretch;
                    }
                }
            }
        }
        e
    }

    /// The adapter of the GPU engine, or the software adapter `Auto` passed over.
    pub fn adapter_info(&self) -> Option<&AdapterInfo> {
        self.choice.adapter.as_ref()
    }

    /// Which engine runs and why.
    pub fn engine_choice(&self) -> &EngineChoice {
        &self.choice
    }

    /// Steps taken so far.
    pub fn steps_taken(&self) -> u64 {
        self.steps
    }

    /// Implicit Euler's last solve: CG iterations that changed the solution, and the residual
    /// relative to the right-hand side (√(r·r / b·b)); `None` for the other integrators.
    pub fn solver_report(&self) -> Option<SolverReport> {
        let cg = match &self.runner {
            Runner::Cpu(e) => e.implicit.as_ref().map(|x| x.cg)?,
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.cg().ok().flatten()?,
        };
        let residual = if cg.rr0 > 0.0 { (cg.rr / cg.rr0).max(0.0).sqrt() } else { 0.0 };
        Some(SolverReport { iterations: cg.iterations, relative_residual: residual })
    }

    /// Contact pairs and the deepest overlap in the last step (zeros with collisions off).
    pub fn contacts(&self) -> Result<ContactReport, Error> {
        match &self.runner {
            Runner::Cpu(e) => {
                Ok(ContactReport { pairs: e.contact_stats.pairs, max_penetration: e.contact_stats.max_penetration })
            }
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => {
                let s = e.contact_stats()?;
                Ok(ContactReport { pairs: s.pairs, max_penetration: f32::from_bits(s.max_penetration) })
            }
        }
    }

    /// Contacts of each particle in the last step, for checking one engine against the other:
    /// 0 for particles that did not move in it (inactive, pinned or asleep).
    pub fn contact_counts(&self) -> Result<Vec<u32>, Error> {
        let mut counts = match &self.runner {
            Runner::Cpu(e) => e.contact_counts(),
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.contact_counts()?,
        };
        let labels = if self.sleep.asleep != 0 { Some(self.piece_labels()?) } else { None };
        for (i, c) in counts.iter_mut().enumerate() {
            let asleep = labels.as_ref().is_some_and(|l| self.sleep.asleep & (1 << (l[i] % 32)) != 0);
            if !self.is_active(i) || self.is_pinned(i) || asleep {
                *c = 0;
            }
        }
        Ok(counts)
    }

    /// Simulated time in seconds.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.scene.sim.dt as f64
    }

    /// The scene as given.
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

    /// Seconds per call of each kernel (GPU) or pass (CPU) of an explicit step, each run
    /// `repeats` times on its own: where a step's time goes. Consumes the simulation, whose
    /// state the out-of-order passes leave meaningless.
    pub fn profile(mut self, repeats: u32) -> Result<Vec<(&'static str, f64)>, Error> {
        // Warms pipelines and caches; how the state evolves does not matter here.
        match self.step(1) {
            Ok(()) | Err(Error::Diverged { .. }) => {}
            Err(e) => return Err(e),
        }
        match &mut self.runner {
            Runner::Cpu(e) => Ok(e.profile(repeats)),
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.profile(repeats),
        }
    }

    /// Bytes a step must move per particle at the least, each element of the state read or
    /// written once: with [`Simulation::particle_count`] and a step's time, the memory bandwidth
    /// a step achieves. `None` for XPBD and implicit Euler (it depends on their iterations).
    pub fn traffic_per_particle_step(&self) -> Option<u64> {
        match &self.runner {
            Runner::Cpu(e) => e.traffic_per_particle(),
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.traffic_per_particle(),
        }
    }

    /// Bytes of engine memory per particle (GPU buffers on the GPU engine, arrays on the CPU).
    pub fn bytes_per_particle(&self) -> u64 {
        match &self.runner {
            Runner::Cpu(e) => e.bytes_per_particle(),
            #[cfg(feature = "gpu")]
            Runner::Gpu(e) => e.bytes_per_particle(),
        }
    }
}
