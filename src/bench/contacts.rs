//! What particle contacts cost: each case without and with them, and the ratio of their step
//! times.

use std::time::Instant;

use serde::Serialize;

use super::BenchLine;
use super::step::{bench_scene, step_case};
use springcut::Error;
use springcut::{Backend, Simulation};
use springcut::{Collision, Scene};

/// `{"case": "contacts", …}`: steps with contacts against steps without.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactsCase {
    /// [`engine_name`](super::engine_name).
    pub backend: &'static str,
    /// Particles in the scene.
    pub particles: usize,
    /// The integrator's kebab-case name.
    pub integrator: String,
    /// Step time with contacts over step time without, each measured on its own.
    pub ratio_to_without: f64,
    /// The same, from [`interleaved_ratio`].
    pub interleaved_ratio_to_without: f64,
    /// Particle pairs in contact at the end of the run with contacts.
    pub contacts: u32,
}

/// [`step_case`] without and with particle contacts (both handed to `emit`), then the ratio of
/// their step times.
pub fn contacts_cases(
    scene: &Scene,
    backend: Backend,
    seconds: f64,
    emit: &mut dyn FnMut(BenchLine),
) -> Result<(), Error> {
    let off = step_case(&with_contacts(scene, false), backend, seconds)?;
    emit(BenchLine::Step(off.clone()));
    let on = step_case(&with_contacts(scene, true), backend, seconds)?;
    emit(BenchLine::Step(on.clone()));
    let interleaved = interleaved_ratio(scene, backend, seconds)?;
    emit(BenchLine::Contacts(ContactsCase {
        backend: on.run.backend,
        particles: on.run.particles,
        integrator: scene.sim.integrator.to_string(),
        ratio_to_without: on.seconds_per_step / off.seconds_per_step,
        interleaved_ratio_to_without: interleaved,
        contacts: on.run.contacts,
    }));
    Ok(())
}

/// Step time with contacts over step time without: the median over rounds of the two
/// simulations stepped one after the other in equal batches from the same start, so that both
/// pass through the same motion and the machine's drift falls on both alike (two [`step_case`]s
/// each measure their own stretch of time and of motion).
pub fn interleaved_ratio(scene: &Scene, backend: Backend, seconds: f64) -> Result<f64, Error> {
    const ROUNDS: u32 = 21;
    let make = |enabled| -> Result<Simulation, Error> {
        let mut sim = Simulation::new(&bench_scene(&with_contacts(scene, enabled)), backend)?;
        sim.step(2)?;
        Ok(sim)
    };
    let mut sims = [make(false)?, make(true)?];
    sims[0].step(1)?;
    let start = Instant::now();
    sims[1].step(1)?;
    let batch = (seconds / (2 * ROUNDS) as f64 / start.elapsed().as_secs_f64()).clamp(1.0, 1e5) as u64;
    let mut ratios: Vec<f64> = (0..ROUNDS)
        .map(|round| {
            let mut t = [0.0; 2];
            for k in [round as usize % 2, 1 - round as usize % 2] {
                let start = Instant::now();
                sims[k].step(batch)?;
                t[k] = start.elapsed().as_secs_f64();
            }
            Ok(t[1] / t[0])
        })
        .collect::<Result<_, Error>>()?;
    ratios.sort_by(f64::total_cmp);
    Ok(ratios[ratios.len() / 2])
}

fn with_contacts(scene: &Scene, enabled: bool) -> Scene {
    Scene { collision: Collision { enabled, ..scene.collision }, ..scene.clone() }
}
