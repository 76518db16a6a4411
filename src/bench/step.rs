//! The main case: particle-steps per second of whole steps, with the memory and traffic they
//! move.

use serde::Serialize;

use super::report::RunReport;
use super::timing::time_steps;
use springcut::Backend;
use springcut::Error;
use springcut::Scene;
use springcut::SimParams;

/// A line with no `case`: [`RunReport`]'s fields, then what a step costs in memory.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepCase {
    /// The run's size, speed and end state.
    #[serde(flatten)]
    pub run: RunReport,
    /// Bytes of engine state per particle.
    pub bytes_per_particle: u64,
    /// Bytes a step reads and writes per particle, where the engine can say.
    pub traffic_per_particle_step: Option<u64>,
    /// That traffic over the measured step time, GB/s.
    pub bandwidth_gb_s: Option<f64>,
    /// Whether particle contacts were on.
    pub collisions: bool,
    /// Seconds per step (not written: [`RunReport::seconds`] is the whole measurement).
    #[serde(skip)]
    pub seconds_per_step: f64,
}

/// The scene as `bench` runs it. The cost of a moving scene: a cube that came to rest and slept
/// would make steps free.
pub fn bench_scene(scene: &Scene) -> Scene {
    let mut scene = scene.clone();
    scene.sim.sleep_speed = 0.0;
    // A method the scene's dt is too long for gets a step from the physics (the cost of a
    // step barely depends on its length).
    let critical = scene.stability(scene.sim.integrator).critical_dt;
    if scene.sim.dt >= critical {
        scene.sim.auto_accuracy = Some(SimParams::AUTO_ACCURACY);
    }
    scene
}

/// Whole steps of [`bench_scene`] on `backend` for about `seconds`, after a warm-up.
pub fn step_case(scene: &Scene, backend: Backend, seconds: f64) -> Result<StepCase, Error> {
    let scene = bench_scene(scene);
    let mut sim = crate::cluster::builder().backend(backend).build(&scene)?;
    sim.step(2)?; // warm-up: pipelines, caches, thread pool
    let before = sim.steps_taken();
    let per_step = time_steps(&mut sim, seconds)?;
    let steps = sim.steps_taken() - before;
    sim.contacts()?; // a failure to read them fails the case (the run report would write 0)
    let traffic = sim.traffic_per_particle_step();
    Ok(StepCase {
        run: RunReport::of(&sim, steps, per_step * steps as f64, sim.centroid()?.is_finite())?,
        bytes_per_particle: sim.bytes_per_particle(),
        traffic_per_particle_step: traffic,
        bandwidth_gb_s: traffic.map(|t| t as f64 * sim.particle_count() as f64 / per_step / 1e9),
        collisions: scene.collision.enabled,
        seconds_per_step: per_step,
    })
}
