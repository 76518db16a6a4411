//! Timing whole steps: batches that double until a batch's sync is a small cost.

use std::time::Instant;

use springcut::Error;
use springcut::Simulation;

/// Seconds per step over about `seconds` of wall clock, in doubling batches.
///
/// A batch grows while it takes under a tenth of the budget, so the wait at the end of each
/// batch (a GPU submit and poll) is a small part of what is measured; a resting scene's steps
/// are free, so the batch stops growing at a million steps.
pub fn time_steps(sim: &mut Simulation, seconds: f64) -> Result<f64, Error> {
    let mut batch = 1u64;
    let mut steps = 0u64;
    let start = Instant::now();
    // At least one batch, so that a tiny budget still measures something.
    // Distributed, every rank steps alike: the slowest rank's clock decides for all.
    let slowest = |t: f64| crate::cluster::world().map_or(Ok(t), |w| w.max_f64(t));
    while steps == 0 || slowest(start.elapsed().as_secs_f64())? < seconds {
        let t = Instant::now();
        sim.step(batch)?;
        steps += batch;
        if slowest(t.elapsed().as_secs_f64())? < seconds / 10.0 && batch < 1 << 20 {
            batch *= 2;
        }
    }
    Ok(slowest(start.elapsed().as_secs_f64())? / steps as f64)
}
