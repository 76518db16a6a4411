//! The stability sweep: the largest stable dt of every integrator against stiffness and
//! damping, found by bisection, next to the prediction of [`Stability`].

use std::path::Path;

use super::{Plan, StabilityPoint, Study, StudyOptions, progress};
use springcut::BodyDesc;
use springcut::Error;
use springcut::Scene;
use springcut::Stability;
use springcut::{Backend, Simulation};
use springcut::{Integrator, SimParams};

/// The largest stable dt of every integrator against stiffness and damping, by bisection.
pub(super) fn sweep(
    scene: &Scene,
    options: &StudyOptions,
    plan: &Plan,
    study: &mut Study,
    out: &Path,
) -> Result<(), Error> {
    let cases = plan.stiffness_factors.len() + plan.damping_factors.len();
    let bar = progress(options.progress, (Integrator::ALL.len() * cases) as u64, "stability");
    let base = scene.body().material;
    let sweeps = plan.stiffness_factors.iter().map(|&f| (f, 1.0)).chain(plan.damping_factors.iter().map(|&f| (1.0, f)));
    for (stiffness, damping) in sweeps {
        for integrator in Integrator::ALL {
            let mut body = scene.body().clone();
            body.material = base.scaled(stiffness as f32, damping as f32);
            let constants = body.constants(&body.lattice()?);
            let predicted = Stability::with_drag(&body, integrator, scene.forces.drag).critical_seconds;
            let Some(measured) = largest_stable_dt(scene, &body, integrator, predicted, plan)? else {
                study.skipped.push(format!(
                    "stability: {integrator} k = {:e} N/m, c = {:e} N·s/m: the bisection's dt (predicted \
                     {predicted:.3e} s) would take over the budget of {} steps",
                    constants.stiffness[0], constants.damping[0], plan.max_steps
                ));
                study.write(out)?;
                bar.inc(1);
                continue;
            };
            study.stability.push(StabilityPoint {
                integrator: integrator.name().into(),
                stiffness: constants.stiffness[0],
                damping: constants.damping[0],
                measured_dt: measured,
                predicted_dt: predicted,
            });
            study.write(out)?;
            bar.inc(1);
        }
    }
    bar.finish();
    Ok(())
}

/// The scene's body with `body`'s material, gravity off, every particle displaced by up to 2 %
/// of the spacing (a fixed pseudo-random pattern, so that every mode, the fastest included,
/// starts excited) and let go (the pins, if any, hold): stable at dt when the watchdog stays
/// quiet and kinetic plus elastic energy stays below 10× its start over the plan's span.
/// Without the jitter a smooth initial shape leaves the fastest modes at rounding level, and a
/// slowly unstable dt takes longer than any span to show.
fn stable_at(scene: &Scene, body: &BodyDesc, integrator: Integrator, dt: f64, span: f32) -> bool {
    let mut scene = scene.clone();
    scene.bodies = vec![body.clone()];
    scene.forces.gravity = glam::Vec3::ZERO;
    let iterations = if integrator == Integrator::ImplicitEuler { 40 } else { 4 };
    scene.sim =
        SimParams { dt: dt as f32, substeps: 1, integrator, iterations, sleep_speed: 0.0, ..SimParams::default() };
    let Ok(mut sim) = Simulation::new(&scene, Backend::Cpu) else { return false };
    let p = body.spacing;
    let jitter = |i: usize, axis: usize| {
        let h = (i as u64 * 3 + axis as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
        (h as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * 0.02 * p
    };
    let Ok(positions) = sim.positions() else { return false };
    let jittered: Vec<glam::Vec3> = positions
        .iter()
        .enumerate()
        .map(|(i, x)| *x + glam::Vec3::new(jitter(i, 0), jitter(i, 1), jitter(i, 2)))
        .collect();
    if sim.set_positions(&jittered).is_err() {
        return false;
    }
    // A readback that fails counts as unstable.
    let mechanical = |sim: &Simulation| sim.energy().map_or(f64::INFINITY, |e| e.kinetic + e.elastic);
    let start = mechanical(&sim);
    let steps = ((span as f64 / dt).ceil() as u64).max(10);
    let chunk = (steps / 20).max(1);
    let mut done = 0;
    while done < steps {
        if sim.step(chunk).is_err() {
            return false;
        }
        let e = mechanical(&sim);
        if !e.is_finite() || e > 10.0 * start {
            return false;
        }
        done += chunk;
    }
    true
}

/// Bisection (on log dt) between a stable and an unstable dt around the prediction; `None`
/// when its smallest dt would take more than the plan's step budget.
fn largest_stable_dt(
    scene: &Scene,
    body: &BodyDesc,
    integrator: Integrator,
    predicted: f64,
    plan: &Plan,
) -> Result<Option<f64>, Error> {
    // No prediction (XPBD: unconditionally stable): start from a frame.
    let guess = if predicted > 0.0 && predicted.is_finite() { predicted } else { SimParams::FRAME as f64 };
    let stable = |dt: f64| stable_at(scene, body, integrator, dt, plan.stability_span);
    // A bracket that does not put the prediction itself on a bisection point.
    let (mut lo, mut hi) = (guess / 50.0, guess * 3.7);
    let steps = plan.stability_span as f64 / lo;
    if steps.is_nan() || steps > plan.max_steps as f64 || (lo as f32) < f32::MIN_POSITIVE {
        return Ok(None);
    }
    if !stable(lo) {
        return Ok(Some(0.0));
    }
    while stable(hi) {
        lo = hi;
        hi *= 4.0;
        if hi > 1.0 {
            return Ok(Some(lo));
        }
    }
    for _ in 0..plan.bisections {
        let mid = (lo * hi).sqrt();
        if stable(mid) { lo = mid } else { hi = mid }
    }
    Ok(Some(lo))
}
