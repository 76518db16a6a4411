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
        if !(accuracy.is_finite() && accuracy > 0.0) {
            return Err(Error::field("accuracy", format!("must be a positive phase error in radians, got {accuracy}")));
        }
        let stability = self.stability(integrator);
        if stability.critical_seconds <= 0.0 {
            let reason = stability.no_step_reason(integrator).unwrap_or_default();
            return Err(Error::field("sim.integrator", format!("has no stable time step for this scene: {reason}")));
        }
        let order = integrator.order() as f64;
        let constant = if integrator.order() >= 2 { 24.0 } else { 2.0 };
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
    /// [`Scene::auto_params`] when `auto_accuracy` asks for it (unchanged otherwise).
    pub fn resolved_params(&self) -> Result<SimParams, Error> {
        let sim = self.sim;
        match sim.auto_accuracy {
            None => Ok(sim),
            Some(accuracy) => {
                let auto = self.auto_params(sim.integrator, accuracy)?;
                Ok(SimParams { dt: auto.dt, substeps: auto.substeps, ..sim })
            }
        }
    }
}
