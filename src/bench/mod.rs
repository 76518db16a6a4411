//! The benchmark harness behind `springcut bench`: what each case measures, how it is timed, and
//! the JSON line it reports.
//!
//! [`run`] walks integrators × sizes × engines and hands every line to the caller as soon as it
//! is measured (a size can take a minute); the caller prints it with `serde_json::to_string`.
//! Each case is also a function of its own ([`step_case`], [`cut_cases`], [`pick_case`],
//! [`profile_cases`], [`resting_case`], [`contacts_cases`]) for programs that want one number;
//! [`soak_case`] is the long soak behind `springcut soak`.

mod contacts;
mod cut;
#[cfg(feature = "gpu")]
mod frame;
mod memory;
mod pick;
mod profile;
mod report;
mod resting;
mod shapes;
mod soak;
mod step;
mod timing;

use serde::Serialize;

pub use contacts::{ContactsCase, contacts_cases, interleaved_ratio};
pub use cut::{CutAdvancingCase, CutCase, CutSurfaceCase, cut_cases, cut_surface_case};
#[cfg(feature = "gpu")]
pub use frame::{FrameCase, frame_case};
pub use memory::{MemoryCase, host_copy_bandwidth};
pub use pick::{PickCase, pick_case};
pub use profile::{ProfileCase, profile_cases};
pub use report::{Divergence, HeadlessRun, RunReport, engine_name};
pub use resting::{RestingCase, RestingTimes, resting_case};
pub use shapes::{SURFACE_TRIANGLES, ShapeCase, shape_cases, surface_sphere_scene};
pub use soak::{ENERGY_TOLERANCE, SoakCase, SoakRun, soak_case, soak_table, standard_runs};
pub use step::{StepCase, bench_scene, step_case};
pub use timing::time_steps;

use springcut::Backend;
use springcut::Integrator;
use springcut::Scene;
use springcut::{Argument, Error, ParseNameError};

/// What each case of a [`run`] measures (`springcut bench --measure`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Measure {
    /// Particle-steps per second of whole steps ([`step_case`]); the run starts with the
    /// [`MemoryCase`] and a [`RestingCase`] per engine.
    #[default]
    Steps,
    /// One blade step, culled and brute force ([`cut_cases`]).
    Cut,
    /// One pick, a ray through the body's centre ([`pick_case`]).
    Pick,
    /// Each kernel (GPU) or pass (CPU) of a step on its own ([`profile_cases`]).
    Profile,
    /// Mesh bodies (a sphere and a torus `size` spacings across) against cubes of as many
    /// particles, per particle-step and per particle in memory ([`shape_cases`]).
    Shapes,
    /// A frame as the app draws it, with a mesh body's surface of about 100 k triangles, with
    /// no body drawn and with particles as spheres (GPU engine only, `frame_case`; refused
    /// by a build without the `gpu` feature).
    Frame,
}

/// Particle contacts in the cases of a [`run`], against what the scene says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Collisions {
    /// Contacts on.
    On,
    /// Contacts off.
    Off,
    /// Each [`Measure::Steps`] case off, then on, then their ratio ([`contacts_cases`]).
    Both,
}

impl Collisions {
    /// The names [`Collisions::from_str`](std::str::FromStr) accepts.
    pub const NAMES: &'static [&'static str] = &["on", "off", "both"];
}

impl std::str::FromStr for Collisions {
    type Err = ParseNameError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        match name {
            "on" => Ok(Collisions::On),
            "off" => Ok(Collisions::Off),
            "both" => Ok(Collisions::Both),
            _ => Err(ParseNameError::new("collisions setting", name, Self::NAMES)),
        }
    }
}

/// What a [`run`] measures.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// Particles per side of each cube ([`Scene::with_cube_of`]).
    pub sizes: Vec<u32>,
    /// Engines to measure, each on every size.
    pub backends: Vec<Backend>,
    /// Integrators to measure; empty: the scene's.
    pub integrators: Vec<Integrator>,
    /// Wall-clock seconds to measure each case for.
    pub seconds: f64,
    /// What each case measures.
    pub measure: Measure,
    /// Particle contacts; `None`: as the scene says.
    pub collisions: Option<Collisions>,
}

impl Default for BenchOptions {
    /// Cubes of 8 to 128 particles per side on both engines, the scene's integrator, 2 s a case.
    fn default() -> Self {
        Self {
            sizes: vec![8, 16, 32, 64, 128],
            backends: vec![Backend::Cpu, Backend::Gpu],
            integrators: Vec::new(),
            seconds: 2.0,
            measure: Measure::Steps,
            collisions: None,
        }
    }
}

/// The budget a case may be given, seconds: at least a millisecond (a shorter one measures
/// nothing but the clock), at most an hour.
pub const SECONDS_RANGE: std::ops::RangeInclusive<f64> = 1e-3..=3600.0;

impl BenchOptions {
    /// Checks every option against `base` before anything is measured, so that a bad size or
    /// budget fails at once, not after minutes of other cases. Fields are named by the
    /// [`Argument`]s `Bench*` (`bench.sizes`, `bench.seconds`, ...).
    pub fn validate(&self, base: &Scene) -> Result<(), Error> {
        #[cfg(not(feature = "gpu"))]
        if self.measure == Measure::Frame {
            return Err(Error::on(
                Argument::BenchMeasure,
                "`frame` is drawn by the GPU renderer, and this springcut was built without the `gpu` feature",
            ));
        }
        if !SECONDS_RANGE.contains(&self.seconds) {
            return Err(Error::on(
                Argument::BenchSeconds,
                format!(
                    "must be a number of seconds from {} to {} per case, got {:?}",
                    SECONDS_RANGE.start(),
                    SECONDS_RANGE.end(),
                    self.seconds
                ),
            ));
        }
        if self.sizes.is_empty() {
            return Err(Error::on(Argument::BenchSizes, "lists no size; give at least one, e.g. 8,16,32"));
        }
        if self.backends.is_empty() {
            return Err(Error::on(Argument::BenchBackends, "lists no engine; give cpu, gpu or auto"));
        }
        if self.collisions == Some(Collisions::Both) && self.measure != Measure::Steps {
            return Err(Error::on(
                Argument::BenchCollisions,
                format!(
                    "`both` compares whole steps with and without contacts; it does not combine with \
                     measuring {} (use on or off there)",
                    match self.measure {
                        Measure::Cut => "blade steps",
                        Measure::Shapes => "mesh bodies against cubes",
                        Measure::Pick => "picks",
                        Measure::Frame => "frames",
                        _ => "the passes of a step",
                    }
                ),
            ));
        }
        for &n in &self.sizes {
            // The scene's own checks refuse a lattice past the 32-bit index space or the host's
            // memory; one past a single engine's limits is a `too_large` line when measured.
            base.clone().with_cube_of(n).map_err(|e| size_error(n, e))?;
        }
        Ok(())
    }
}

/// A size of [`BenchOptions::sizes`] that makes no scene, worded as that size.
fn size_error(n: u32, e: Error) -> Error {
    let why = match e {
        Error::InvalidField { message, .. } if n == 0 => message,
        Error::TooLarge { particles, message } => {
            let limit = message.split(';').next().unwrap_or_default();
            format!("{n}³ = {particles} particles are too many ({limit}); give a smaller size")
        }
        other => format!("{n} particles per side make no scene: {other}"),
    };
    Error::on(Argument::BenchSizes, format!("lists {n}: {why}"))
}

/// One line of `springcut bench`: `{"case": …, …}`, or for a [`StepCase`] the bare measurement.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "case", rename_all = "snake_case")]
pub enum BenchLine {
    /// The host's copy bandwidth.
    Memory(MemoryCase),
    /// A resting scene against the same scene falling.
    Resting(RestingCase),
    /// Repeated cuts at one blade position.
    Cut(CutCase),
    /// One blade step that breaks links.
    CutAdvancing(CutAdvancingCase),
    /// Blade steps into a mesh body with a big surface.
    CutSurface(CutSurfaceCase),
    /// Repeated picks.
    Pick(PickCase),
    /// One kernel or pass of a step.
    Profile(ProfileCase),
    /// A mesh body against a cube of as many particles.
    Shape(ShapeCase),
    /// A frame with and without the surfaces drawn.
    #[cfg(feature = "gpu")]
    Frame(FrameCase),
    /// Steps with contacts against steps without.
    Contacts(ContactsCase),
    /// A long run checked for finite state, the room and energy growth.
    Soak(SoakCase),
    /// A size that does not fit an engine: a finding, not a failure.
    TooLarge(TooLargeCase),
    /// Whole steps of one size, integrator and engine (the line has no `case`).
    #[serde(untagged)]
    Step(StepCase),
}

/// A size that does not fit one engine.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TooLargeCase {
    /// Particles the size asked for.
    pub particles: usize,
    /// The backend asked for: `cpu`, `gpu` or `auto`.
    pub backend: String,
    /// The engine's [`Error::TooLarge`] message.
    pub error: String,
}

/// Measures every integrator × size × engine of `options` on `base` (its first body replaced by
/// cubes of each size) and hands each line to `emit` as soon as it is measured.
pub fn run(base: &Scene, options: &BenchOptions, emit: &mut dyn FnMut(BenchLine)) -> Result<(), Error> {
    options.validate(base)?;
    let mut base = base.clone();
    match options.collisions {
        Some(Collisions::On) => base.collision.enabled = true,
        Some(Collisions::Off) => base.collision.enabled = false,
        _ => {}
    }
    let integrators =
        if options.integrators.is_empty() { vec![base.sim.integrator] } else { options.integrators.clone() };
    if options.measure == Measure::Steps {
        emit(BenchLine::Memory(MemoryCase { host_copy_gb_s: host_copy_bandwidth() }));
        // The scene as given (cube-drop's 10³ cube): active, then at rest.
        for &backend in &options.backends {
            emit(BenchLine::Resting(resting_case(&base, backend, options.seconds)?));
        }
    }
    for &integrator in &integrators {
        let mut base = base.clone();
        // The integrator each line names is the one measured: `integrator = "auto"` would choose
        // again for each size.
        (base.sim.integrator, base.sim.auto_integrator) = (integrator, false);
        for &n in &options.sizes {
            let scene = base.clone().with_cube_of(n)?;
            for &backend in &options.backends {
                let seconds = options.seconds;
                let result = match options.measure {
                    Measure::Profile => profile_cases(&scene, backend)
                        .map(|cases| cases.into_iter().for_each(|c| emit(BenchLine::Profile(c)))),
                    Measure::Pick => pick_case(&scene, backend, seconds).map(|c| emit(BenchLine::Pick(c))),
                    Measure::Shapes => shape_cases(&base, n, backend, seconds)
                        .map(|cases| cases.into_iter().for_each(|c| emit(BenchLine::Shape(c)))),
                    Measure::Cut => cut_cases(&scene, backend, seconds, emit)
                        .and_then(|()| cut_surface_case(&base, n, backend).map(|c| emit(BenchLine::CutSurface(c)))),
                    // Drawn on the GPU engine's own device; once per size.
                    #[cfg(feature = "gpu")]
                    Measure::Frame if backend == Backend::Cpu => Ok(()),
                    #[cfg(feature = "gpu")]
                    Measure::Frame => frame_case(&base, n, seconds).map(|c| emit(BenchLine::Frame(c))),
                    // Refused by `validate`.
                    #[cfg(not(feature = "gpu"))]
                    Measure::Frame => Ok(()),
                    Measure::Steps if options.collisions == Some(Collisions::Both) => {
                        contacts_cases(&scene, backend, seconds, emit)
                    }
                    Measure::Steps => step_case(&scene, backend, seconds).map(|c| emit(BenchLine::Step(c))),
                };
                match result {
                    Err(e @ Error::TooLarge { .. }) => emit(BenchLine::TooLarge(TooLargeCase {
                        particles: scene.layout()?.len(),
                        backend: format!("{backend:?}").to_lowercase(),
                        error: e.to_string(),
                    })),
                    other => other?,
                }
            }
        }
    }
    Ok(())
}
