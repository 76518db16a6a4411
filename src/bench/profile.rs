//! Where a step's time goes: each kernel (GPU) or pass (CPU) timed on its own.

use serde::Serialize;

use super::report::engine_name;
use springcut::Error;
use springcut::Scene;
use springcut::{Backend, Simulation};

/// `{"case": "profile", …}`: one kernel or pass of a step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProfileCase {
    /// [`engine_name`].
    pub backend: &'static str,
    /// Particles in the scene.
    pub particles: usize,
    /// The kernel's or pass's name (`submit + wait`: the GPU's sync, outside the shares).
    pub kernel: &'static str,
    /// Microseconds per dispatch.
    pub us: f64,
    /// Its share of a step.
    pub share: f64,
}

/// One case per kernel: microseconds per dispatch and its share of a step, over a profile of
/// about 2 s of the scene in motion.
pub fn profile_cases(scene: &Scene, backend: Backend) -> Result<Vec<ProfileCase>, Error> {
    // A moving scene, as `bench` measures it.
    let mut scene = scene.clone();
    scene.sim.sleep_speed = 0.0;
    // Short runs read slow (caches, clocks, thread pool): a trial sizes a ~2 s profile.
    let trial: f64 = Simulation::new(&scene, backend)?.profile(5)?.iter().map(|(_, t)| t).sum();
    let repeats = (2.0 / trial.max(1e-6)).clamp(10.0, 5000.0) as u32;
    let sim = Simulation::new(&scene, backend)?;
    let (backend, particles) = (engine_name(&sim), sim.particle_count());
    let passes = sim.profile(repeats)?;
    let total: f64 = passes.iter().filter(|(name, _)| *name != "submit + wait").map(|(_, t)| t).sum();
    Ok(passes
        .into_iter()
        .map(|(kernel, t)| ProfileCase { backend, particles, kernel, us: t * 1e6, share: t / total })
        .collect())
}
