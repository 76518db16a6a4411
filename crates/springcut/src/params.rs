//! Simulation parameters: how time advances ([`SimParams`]) and by which scheme
//! ([`Integrator`]). What the kernels read of them is packed in `src/uniforms.rs`.

use serde::Deserialize;

/// Time integration scheme. Each is a GPU kernel branch in `shaders/integrate.wgsl` with a CPU
/// twin in `src/cpu/integrate.rs`; adding one means a new variant, a new arm in both, and a
/// new name here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Integrator {
    /// The scheme of the original paper's engine (hence `seed-verlet`): x ← x + v·dt + ½a·dt²,
    /// v ← v + a·dt, with `a` taken from the state at the start of the step for both updates.
    /// This is *not* velocity Verlet (which averages the old and new accelerations): the
    /// position update is second-order, but the velocity update is explicit Euler, so without
    /// damping it gains energy at every dt.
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

    /// The kebab-case names, in the order of [`Integrator::ALL`].
    pub const NAMES: &'static [&'static str] =
        &["seed-verlet", "symplectic-euler", "explicit-euler", "velocity-verlet", "xpbd", "implicit-euler"];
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
    /// [`Scene::auto_params`](crate::Scene::auto_params) with this accuracy, again whenever a
    /// simulation is built (so a stiffer material or finer spacing gets a smaller step). Scene
    /// files say `dt = "auto"`.
    pub auto_accuracy: Option<f32>,
    /// `integrator`, `iterations`, `dt` and `substeps` chosen by
    /// [`Scene::choose_integrator`](crate::Scene::choose_integrator) at `auto_accuracy`
    /// whenever a simulation is built (scene files say `integrator = "auto"`, with
    /// `dt = "auto"`). A snapshot keeps the integrator chosen, not the choice.
    pub auto_integrator: bool,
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
            auto_integrator: false,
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

    /// Simulated seconds per displayed frame that [`Scene::auto_params`](crate::Scene::auto_params)
    /// fits whole steps into.
    pub const FRAME: f32 = 1.0 / 60.0;

    /// A time step given in f64 seconds (a scene file, a command line) as the f32 the kernels
    /// use, refused where f32 would change its meaning: a dt below the smallest normal f32
    /// (1.2e-38 s) would round to 0 (or lose its precision) and one above f32's range to
    /// infinity. `field` names the source in the error.
    pub fn dt_from_seconds(field: &str, seconds: f64) -> Result<f32, crate::error::Error> {
        let fits = seconds.is_finite() && seconds >= f32::MIN_POSITIVE as f64 && seconds <= f32::MAX as f64;
        if !fits {
            return Err(crate::error::Error::field(
                field,
                format!(
                    "must be a positive time step in seconds between {:e} and {:e} (what an f32 holds), got {seconds:e}",
                    f32::MIN_POSITIVE,
                    f32::MAX
                ),
            ));
        }
        Ok(seconds as f32)
    }
}

/// Most bodies one simulation holds: the body table lives in the uniform, and a particle's
/// body index takes the top four bits of its topology word.
pub const MAX_BODIES: usize = 16;
