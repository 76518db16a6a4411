//! [`SimulationBuilder`]: options beyond the scene (engine, device, shader checks), and the
//! policy that turns a [`Backend`] preference into an engine with the reason for the choice.

use crate::backend::Backend;
use crate::cpu::CpuEngine;
use crate::engine::Engine;
use crate::error::Error;
use crate::lattice::Layout;
use crate::report::{EngineChoice, EngineKind};
use crate::scene::Scene;
use crate::simulation::Simulation;
use crate::state::State;
use crate::uniforms::KernelParams;

/// Options beyond the scene: which engine, an existing device, shader checks.
#[derive(Default, Clone)]
pub struct SimulationBuilder {
    backend: Backend,
    #[cfg(feature = "gpu")]
    context: Option<crate::gpu::context::GpuContext>,
    checked_shaders: bool,
    cluster: Cluster,
}

/// The ranks a simulation is split across, and how.
#[derive(Default, Clone)]
pub(crate) struct Cluster {
    communicator: Option<std::sync::Arc<dyn crate::distributed::Communicator>>,
    steps_per_exchange: Option<u32>,
    /// Rank 0 drives the run alone; the other ranks serve (`distributed::serve`).
    led: bool,
}

impl SimulationBuilder {
    /// The engine to use (default `Auto`).
    pub fn backend(mut self, backend: Backend) -> Self {
        self.backend = backend;
        self
    }

    /// Runs the GPU engine on the caller's device and queue. This asks for the GPU engine; a
    /// [`SimulationBuilder::backend`] given afterwards decides instead: `Cpu` ignores the
    /// device, `Auto` takes it unless it is a software adapter (then the CPU engine, which is
    /// faster there), as an app that shares its window's device wants.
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

    /// Splits the scene across the ranks of `communicator` (more than one: every rank steps its
    /// slab on the CPU engine, `crate::distributed`); every rank must build the same scene with
    /// the same options. One rank is one process, as without it.
    pub fn communicator(mut self, communicator: std::sync::Arc<dyn crate::distributed::Communicator>) -> Self {
        self.cluster.communicator = Some(communicator);
        self
    }

    /// As [`SimulationBuilder::communicator`], for a program whose calls only rank 0 makes
    /// (the desktop app): this builder runs on rank 0, and every engine call goes to the other
    /// ranks, which wait in [`crate::distributed::serve`] and make it on their shares.
    pub fn leader(mut self, communicator: std::sync::Arc<dyn crate::distributed::Communicator>) -> Self {
        self.cluster.communicator = Some(communicator);
        self.cluster.led = true;
        self
    }

    /// With a [`SimulationBuilder::communicator`]: exchange the halo every `m` steps (a halo
    /// `2m` planes wide) instead of the engine's choice from the measured latency. Contacts and
    /// sleeping exchange every step whatever is asked.
    pub fn steps_per_exchange(mut self, m: u32) -> Self {
        self.cluster.steps_per_exchange = Some(m);
        self
    }

    /// Splits the simulation across the ranks `cluster` names (a restored one as before).
    pub(crate) fn cluster(mut self, cluster: Cluster) -> Self {
        self.cluster = cluster;
        self
    }

    /// The ranks this builder splits a simulation across.
    pub(crate) fn cluster_of(&self) -> Cluster {
        self.cluster.clone()
    }

    /// Validates the scene, builds the state and opens the engine.
    pub fn build(self, scene: &Scene) -> Result<Simulation, Error> {
        scene.validate()?;
        // `dt = "auto"` follows the body it is built for.
        let scene = Scene { sim: scene.resolved_params()?, ..scene.clone() };
        let layout = scene.layout()?;
        crate::memory::check_host_memory(layout.len() as u64)?;
        let params = KernelParams::new(&scene, &layout);
        let state = State::from_scene(&scene, &layout);
        let surfaces = super::surfaces::surfaces_of(&scene, &layout, &state.positions())?;
        let (engine, choice) = self.open(&scene, &layout, params, state)?;
        let mut sim = Simulation::from_parts(scene, layout, params, engine, choice, surfaces);
        sim.cluster = self.cluster;
        Ok(sim)
    }

    /// Opens the engine this builder asks for on `state`.
    pub(crate) fn open(
        &self,
        scene: &Scene,
        layout: &Layout,
        params: KernelParams,
        state: State,
    ) -> Result<(Box<dyn Engine>, EngineChoice), Error> {
        if let Some(comm) = self.cluster.communicator.as_ref().filter(|c| c.size() > 1) {
            if self.backend == Backend::Gpu {
                return Err(Error::Distributed {
                    rank: comm.rank(),
                    message: "the GPU engine does not run distributed yet; use the CPU engine (--backend cpu)"
                        .to_string(),
                });
            }
            let ranks = comm.size();
            let (c, m) = (comm.clone(), self.cluster.steps_per_exchange);
            let engine: Box<dyn Engine> = match self.cluster.led {
                true if comm.rank() != 0 => {
                    return Err(Error::Distributed {
                        rank: comm.rank(),
                        message: "only rank 0 leads a run; the other ranks call distributed::serve".to_string(),
                    });
                }
                true => Box::new(crate::distributed::LeaderEngine::open(scene, layout, params, state, c, m)?),
                false => Box::new(crate::distributed::DistributedEngine::new(scene, layout, params, state, c, m)?),
            };
            let reason = format!("distributed over {ranks} ranks, each on the CPU engine");
            return Ok((engine, EngineChoice { engine: EngineKind::Cpu, adapter: None, reason }));
        }
        let cpu = |reason: String, adapter, state| {
            let engine = CpuEngine::new(layout.clone(), params, scene.sim.integrator, state);
            Ok((Box::new(engine) as Box<dyn Engine>, EngineChoice { engine: EngineKind::Cpu, adapter, reason }))
        };
        #[cfg(not(feature = "gpu"))]
        {
            if self.backend == Backend::Gpu {
                return Err(Error::no_adapter("springcut was built without the `gpu` feature"));
            }
            cpu("built without the `gpu` feature".to_string(), None, state)
        }
        #[cfg(feature = "gpu")]
        {
            use crate::gpu::{GpuEngine, context};
            let gpu = |ctx: context::GpuContext, reason: String, state: State| {
                // Refuse before allocating anything, so an oversized lattice costs no memory.
                crate::gpu::buffers::check_fits(&ctx.device, layout.len() as u64)?;
                let adapter = Some(context::adapter_info(&ctx.info));
                let engine = GpuEngine::new(ctx, layout, params, scene.sim.integrator, &state, self.checked_shaders)?;
                Ok((Box::new(engine) as Box<dyn Engine>, EngineChoice { engine: EngineKind::Gpu, adapter, reason }))
            };
            match (self.backend, self.context.clone()) {
                (Backend::Gpu, Some(ctx)) => return gpu(ctx, "the caller supplied a device".into(), state),
                (Backend::Auto, Some(ctx)) if ctx.is_software() => {
                    let reason = format!(
                        "the caller's adapter, {}, is a software rasteriser, slower than the CPU engine",
                        ctx.info.name
                    );
                    return cpu(reason, Some(context::adapter_info(&ctx.info)), state);
                }
                (Backend::Auto, Some(ctx)) => {
                    let reason = format!(
                        "the caller's adapter {} is a hardware GPU ({:?})",
                        ctx.info.name, ctx.info.device_type
                    );
                    return gpu(ctx, reason, state);
                }
                _ => {}
            }
            match self.backend {
                Backend::Cpu => cpu("the CPU engine was asked for".into(), None, state),
                Backend::Gpu => {
                    let ctx = context::GpuContext::new()?;
                    let name = ctx.info.name.clone();
                    gpu(ctx, format!("the GPU engine was asked for; adapter {name}"), state)
                }
                Backend::Auto => match context::best_adapter() {
                    Err(e) => cpu(format!("no GPU adapter ({e})"), None, state),
                    Ok(adapter) => {
                        let info = adapter.get_info();
                        if info.device_type == wgpu::DeviceType::Cpu {
                            let reason = format!(
                                "the only adapter, {}, is a software rasteriser, slower than the CPU engine",
                                info.name
                            );
                            cpu(reason, Some(context::adapter_info(&info)), state)
                        } else {
                            let ctx = context::GpuContext::open(&adapter)?;
                            let reason = format!("hardware adapter {} ({:?})", info.name, info.device_type);
                            gpu(ctx, reason, state)
                        }
                    }
                },
            }
        }
    }
}
