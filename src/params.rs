//! Simulation parameters and the `#[repr(C)]` mirror of the WGSL `Params` uniform.

use bytemuck::Zeroable;
use serde::Deserialize;

use crate::lattice::{self, Layout};
use crate::scene::Scene;

/// Time integration scheme. Each is a GPU kernel branch in `shaders/integrate.wgsl` with a CPU
/// twin in `src/cpu/integrate.rs`; adding one means a new variant, a new arm in both, and a
/// new name here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Integrator {
    /// The seed engine's scheme: x ← x + v·dt + ½a·dt², v ← v + a·dt, with `a` taken from the
    /// state at the start of the step for both updates. This is *not* velocity Verlet (which
    /// averages the old and new accelerations): the position update is second-order, but the
    /// velocity update is explicit Euler, so without damping it gains energy at every dt.
    /// Free fall is integrated exactly. One force evaluation per step.
    SeedVerlet,
    /// Semi-implicit (symplectic) Euler: v ← v + a·dt, then x ← x + v·dt with the new v.
    /// First order, bounded energy error, stable for dt < 2/ω_max when undamped. One force
    /// evaluation per step.
    SymplecticEuler,
    /// Forward (explicit) Euler: x ← x + v·dt with the old v, v ← v + a·dt. First order; for a
    /// reference only: undamped it gains energy at every dt (|amplification| = √(1 + ω²dt²)),
    /// and damping c stabilises it only below dt ≈ c/k. One force evaluation per step.
    ExplicitEuler,
    /// Velocity Verlet (kick-drift-kick): v ← v + ½a·dt, x ← x + v·dt, new a, v ← v + ½a′·dt.
    /// Second order, symplectic and time-reversible when undamped (bounded energy error),
    /// stable for dt < 2/ω_max. One force evaluation per step plus a second velocity pass;
    /// velocity-dependent forces (damping, drag) use the half-step velocity, which makes it
    /// first order when the body is damped.
    VelocityVerlet,
    /// Extended position-based dynamics (Macklin, Müller & Chentanez 2016): predict with the
    /// body and user forces, then `iterations` Gauss–Seidel sweeps over the links as compliant
    /// distance constraints (compliance 1/k, the paper's damping from c), coloured so that each
    /// colour runs in parallel without races; v = Δx/dt. Unconditionally stable (energy is
    /// only ever removed), first order; cost per step ≈ (1 + iterations) force passes. Links of
    /// zero stiffness carry no constraint (and so no damping).
    Xpbd,
    /// Backward Euler linearised once per step (Baraff & Witkin 1998):
    /// (M − dt·∂f/∂v − dt²·∂f/∂x)·Δv = dt·(f + dt·∂f/∂x·v), solved matrix-free by conjugate
    /// gradients over the lattice stencil (at most `iterations`, until the residual falls by
    /// `tolerance`), then v += Δv, x += dt·v. The spring Jacobian's geometric term is dropped
    /// for compressed links so the matrix stays positive definite. Unconditionally stable,
    /// first order, heavily damping at large dt; cost per step ≈ 2 + 2·(CG iterations) passes.
    ImplicitEuler,
}

impl Integrator {
    /// Every integrator, in a stable order (CLI listings, studies).
    pub const ALL: [Integrator; 6] = [
        Integrator::SeedVerlet,
        Integrator::SymplecticEuler,
        Integrator::ExplicitEuler,
        Integrator::VelocityVerlet,
        Integrator::Xpbd,
        Integrator::ImplicitEuler,
    ];

    /// The kebab-case name used in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::SeedVerlet => "seed-verlet",
            Integrator::SymplecticEuler => "symplectic-euler",
            Integrator::ExplicitEuler => "explicit-euler",
            Integrator::VelocityVerlet => "velocity-verlet",
            Integrator::Xpbd => "xpbd",
            Integrator::ImplicitEuler => "implicit-euler",
        }
    }

    /// Order of accuracy of the trajectory (global error ∝ dt^order).
    pub fn order(self) -> u32 {
        match self {
            Integrator::SeedVerlet
            | Integrator::SymplecticEuler
            | Integrator::ExplicitEuler
            | Integrator::Xpbd
            | Integrator::ImplicitEuler => 1,
            Integrator::VelocityVerlet => 2,
        }
    }

    /// Whether a step ends with the second half-kick (`shaders/kick.wgsl`).
    pub(crate) fn kicks_after_forces(self) -> bool {
        self == Integrator::VelocityVerlet
    }

    /// The kebab-case names, in the order of [`Integrator::ALL`].
    pub const NAMES: &'static [&'static str] =
        &["seed-verlet", "symplectic-euler", "explicit-euler", "velocity-verlet", "xpbd", "implicit-euler"];

    /// Parses a kebab-case name.
    #[deprecated(since = "0.2.0", note = "use `str::parse::<Integrator>()`")]
    pub fn from_name(name: &str) -> Option<Self> {
        name.parse().ok()
    }

    /// The code the kernels switch on (`INTEGRATOR_*` in `shaders/common/params.wgsl`).
    pub(crate) fn code(self) -> u32 {
        match self {
            Integrator::SeedVerlet => 0,
            Integrator::SymplecticEuler => 1,
            Integrator::ExplicitEuler => 2,
            Integrator::VelocityVerlet => 3,
            Integrator::Xpbd => 4,
            Integrator::ImplicitEuler => 5,
        }
    }
}

impl std::str::FromStr for Integrator {
    type Err = crate::error::ParseNameError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|i| i.name() == name)
            .ok_or_else(|| crate::error::ParseNameError::new("integrator", name, Self::NAMES))
    }
}

impl std::fmt::Display for Integrator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How time advances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimParams {
    /// Length of one integration step in seconds.
    pub dt: f32,
    /// Integration steps per displayed frame (the app and `render` advance this many steps per
    /// frame); [`crate::Simulation::step`] counts integration steps.
    pub substeps: u32,
    /// The scheme.
    pub integrator: Integrator,
    /// Solver iterations per step: XPBD's Gauss–Seidel sweeps, implicit Euler's largest number
    /// of conjugate-gradient iterations; the explicit schemes ignore it.
    pub iterations: u32,
    /// Implicit Euler's conjugate gradients stop once the residual has fallen by this factor.
    pub tolerance: f32,
    /// A piece whose particles all stay slower than this (m/s) for `sleep_after` seconds falls
    /// asleep: no kernel touches it until something wakes it. 0 turns sleeping off.
    pub sleep_speed: f32,
    /// Seconds of quiet before a piece falls asleep.
    pub sleep_after: f32,
    /// `Some(accuracy)`: `dt` and `substeps` are not the user's but chosen from the physics by
    /// [`SimParams::auto`] with this accuracy, again whenever a simulation is built (so a
    /// stiffer material or finer spacing gets a smaller step). Scene files say `dt = "auto"`.
    pub auto_accuracy: Option<f32>,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt: 5e-4,
            substeps: 10,
            integrator: Integrator::SeedVerlet,
            iterations: 1,
            tolerance: 1e-4,
            sleep_speed: Self::SLEEP_SPEED,
            sleep_after: Self::SLEEP_AFTER,
            auto_accuracy: None,
        }
    }
}

impl SimParams {
    /// Default sleep speed (of a particle's displacement per step, not its velocity, which a
    /// particle resting on the floor keeps reversing): 2 cm/s, a third of a millimetre per
    /// frame at 60 fps. The shipped cube-drop cube falls asleep about 8 s after landing.
    pub const SLEEP_SPEED: f32 = 0.02;
    /// Default quiet time before sleeping.
    pub const SLEEP_AFTER: f32 = 0.5;
    /// Accuracy of `dt = "auto"` when the scene names none: 0.05 rad of phase error per step
    /// in the fastest mode (the study's charts show the error this costs).
    pub const AUTO_ACCURACY: f32 = 0.05;

    /// Simulated seconds per displayed frame that [`SimParams::auto`] fits whole steps into.
    pub const FRAME: f32 = 1.0 / 60.0;
}

/// Most bodies one simulation holds: the body table lives in the uniform, and a particle's
/// body index takes the top four bits of its topology word.
pub const MAX_BODIES: usize = 16;

/// Mirrors `struct Body` in `shaders/common/params.wgsl`: one body's lattice and material.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuBody {
    /// nx, ny, nz, index of the body's first particle.
    pub lattice: [u32; 4],
    /// Rest length per family (structural, shear, bend), then the inverse mass of a free particle.
    pub rest: [f32; 4],
    /// Stiffness per family, then the axial damping coefficient.
    pub stiffness_damping: [f32; 4],
    /// Index offset of each of the 24 slots (`Lattice::index_offset`): a thread finds slot
    /// `k`'s neighbour as `i + offset` without computing its coordinates.
    pub slot_offsets: [[i32; 4]; 6],
    /// Collision radius of the body's particles, then unused.
    pub collision: [f32; 4],
}

/// Mirrors `struct Params` in `shaders/common/params.wgsl`: one uniform for every kernel.
/// Vectors are `vec4` so the std140-like uniform layout needs no hidden padding.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuParams {
    /// Particle count, body count, unused, unused.
    pub counts: [u32; 4],
    /// Gravity (xyz), then dt.
    pub gravity_dt: [f32; 4],
    /// Wind velocity (xyz), then the linear drag coefficient.
    pub wind_drag: [f32; 4],
    /// Room minimum corner (xyz), then restitution.
    pub room_min_restitution: [f32; 4],
    /// Room maximum corner (xyz), then friction.
    pub room_max_friction: [f32; 4],
    /// Integrator code, number of external forces, solver iterations, unused.
    pub mode: [u32; 4],
    /// Speed above which the watchdog calls the state exploded, CG tolerance, sleep speed
    /// (0: nothing sleeps), steps of quiet before a sleep bin sleeps (see `sleep_bin` in
    /// `shaders/common/params.wgsl`).
    pub limits: [f32; 4],
    /// Particle contacts: inverse grid cell size (cells a little over twice the largest contact
    /// distance), the largest contact distance (sum of two radii), restitution, friction.
    pub contact: [f32; 4],
    /// Hash table size of the contact grid (a power of two, a multiple of 256), contacts on (1)
    /// or off (0), unused, unused.
    pub grid: [u32; 4],
    /// Every body's constants, indexed by the body bits of the topology word.
    pub bodies: [GpuBody; MAX_BODIES],
}

/// Mirrors `struct ContactStats` in `shaders/common/params.wgsl`: the contacts of the last step.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuContactStats {
    /// Contact pairs, each counted once.
    pub pairs: u32,
    /// The deepest overlap, as the bits of a non-negative f32 (whose order is the integers').
    pub max_penetration: u32,
    /// Slots listed for `collide_respond`.
    pub responders: u32,
    pub pad: u32,
}

/// Mirrors `struct Dispatch` in `shaders/common/params.wgsl`: the workgroups (x, y, z) of an
/// indirect dispatch, and padding.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuDispatch {
    pub x: u32,
    pub y: u32,
    pub z: u32,
    pub pad: u32,
}

/// Mirrors `struct Status` in `shaders/common/params.wgsl`: the watchdog's findings.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuStatus {
    /// Steps completed since the simulation began.
    pub clock: u32,
    /// First step (1-based) at which a particle went bad, `u32::MAX` while all is well.
    pub first_bad_step: u32,
    /// 1 for a speed over the limit, 2 for a non-finite value (the larger wins).
    pub bad_kind: u32,
    /// Sleep bins asleep during the last step.
    pub asleep: u32,
    /// Per sleep bin, the last step in which one of its particles moved.
    pub last_moved: [u32; 32],
}

#[cfg(feature = "gpu")]
impl GpuStatus {
    /// Status of a fresh simulation.
    pub(crate) const HEALTHY: Self =
        Self { clock: 0, first_bad_step: u32::MAX, bad_kind: 0, asleep: 0, last_moved: [0; 32] };
}

/// Mirrors `struct ExternalForce` in `shaders/common/params.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuExternalForce {
    /// Constant force in newtons.
    pub force: [f32; 3],
    /// The particle it acts on.
    pub index: u32,
    /// Where the drag spring pulls.
    pub anchor: [f32; 3],
    /// Drag spring stiffness in N/m (0: no drag).
    pub stiffness: f32,
}

/// Mirrors `struct CutParams` in `shaders/common/params.wgsl`: one blade rectangle.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuCutParams {
    /// Rectangle origin (A), then |AB|.
    pub origin_length: [f32; 4],
    /// Unit edge direction, then the depth along d.
    pub edge_depth: [f32; 4],
    /// Unit blade direction d, unused.
    pub along: [f32; 4],
    /// Unit plane normal, then the absolute tolerance of the culling tests.
    pub normal_tolerance: [f32; 4],
    /// Bounding box of the rectangle, not inflated.
    pub box_min: [f32; 4],
    /// Bounding box of the rectangle, not inflated.
    pub box_max: [f32; 4],
    /// 1 = culling on, 0 = brute force; unused ×3.
    pub mode: [u32; 4],
}

impl GpuCutParams {
    pub(crate) fn new(r: &crate::blade::Region, culling: bool) -> Self {
        let (lo, hi) = r.aabb();
        let scale = lo.abs().max(hi.abs()).max_element();
        let v = |v: glam::Vec3, w: f32| [v.x, v.y, v.z, w];
        Self {
            origin_length: v(r.origin, r.length),
            edge_depth: v(r.edge, r.depth),
            along: v(r.along, 0.0),
            normal_tolerance: v(r.normal, CULL_TOLERANCE * (1.0 + scale)),
            box_min: v(lo, 0.0),
            box_max: v(hi, 0.0),
            mode: [culling as u32, 0, 0, 0],
        }
    }
}

/// Relative width added to the culling bounds (see `shaders/cut_links.wgsl` for why it covers
/// the rounding).
pub(crate) const CULL_TOLERANCE: f32 = 1e-5;

/// Mirrors `struct CutStats` in `shaders/common/params.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuCutStats {
    /// Particles whose links were examined.
    pub particles_tested: u32,
    /// (particle, link) tests performed: each end of a link tests it.
    pub links_tested: u32,
    /// Links broken, each once.
    pub links_cut: u32,
    /// Set by a labelling round that changed a label.
    pub labels_changed: u32,
}

/// Mirrors `struct PickParams` in `shaders/common/params.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuPickParams {
    /// Ray origin, then the pick radius.
    pub origin_radius: [f32; 4],
    /// Unit ray direction, unused.
    pub direction: [f32; 4],
}

/// Mirrors `struct Cg` in `shaders/common/params.wgsl`: implicit Euler's conjugate-gradient
/// scalars.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuCg {
    pub rr: f32,
    pub rr0: f32,
    pub pap: f32,
    pub alpha: f32,
    pub beta: f32,
    pub done: u32,
    pub iterations: u32,
    pub pad: u32,
}

/// Mirrors `struct Particle` in `shaders/common/params.wgsl`: position, then the topology word
/// ([`topology_word`]).
#[cfg(feature = "gpu")]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuParticle {
    pub x: [f32; 3],
    pub bits: u32,
}

/// Mirrors `struct Motion`: velocity, then the reach (longest alive link).
#[cfg(feature = "gpu")]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuMotion {
    pub v: [f32; 3],
    pub reach: f32,
}

/// Mirrors `struct Force`: acceleration, then the piece label.
#[cfg(feature = "gpu")]
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuForce {
    pub a: [f32; 3],
    pub label: u32,
}

/// Bits of the GPU's topology word above the 24 link bits: the host's flags (`state::flags`),
/// then `FLAG_PINNED`.
#[cfg(feature = "gpu")]
pub(crate) const FLAG_SHIFT: u32 = 24;
#[cfg(feature = "gpu")]
pub(crate) const PINNED_BIT: u32 = 4 << FLAG_SHIFT;

/// The GPU's per-particle topology word: alive mask in bits 0..23, the host's flags from bit
/// 24 (the body index among them, in bits 28..31), and `FLAG_PINNED` for a particle without
/// inverse mass.
#[cfg(feature = "gpu")]
pub(crate) fn topology_word(mask: u32, flags: u32, pinned: bool) -> u32 {
    mask | (flags << FLAG_SHIFT) | if pinned { PINNED_BIT } else { 0 }
}

/// The uniform every kernel (GPU and CPU twin) reads.
pub(crate) fn kernel_params(scene: &Scene, layout: &Layout) -> GpuParams {
    let (r, f, sim) = (&scene.room, &scene.forces, &scene.sim);
    let mut bodies = [GpuBody::zeroed(); MAX_BODIES];
    for ((slot, body), span) in bodies.iter_mut().zip(&scene.bodies).zip(layout.spans()) {
        let (p, s, l) = (body.spacing, body.material.stiffness, &span.lattice);
        *slot = GpuBody {
            lattice: [l.dims[0], l.dims[1], l.dims[2], span.base as u32],
            rest: [
                lattice::Family::Structural.rest_length(p),
                lattice::Family::Shear.rest_length(p),
                lattice::Family::Bend.rest_length(p),
                // The GPU derives every free particle's inverse mass from this and a pinned bit.
                1.0 / body.particle_mass(l),
            ],
            stiffness_damping: [s.structural, s.shear, s.bend, body.material.damping],
            slot_offsets: std::array::from_fn(|q| std::array::from_fn(|r| l.index_offset(4 * q + r) as i32)),
            collision: [scene.collision.radius_of(body), 0.0, 0.0, 0.0],
        };
    }
    let c = &scene.collision;
    // The largest contact distance R; grid cells a little over 2R wide, so that the cells from
    // x − R to x + R are at most two per axis however the products round.
    let reach = scene.bodies.iter().map(|b| 2.0 * c.radius_of(b)).fold(0.0, f32::max);
    GpuParams {
        counts: [layout.len() as u32, scene.bodies.len() as u32, 0, 0],
        gravity_dt: [f.gravity.x, f.gravity.y, f.gravity.z, sim.dt],
        wind_drag: [f.wind.x, f.wind.y, f.wind.z, f.drag],
        room_min_restitution: [r.min.x, r.min.y, r.min.z, r.restitution],
        room_max_friction: [r.max.x, r.max.y, r.max.z, r.friction],
        mode: [sim.integrator.code(), 0, sim.iterations, 0],
        limits: [speed_limit(scene), sim.tolerance, sim.sleep_speed, (sim.sleep_after / sim.dt).ceil().max(1.0)],
        contact: [1.0 / (CELL_PER_REACH * reach), reach, c.restitution, c.friction],
        grid: [crate::cpu::grid_table_size(layout.len(), layout.surface_len()), c.enabled as u32, 0, 0],
        bodies,
    }
}

/// Contact grid cell edge over the largest contact distance: over 2, so that a particle's
/// contacts lie in at most 2 × 2 × 2 cells. (Cells of 1.01 R and up to 27 per particle measured
/// slower on both engines: fewer candidates, but more buckets and a cell test per candidate.)
const CELL_PER_REACH: f32 = 2.02;

/// Speed above which the watchdog calls the state exploded: a particle crossing a lattice
/// cell per step has left the regime a mass-spring lattice can represent, and no honest motion
/// in the room comes near ten times the speed of a fall from its ceiling plus wind and launch.
fn speed_limit(scene: &Scene) -> f32 {
    let launch = scene.bodies.iter().map(|b| b.velocity.length()).fold(0.0, f32::max);
    let fall = (2.0 * scene.forces.gravity.length() * (scene.room.max - scene.room.min).max_element()).sqrt();
    let natural = 10.0 * (fall + scene.forces.wind.length() + launch) + 1.0;
    (scene.min_spacing() / scene.sim.dt).max(natural)
}
