//! The scene-level views of the physics below it: the stability bounds of all its bodies and the
//! time step chosen from them (`dt = "auto"`). They are the scene's, so that neither `params` nor
//! `stability` needs to know what a scene is.

use super::Scene;
use crate::body::BodyDesc;
use crate::error::Error;
use crate::params::{Integrator, SimParams};
use crate::stability::{Stability, f32_at_most};

impl Scene {
    /// Bounds for every body at once, in the scene's air drag: the fastest frequency and damping
    /// rate of any body, and the smallest critical step (bodies share one dt).
    pub fn stability(&self, integrator: Integrator) -> Stability {
        self.bodies
            .iter()
            .map(|b| Stability::with_drag(b, integrator, self.forces.drag))
            .reduce(|a, b| Stability {
                omega_max: a.omega_max.max(b.omega_max),
                gamma_max: a.gamma_max.max(b.gamma_max),
                omega_estimate: a.omega_estimate.max(b.omega_estimate),
                gamma_estimate: a.gamma_estimate.max(b.gamma_estimate),
                critical_dt: a.critical_dt.min(b.critical_dt),
                critical_seconds: a.critical_seconds.min(b.critical_seconds),
            })
            .unwrap_or(Stability {
                omega_max: 0.0,
                gamma_max: 0.0,
                omega_estimate: 0.0,
                gamma_estimate: 0.0,
                critical_dt: f32::INFINITY,
                critical_seconds: f64::INFINITY,
            })
    }

    /// A time step from the physics instead of a guess: the largest dt that is both under half
    /// of the integrator's critical dt ([`Scene::stability`], for the bodies and air drag) and
    /// keeps the phase error per step of the body's fastest mode under `accuracy` radians
    /// (≈ θ²/2 for the first-order schemes, θ³/24 for velocity Verlet, θ = ω_max·dt); then
    /// rounded down so that a whole number of steps makes one 1/60 s frame, which is
    /// `substeps`. Computed in f64. Fails when the integrator has no stable step for the scene
    /// (seed Verlet or explicit Euler without damping), when the stable steps are too small for
    /// one frame to hold them (more than `u32::MAX` substeps, or below what an f32 holds), or
    /// when `accuracy` is not a positive number.
    pub fn auto_params(&self, integrator: Integrator, accuracy: f32) -> Result<SimParams, Error> {
        self.auto_params_of_order(integrator, accuracy, integrator.order())
    }

    /// [`Scene::auto_params`] with the accuracy rule of a scheme of this order.
    fn auto_params_of_order(&self, integrator: Integrator, accuracy: f32, order: u32) -> Result<SimParams, Error> {
        if !(accuracy.is_finite() && accuracy > 0.0) {
            return Err(Error::field("accuracy", format!("must be a positive phase error in radians, got {accuracy}")));
        }
        let stability = self.stability(integrator);
        if stability.critical_seconds <= 0.0 {
            let reason = stability.no_step_reason(integrator).unwrap_or_default();
            return Err(Error::field("sim.integrator", format!("has no stable time step for this scene: {reason}")));
        }
        let constant = if order >= 2 { 24.0 } else { 2.0 };
        let order = order as f64;
        let by_accuracy = |omega: f64| {
            if omega > 0.0 { (accuracy as f64 * constant).powf(1.0 / (order + 1.0)) / omega } else { f64::INFINITY }
        };
        let omega = stability.omega_estimate as f64;
        let frame = SimParams::FRAME as f64;
        let dt = (0.5 * stability.critical_seconds).min(by_accuracy(omega)).min(frame);
        let substeps = (frame / dt).ceil().max(1.0);
        if substeps > u32::MAX as f64 || dt < f32::MIN_POSITIVE as f64 {
            let others = if integrator == Integrator::Xpbd { "implicit-euler" } else { "xpbd or implicit-euler" };
            // The body whose own bound is the tightest: the one to change.
            let own_dt = |b: &BodyDesc| {
                let s = Stability::with_drag(b, integrator, self.forces.drag);
                (0.5 * s.critical_seconds).min(by_accuracy(s.omega_estimate as f64))
            };
            let worst = (0..self.bodies.len())
                .map(|n| (n, own_dt(&self.bodies[n])))
                .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
                .0;
            return Err(Error::field(
                "sim.dt",
                format!(
                    "\"auto\" needs dt <= {dt:.3e} s for {integrator} on this scene (body[{worst}] sets it: fastest mode \
                     {omega:.3e} rad/s, damping rate {:.3e} 1/s): {substeps:.3e} steps per 1/60 s frame, more than the \
                     {} one frame holds; lower body[{worst}]'s stiffness or damping (youngs_modulus or viscosity for a \
                     physical material) or the drag, raise its mass (density) or spacing, or use {others}",
                    stability.gamma_estimate,
                    u32::MAX
                ),
            ));
        }
        let substeps = substeps as u32;
        Ok(SimParams {
            dt: f32_at_most(frame / substeps as f64),
            substeps,
            integrator,
            auto_accuracy: Some(accuracy),
            ..SimParams::default()
        })
    }

    /// The scene's time stepping (`sim`) with `dt` and `substeps` chosen by
    /// [`Scene::auto_params`] when `auto_accuracy` asks for it, and the integrator too by
    /// [`Scene::choose_integrator`] when `auto_integrator` does (unchanged otherwise).
    pub fn resolved_params(&self) -> Result<SimParams, Error> {
        let sim = self.sim;
        match sim.auto_accuracy {
            None if sim.auto_integrator => Err(Error::field(
                "sim.integrator",
                "\"auto\" chooses dt too, from the scene's accuracy: set dt = \"auto\" or name an integrator",
            )),
            None => Ok(sim),
            Some(accuracy) if sim.auto_integrator => Ok(self.choose_integrator(accuracy)?.params),
            Some(accuracy) => {
                let auto = self.auto_params(sim.integrator, accuracy)?;
                Ok(SimParams { dt: auto.dt, substeps: auto.substeps, ..sim })
            }
        }
    }

    /// `integrator = "auto"`: the integrator, dt and solver iterations that simulate a frame at
    /// `accuracy` for the least work, by the criteria of the integrator study
    /// (docs/study.md, "Real materials"): every candidate keeps
    /// the error per step of the body's fastest mode under `accuracy` ([`Scene::auto_params`]);
    /// the cheapest per frame wins, by each scheme's measured cost per step.
    ///
    /// - Symplectic Euler: one force pass per step.
    /// - Velocity Verlet: 1.14 steps of symplectic Euler per step; second order only where nothing
    ///   damps (the study: on a damped body its error at a dt is symplectic Euler's, so it gets
    ///   the first-order rule there and never wins).
    /// - Implicit Euler: 3 + 1.5 per CG iteration, with 5 iterations; held to
    ///   the same error per step on the fastest mode (its amplitude loss, (ω·dt)²/2, against
    ///   the explicit schemes' phase error), it wins only where the explicit schemes' stability
    ///   bound, not the accuracy, sets their step.
    /// - Not candidates: seed Verlet and explicit Euler (their damping bound makes them slower
    ///   for the same error in every study), XPBD (its stiffness is not converged at a few
    ///   sweeps: the study's error at a frame per step is 0.12 of the body at 1 sweep, 0.026 at
    ///   16, against symplectic Euler's 2.6e-4 at its stability limit).
    ///
    /// The solver settings (`tolerance`, sleeping) stay the scene's. Fails only when no
    /// candidate has a step (then with symplectic Euler's reason).
    pub fn choose_integrator(&self, accuracy: f32) -> Result<IntegratorChoice, Error> {
        let damped = self.stability(Integrator::VelocityVerlet).gamma_estimate > 0.0;
        let plans = [
            (Integrator::SymplecticEuler, 1, 1.0),
            (Integrator::VelocityVerlet, if damped { 1 } else { 2 }, VELOCITY_VERLET_COST),
            (Integrator::ImplicitEuler, 1, implicit_euler_cost(AUTO_CG_ITERATIONS)),
        ];
        let mut candidates = Vec::new();
        let mut first_error = None;
        for (integrator, order, cost) in plans {
            match self.auto_params_of_order(integrator, accuracy, order) {
                Ok(p) => candidates.push(Candidate {
                    integrator,
                    dt: p.dt,
                    substeps: p.substeps,
                    iterations: if integrator == Integrator::ImplicitEuler { AUTO_CG_ITERATIONS } else { 1 },
                    cost_per_frame: p.substeps as f64 * cost,
                }),
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        let Some(best) = candidates.iter().min_by(|a, b| a.cost_per_frame.total_cmp(&b.cost_per_frame)).copied() else {
            return Err(first_error.expect("a candidate failed"));
        };
        let params = SimParams {
            dt: best.dt,
            substeps: best.substeps,
            integrator: best.integrator,
            iterations: best.iterations,
            auto_accuracy: Some(accuracy),
            ..self.sim
        };
        let others: Vec<String> = (candidates.iter())
            .filter(|c| c.integrator != best.integrator)
            .map(|c| format!("{} {:.0}", c.integrator, c.cost_per_frame))
            .collect();
        let damping = if damped { "; damped, so velocity Verlet is first order" } else { "" };
        let reason = format!(
            "{} steps of {:.3e} s a frame at {accuracy} rad per step: {:.0} force passes a frame, against {}{damping}",
            best.substeps,
            best.dt,
            best.cost_per_frame,
            others.join(", ")
        );
        Ok(IntegratorChoice { params, candidates, reason })
    }
}

/// Velocity Verlet's cost per step in symplectic Euler steps: its second velocity pass
/// (docs/performance.md, every integrator at 32³: 26.3 M against 29.9 M particle-steps/s).
const VELOCITY_VERLET_COST: f64 = 1.14;

/// Implicit Euler's CG iterations under `integrator = "auto"`: at the small steps the
/// accuracy rule gives it, the study's errors with 5, 10 and 40 iterations agree to 3 digits.
const AUTO_CG_ITERATIONS: u32 = 5;

/// Implicit Euler's cost per step in symplectic Euler steps with at most `iterations` CG
/// iterations: 3 + 1.5 per iteration, fitted to the shipped silicone ball (release, CPU
/// engine: 6.1 ms a step at 10 iterations, 11.2 ms at 20, against 0.35 ms for a symplectic
/// Euler step; docs/performance.md).
fn implicit_euler_cost(iterations: u32) -> f64 {
    3.0 + 1.5 * iterations as f64
}

/// What [`Scene::choose_integrator`] chose, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct IntegratorChoice {
    /// The scene's time stepping with the chosen integrator, dt, substeps and iterations.
    pub params: SimParams,
    /// Every candidate that has a step, in the order weighed.
    pub candidates: Vec<Candidate>,
    /// One line: the choice's steps and cost against the others'.
    pub reason: String,
}

/// One integrator [`Scene::choose_integrator`] weighed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// The scheme.
    pub integrator: Integrator,
    /// The step its accuracy rule gives.
    pub dt: f32,
    /// Steps per 1/60 s frame.
    pub substeps: u32,
    /// Solver iterations per step.
    pub iterations: u32,
    /// Work per frame in symplectic Euler steps.
    pub cost_per_frame: f64,
}
