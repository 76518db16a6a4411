//! The cost of one pick.

use std::time::Instant;

use glam::Vec3;
use serde::Serialize;

use super::report::engine_name;
use springcut::Error;
use springcut::Scene;
use springcut::interaction::Ray;
use springcut::{Backend, Simulation};

/// `{"case": "pick", …}`: one ray picked again and again.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PickCase {
    /// Particles in the scene.
    pub particles: usize,
    /// [`engine_name`].
    pub backend: &'static str,
    /// The GPU adapter in use, or the one `auto` passed over.
    pub adapter: Option<String>,
    /// Mean seconds per pick.
    pub seconds_per_pick: f64,
    /// The particle the ray hit.
    pub hit: Option<u32>,
    /// Picks timed.
    pub repeats: u32,
}

/// Time per pick over about `seconds`: a ray from outside through the body's centroid (a hit),
/// repeated.
pub fn pick_case(scene: &Scene, backend: Backend, seconds: f64) -> Result<PickCase, Error> {
    let mut sim = Simulation::new(scene, backend)?;
    sim.step(2)?;
    let c = sim.centroid()?;
    let ray = Ray::new(c + Vec3::new(5.0, 3.0, 4.0), -Vec3::new(5.0, 3.0, 4.0));
    let hit = sim.pick(&ray)?;
    let mut n = 0u32;
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < seconds || n < 3 {
        std::hint::black_box(sim.pick(&ray)?);
        n += 1;
    }
    Ok(PickCase {
        particles: sim.particle_count(),
        backend: engine_name(&sim),
        adapter: sim.adapter_info().map(|a| a.name.clone()),
        seconds_per_pick: start.elapsed().as_secs_f64() / n as f64,
        hit: hit.map(|h| h.particle),
        repeats: n,
    })
}
