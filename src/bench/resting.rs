//! What a step costs once the scene rests, measured through `Simulation::step(n)`: calls in
//! which the scene falls asleep part way and goes on resting, against the awake steps before.
//!
//! A call made while everything already sleeps costs nothing at the facade, so timing such
//! calls says nothing about the engines. Each round therefore wakes the resting scene and times
//! two calls: `step(q)`, the `q` quiet steps until it sleeps again (awake steps: the active
//! cost), and `step(q + m)`, the same and then `m` steps at rest inside the same call. Their
//! difference over `m` is the cost of a resting step (`m` = 100 `q`: resting steps should be
//! free, and the more of them, the less the noise of the awake part weighs); the two calls
//! alternate, and each figure is the median over the rounds.

use std::time::Instant;

use serde::Serialize;

use super::report::engine_name;
use springcut::Error;
use springcut::Scene;
use springcut::{Backend, Simulation};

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

/// A step at rest inside a `step(n)` call against an awake step of the same scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RestingTimes {
    /// [`engine_name`].
    pub backend: &'static str,
    /// Particles in the scene.
    pub particles: usize,
    /// Simulated seconds from the start until everything first slept.
    pub asleep_after_s: f64,
    /// Steps a woken, resting scene computes before it sleeps again (`q`).
    pub steps_to_sleep: u64,
    /// Steps at rest after those in each long call (`m`).
    pub resting_steps: u64,
    /// Rounds of the two calls.
    pub rounds: usize,
    /// Seconds per awake step: the median of `step(q)`'s time over `q`.
    pub active_s_per_step: f64,
    /// Seconds per resting step: the median of (`step(q + m)` − `step(q)`) over `m`.
    pub resting_s_per_step: f64,
    /// Resting over active.
    pub ratio_to_active: f64,
}

/// The quiet time the measurement sleeps after: the scene's, at most this, so that each round's
/// awake part stays short (the cost of a step does not depend on it).
const SLEEP_AFTER_S: f32 = 0.1;

/// Drops `scene` until everything sleeps (at most 60 simulated seconds), then times rounds of
/// the two calls for about `seconds` (at least three rounds).
pub fn resting_case(scene: &Scene, backend: Backend, seconds: f64) -> Result<RestingCase, Error> {
    if scene.sim.sleep_speed <= 0.0 {
        return Ok(RestingCase::Skipped { skipped: "sleeping is off (sim.sleep_speed = 0)" });
    }
    let mut quick = scene.clone();
    quick.sim.sleep_after = quick.sim.sleep_after.min(SLEEP_AFTER_S);
    let mut sim = Simulation::new(&quick, backend).or_else(|_| Simulation::new(scene, backend))?;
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
    // Woken at rest, the scene sleeps again after its quiet steps: count them once.
    sim.wake();
    let before = sim.steps_computed();
    while !sim.is_resting() {
        if sim.steps_computed() - before > 100_000 {
            return Err(Error::field("sim.sleep_speed", "the resting scene moves again once woken; raise sleep_speed"));
        }
        sim.step(1)?;
    }
    let q = sim.steps_computed() - before;
    let m = 100 * q;
    let mut call = |steps: u64| -> Result<f64, Error> {
        sim.wake();
        let start = Instant::now();
        sim.step(steps)?;
        let elapsed = start.elapsed().as_secs_f64();
        if !sim.is_resting() {
            return Err(Error::field("sim.sleep_speed", "the resting scene moves again once woken; raise sleep_speed"));
        }
        Ok(elapsed)
    };
    let (mut active, mut resting) = (Vec::new(), Vec::new());
    let start = Instant::now();
    while active.len() < 3 || start.elapsed().as_secs_f64() < seconds || active.len() % 2 == 0 {
        // Alternate which call goes first, so that drift falls on both alike.
        let (short, long) = if active.len() % 2 == 0 {
            let short = call(q)?;
            (short, call(q + m)?)
        } else {
            let long = call(q + m)?;
            (call(q)?, long)
        };
        active.push(short / q as f64);
        resting.push((long - short) / m as f64);
    }
    let (active_s, resting_s) = (median(&mut active), median(&mut resting));
    Ok(RestingCase::Measured(RestingTimes {
        backend: engine_name(&sim),
        particles: sim.particle_count(),
        asleep_after_s: settled,
        steps_to_sleep: q,
        resting_steps: m,
        rounds: active.len(),
        active_s_per_step: active_s,
        resting_s_per_step: resting_s,
        ratio_to_active: resting_s / active_s,
    }))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
