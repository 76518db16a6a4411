//! What the simulation reports: which engine runs and why, what a cut did, the pieces, a pick's
//! hit, energies, contacts and the implicit solver. Plain data, shared by the facade and both
//! engines.

use glam::Vec3;

/// Which engine a simulation runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EngineKind {
    /// The CPU engine (rayon), the reference the GPU engine is tested against.
    Cpu,
    /// The wgpu compute engine.
    Gpu,
}

impl EngineKind {
    /// `cpu` or `gpu`.
    pub fn name(self) -> &'static str {
        match self {
            EngineKind::Cpu => "cpu",
            EngineKind::Gpu => "gpu",
        }
    }
}

impl std::fmt::Display for EngineKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The engine chosen for a simulation, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EngineChoice {
    /// The engine running the simulation.
    pub engine: EngineKind,
    /// The GPU adapter in use (for the GPU engine) or the one passed over (for the CPU engine
    /// under [`crate::Backend::Auto`]).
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
    pub graphics_api: String,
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
    /// The piece's label: its smallest particle index (what [`crate::Simulation::piece_labels`]
    /// holds for each of its particles).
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

/// Energies of the bodies in joules.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energy {
    /// Σ ½ m v².
    pub kinetic: f64,
    /// Σ −m g·x: m·|g|·y for gravity along −y, zero at y = 0.
    pub gravity: f64,
    /// Σ ½ k (L − L₀)² over alive springs, each once (k weighed by the link's share of cells
    /// for an elastic material), plus ½·κV₀·(J − 1)² per intact lattice cell of a body with a
    /// volume term.
    pub elastic: f64,
}

impl Energy {
    /// Kinetic plus potential.
    pub fn total(&self) -> f64 {
        self.kinetic + self.gravity + self.elastic
    }
}

/// The particle contacts of the last step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactReport {
    /// Pairs of particles in contact, each counted once.
    pub pairs: u32,
    /// The deepest overlap of two collision spheres, in metres.
    pub max_penetration: f32,
}

/// How a distributed simulation splits its scene across ranks
/// ([`crate::Simulation::distribution`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DistributionReport {
    /// Ranks the scene is split across.
    pub ranks: usize,
    /// The axis the slabs are stacked along: the scene's longest extent.
    pub axis: &'static str,
    /// Particles each rank owns, by rank.
    pub owned: Vec<usize>,
    /// Halo particles this rank holds (owned by others, stepped here too).
    pub halo_particles: usize,
    /// The halo's width in lattice planes: 2 per step between exchanges.
    pub halo_planes: u32,
    /// `m`: steps between halo exchanges, chosen from the exchange's latency.
    pub steps_per_exchange: u32,
    /// Bytes all ranks send one another in one halo exchange.
    pub halo_bytes_per_exchange: u64,
    /// One empty exchange's time as measured when the run started (the largest rank's median).
    pub exchange_latency_s: f64,
}

/// What an iterative solver achieved in the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverReport {
    /// Iterations that changed the solution.
    pub iterations: u32,
    /// The residual relative to the right-hand side.
    pub relative_residual: f32,
}

impl SolverReport {
    /// From conjugate gradients' iteration count and squared residuals (now and at the start).
    pub(crate) fn from_cg(iterations: u32, rr: f32, rr0: f32) -> Self {
        let relative_residual = if rr0 > 0.0 { (rr / rr0).max(0.0).sqrt() } else { 0.0 };
        Self { iterations, relative_residual }
    }
}
