//! The cost of a step once the scene has come to rest (everything asleep) against the same scene
//! falling.

use serde::Serialize;

use super::report::engine_name;
use super::timing::time_steps;
use crate::error::Error;
use crate::scene::Scene;
use crate::{Backend, Simulation};

/// `{"case": "resting", …}`: the times, or why there are none.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum RestingCase {
    /// The scene never sleeps.
    Skipped {
        /// Why.
        skipped: &'static str,
    },
    /// Both times.
    Measured(RestingTimes),
}

/// A step of the scene at rest against a step of it falling.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RestingTimes {
    /// [`engine_name`].
    pub backend: &'static str,
    /// Particles in the scene.
    pub particles: usize,
    /// Simulated seconds until everything slept.
    pub asleep_after_s: f64,
    /// Seconds per step with sleeping off.
    pub active_s_per_step: f64,
    /// Seconds per step once asleep.
    pub resting_s_per_step: f64,
    /// Resting over active.
    pub ratio_to_active: f64,
}

/// Times `scene` falling (sleeping off) and then at rest, about `seconds` each. Fails where the
/// scene does not come to rest within 60 simulated seconds.
pub fn resting_case(scene: &Scene, backend: Backend, seconds: f64) -> Result<RestingCase, Error> {
    if scene.sim.sleep_speed <= 0.0 {
        return Ok(RestingCase::Skipped { skipped: "sleeping is off (sim.sleep_speed = 0)" });
    }
    // Active: the same scene with sleeping off, so that no step of the measurement is free.
    let mut awake = scene.clone();
    awake.sim.sleep_speed = 0.0;
    let mut sim = Simulation::new(&awake, backend)?;
    sim.step(2)?;
    let active = time_steps(&mut sim, seconds)?;
    let mut sim = Simulation::new(scene, backend)?;
    let limit = 60.0; // simulated seconds
    let frame = scene.sim.substeps.max(1) as u64;
    while !sim.is_resting() && sim.time() < limit {
        sim.step(frame * 10)?;
    }
    if !sim.is_resting() {
        return Err(Error::field(
            "sim.sleep_speed",
            format!("the scene did not come to rest within {limit} s; raise sleep_speed or damping"),
        ));
    }
    let settled = sim.time();
    let resting = time_steps(&mut sim, seconds)?;
    Ok(RestingCase::Measured(RestingTimes {
        backend: engine_name(&sim),
        particles: sim.particle_count(),
        asleep_after_s: settled,
        active_s_per_step: active,
        resting_s_per_step: resting,
        ratio_to_active: resting / active,
    }))
}
