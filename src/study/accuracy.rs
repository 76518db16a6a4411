//! The accuracy sweep: every integrator at a ladder of dt against the converged f64 reference,
//! its error, energy drift and cost.

use std::path::Path;
use std::time::Instant;

use super::{Plan, Point, Study, StudyOptions, progress};
use springcut::Error;
use springcut::Scene;
use springcut::Stability;
use springcut::reference::{Reference, Trajectory};
use springcut::{Backend, Simulation};
use springcut::{Integrator, SimParams};

/// The dt sweep of every integrator against the converged f64 reference.
pub(super) fn sweep(
    scene: &Scene,
    options: &StudyOptions,
    plan: &Plan,
    study: &mut Study,
    out: &Path,
) -> Result<(), Error> {
    let size = scene.body().size.max_element().max(scene.body().spacing) as f64;
    let times: Vec<f64> = (1..=plan.samples).map(|s| plan.span * s as f64 / plan.samples as f64).collect();
    let reference = Reference::new(scene)?.converged(1e-4, &times, size, 6)?;
    study.reference_dt = reference.dt;
    study.write(out)?;

    let sample = plan.span / plan.samples as f64;
    let iterations = |i: Integrator| match i {
        Integrator::Xpbd => plan.xpbd_iterations,
        Integrator::ImplicitEuler => plan.cg_iterations,
        _ => &[1][..],
    };
    let runs: usize =
        Integrator::ALL.iter().map(|&i| iterations(i).len()).sum::<usize>() * plan.rungs * options.backends.len();
    let bar = progress(options.progress, runs as u64, "accuracy");
    for integrator in Integrator::ALL {
        let stability = Stability::with_drag(scene.body(), integrator, scene.forces.drag);
        let critical = stability.critical_seconds;
        if let Some(why) = stability.no_step_reason(integrator) {
            study.skipped.push(format!("accuracy: {integrator}: no run ({why})"));
            bar.inc((iterations(integrator).len() * plan.rungs * options.backends.len()) as u64);
            continue;
        }
        // The coarsest dt that divides the sample interval and sits under 90 % of the limit
        // (and under a frame, for XPBD, which has none).
        let largest = (0.9 * critical).min(sample).min(SimParams::FRAME as f64);
        let first = (sample / largest).ceil().max(1.0);
        for &iterations in iterations(integrator) {
            for rung in 0..plan.rungs {
                let dt = sample / (first * (1u64 << rung) as f64);
                let steps = plan.span / dt;
                // NaN-safe: a dt of 0 or NaN is over the budget too.
                if steps.is_nan() || steps > plan.max_steps as f64 {
                    study.skipped.push(format!(
                        "accuracy: {integrator} dt = {dt:.3e} s (stability bound {critical:.3e} s): {steps:.3e} \
                         steps, over the budget of {}",
                        plan.max_steps
                    ));
                    study.write(out)?;
                    bar.inc(options.backends.len() as u64);
                    continue;
                }
                for &backend in &options.backends {
                    let point = accuracy_point(scene, integrator, iterations, dt, backend, &reference, size)?;
                    study.points.push(point);
                    study.write(out)?;
                    bar.inc(1);
                }
            }
        }
    }
    bar.finish();
    Ok(())
}

/// One run: `scene` with `integrator` at `dt` on `backend`, measured against `reference` at its
/// sample times (distances over the body's `size`).
fn accuracy_point(
    scene: &Scene,
    integrator: Integrator,
    iterations: u32,
    dt: f64,
    backend: Backend,
    reference: &Trajectory,
    size: f64,
) -> Result<Point, Error> {
    let mut scene = scene.clone();
    scene.sim = SimParams {
        dt: dt as f32,
        substeps: ((1.0 / 60.0) / dt).round().max(1.0) as u32,
        integrator,
        iterations,
        // Accuracy is measured on the motion itself: nothing may freeze.
        sleep_speed: 0.0,
        ..SimParams::default()
    };
    // Warm the engine up (thread pool, pipelines) on a throwaway copy before timing.
    Simulation::new(&scene, backend)?.step(8).ok();
    let mut sim = Simulation::new(&scene, backend)?;
    let start_energy = sim.energy()?.total();
    let exchanged = reference.energy.iter().map(|e| (e - reference.energy0).abs()).fold(0.0, f64::max);
    let mut elapsed = 0.0;
    let (mut error, mut drift) = (Some(0.0f64), Some(0.0f64));
    let mut done = 0u64;
    for (s, &t) in reference.times.iter().enumerate() {
        let target = (t / dt).round() as u64;
        let start = Instant::now();
        let stepped = sim.step(target - done);
        elapsed += start.elapsed().as_secs_f64();
        done = target;
        if stepped.is_err() {
            (error, drift) = (None, None);
            break;
        }
        let x = sim.positions()?;
        let rms = (x.iter().zip(&reference.positions[s]).map(|(p, q)| p.as_dvec3().distance_squared(*q)).sum::<f64>()
            / x.len() as f64)
            .sqrt();
        error = error.map(|e| e.max(rms / size));
        // Energies as changes since the start, so that constant terms (pinned particles'
        // height) cancel whatever convention each side uses.
        let change = sim.energy()?.total() - start_energy;
        let reference_change = reference.energy[s] - reference.energy0;
        drift = drift.map(|d| d.max((change - reference_change).abs() / exchanged.max(f64::MIN_POSITIVE)));
    }
    let simulated = done as f64 * dt;
    Ok(Point {
        integrator: integrator.name().into(),
        dt,
        substeps: scene.sim.substeps,
        iterations,
        error,
        energy_drift: drift,
        seconds: elapsed / simulated.max(f64::MIN_POSITIVE),
        backend: format!("{:?}", sim.engine_choice().engine).to_lowercase(),
        adapter: match sim.engine_choice().engine {
            springcut::EngineKind::Gpu => sim.engine_choice().adapter.as_ref().map(|a| a.name.clone()),
            springcut::EngineKind::Cpu => None,
        },
    })
}
