//! Validation against linear elasticity: four bodies whose answer is known in closed form, each
//! built at a given number of particles across its thinnest dimension, run (to equilibrium, or
//! for a few periods of its wave) and measured against the theory. `tests/elasticity.rs` runs
//! them small on both engines; `springcut study --sweep elasticity` runs them at several spacings
//! and charts the error against the spacing.
//!
//! The cases (docs/validation.md has the derivations and the results):
//! - **hanging bar**: pinned top face, gravity along the long axis; the centroid drops ρgL²/(3E);
//! - **cantilever**: one end face clamped, gravity across; tip and centroid deflection against
//!   Euler–Bernoulli with Timoshenko's shear term (κ = 5/6);
//! - **stretch**: a free block pulled by equal and opposite tractions on its end faces; lateral
//!   against axial strain in the middle third gives ν, stress over axial strain gives E;
//! - **wave**: a free thin bar started in its fundamental free–free mode; 2L/T against √(E/ρ).
//!
//! Static cases settle under the scene's air drag, tuned to critical damping of the slowest
//! mode the load excites (drag changes no equilibrium), plus a small Kelvin–Voigt viscosity
//! for the fastest modes, until the measured values stop changing ([`SETTLED`]).

use std::f64::consts::PI;
use std::time::Instant;

use glam::{DVec3, IVec3, Vec3};
use serde::{Deserialize, Serialize};

use springcut::Error;
use springcut::Material;
use springcut::Stability;
use springcut::lattice::Lattice;
use springcut::{Backend, Simulation};
use springcut::{BodyDesc, Face, Pin};
use springcut::{Integrator, SimParams};
use springcut::{Room, Scene};

/// Young's modulus of every case, Pa (a soft rubber).
pub const YOUNGS_MODULUS: f32 = 1.0e5;
/// Density of every case, kg/m³.
pub const DENSITY: f32 = 1000.0;
/// The thinnest dimension of every case (its cross-section is square), m.
pub const WIDTH: f32 = 0.1;
/// The strain (or, for the cantilever, tip deflection over length) the loads aim at: small
/// enough for linear theory (geometric terms are of its square), large enough for f32 positions
/// (whose last bit is ~6e-8 of the body's length).
pub const STRAIN: f64 = 1.0e-3;
/// Kelvin–Voigt time τ = η/E of the static cases, as a fraction of W/c (W the width, c = √(E/ρ)):
/// it damps the lattice's fastest modes a little (ζ ≈ 0.15 at 10 particles across) without
/// lowering the stable step much.
const VISCOUS_TIME: f64 = 0.01;
/// Settling criterion: every measured value changed by at most this fraction of itself over the
/// last period of the slowest mode. (Kinetic energy is no criterion in f32: its floor, from the
/// last bit of the positions, sits near 1e-7 of the elastic energy.)
pub const SETTLED: f64 = 1.0e-5;
/// Most slowest-mode periods a static case may take to settle before it is reported unsettled.
const MAX_PERIODS: f64 = 30.0;
/// Timoshenko's shear coefficient of a rectangular section.
pub const SHEAR_COEFFICIENT: f64 = 5.0 / 6.0;

/// One of the validation bodies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Case {
    /// A bar hanging from its pinned top face.
    HangingBar,
    /// A bar clamped at one end face, bending under its weight.
    Cantilever,
    /// A free block pulled at both end faces.
    Stretch,
    /// A free thin bar ringing in its fundamental longitudinal mode.
    Wave,
}

impl Case {
    /// Every case, in the order of the docs' table.
    pub const ALL: [Case; 4] = [Case::HangingBar, Case::Cantilever, Case::Stretch, Case::Wave];
    /// Their names, in the order of [`Case::ALL`].
    pub const NAMES: &'static [&'static str] = &["hanging-bar", "cantilever", "stretch", "wave"];

    /// The kebab-case name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// Length along the long axis, m: 10 widths (the pinned or clamped face's lateral restraint
    /// then reaches a small part of the bar; the bar is thin for the wave), 3 for the block, so
    /// that its middle third lies a width from each loaded face.
    pub fn length(self) -> f32 {
        match self {
            Case::Stretch => 3.0 * WIDTH,
            _ => 10.0 * WIDTH,
        }
    }

    fn is_static(self) -> bool {
        self != Case::Wave
    }
}

impl std::fmt::Display for Case {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Case {
    type Err = springcut::ParseNameError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|c| c.name() == name)
            .ok_or_else(|| springcut::ParseNameError::new("elasticity case", name, Self::NAMES))
    }
}

/// One measured quantity of one run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ElasticityPoint {
    /// The case's name ([`Case::NAMES`]).
    pub case: String,
    /// What was measured: `centroid drop`, `tip deflection`, `centroid deflection`,
    /// `poisson ratio`, `youngs modulus`, `wave speed`.
    pub quantity: String,
    /// The material's Poisson's ratio.
    pub poisson_ratio: f64,
    /// Particles across the thinnest dimension.
    pub across: u32,
    /// Lattice spacing p, m.
    pub spacing: f64,
    /// Particles of the body.
    pub particles: usize,
    /// The measured value (SI units: m, Pa, m/s; ν is a number).
    pub measured: f64,
    /// The closed-form value.
    pub analytic: f64,
    /// (measured − analytic) / analytic.
    pub error: f64,
    /// Steps taken.
    pub steps: u64,
    /// Static cases: whether the settling criterion held before the step limit ([`SETTLED`]);
    /// the wave: whether the period was measured.
    pub settled: bool,
    /// Engine (`cpu`, `gpu`).
    pub backend: String,
    /// Wall-clock seconds of the run.
    pub seconds: f64,
}

/// The closed forms, in f64, for the cases' geometry and material.
pub mod theory {
    use super::SHEAR_COEFFICIENT;

    /// Mean downward displacement of a bar of length `l` hanging from its top under gravity
    /// `g`: u(s) = ρg(Ls − s²/2)/E at depth s, averaged over the length.
    pub fn hanging_bar_drop(density: f64, g: f64, l: f64, e: f64) -> f64 {
        density * g * l * l / (3.0 * e)
    }

    /// Tip and mean deflection of a cantilever of length `l`, square section of side `w`,
    /// under its own weight: Euler–Bernoulli (qL⁴/(8EI), qL⁴/(20EI)) plus Timoshenko's shear
    /// term (qL²/(2κGA), qL²/(3κGA)), q = ρgA, I = w⁴/12, G = E/(2(1 + ν)).
    pub fn cantilever_deflection(density: f64, g: f64, l: f64, w: f64, e: f64, nu: f64) -> (f64, f64) {
        let (a, i) = (w * w, w.powi(4) / 12.0);
        let q = density * g * a;
        let shear = SHEAR_COEFFICIENT * e / (2.0 * (1.0 + nu)) * a;
        let tip = q * l.powi(4) / (8.0 * e * i) + q * l * l / (2.0 * shear);
        let mean = q * l.powi(4) / (20.0 * e * i) + q * l * l / (3.0 * shear);
        (tip, mean)
    }

    /// Longitudinal wave speed of a thin bar, √(E/ρ).
    pub fn bar_wave_speed(e: f64, density: f64) -> f64 {
        (e / density).sqrt()
    }
}

/// The spacing that puts `across` particles across [`WIDTH`]; an error for fewer than 3 or
/// more than 64.
pub fn spacing(across: u32) -> Result<f32, Error> {
    if !(3..=64).contains(&across) {
        return Err(Error::field(
            "across",
            format!("must be 3 ..= 64 particles across the thinnest dimension, got {across}"),
        ));
    }
    Ok(WIDTH / (across - 1) as f32)
}

/// Bar wave speed √(E/ρ) of the cases' material, m/s.
fn wave_speed() -> f64 {
    theory::bar_wave_speed(YOUNGS_MODULUS as f64, DENSITY as f64)
}

/// Gravity of the loaded static cases, m/s²: the hanging bar strains [`STRAIN`] at its top,
/// the cantilever's tip deflects [`STRAIN`] × its length.
fn gravity(case: Case, nu: f64) -> f64 {
    let (e, rho, l, w) = (YOUNGS_MODULUS as f64, DENSITY as f64, case.length() as f64, WIDTH as f64);
    match case {
        Case::HangingBar => STRAIN * e / (rho * l),
        Case::Cantilever => STRAIN * l / theory::cantilever_deflection(rho, 1.0, l, w, e, nu).0,
        Case::Stretch | Case::Wave => 0.0,
    }
}

/// Angular frequency of the slowest mode the case's load excites, rad/s: the fixed–free axial
/// mode (π/2)·c/L, the first bending mode 1.875²·√(EI/(ρA))/L², the free–free axial mode π·c/L.
fn slowest_mode(case: Case) -> f64 {
    let (c, l, w) = (wave_speed(), case.length() as f64, WIDTH as f64);
    match case {
        Case::HangingBar => 0.5 * PI * c / l,
        Case::Cantilever => 1.875104f64.powi(2) * c * w / 12f64.sqrt() / (l * l),
        Case::Stretch | Case::Wave => PI * c / l,
    }
}

/// The case's scene at `across` particles across its width and Poisson's ratio `nu`: the body
/// centred on the origin (where f32 positions are finest) in a room far from it, contacts and
/// sleeping off, symplectic Euler at 70 % of its critical step.
pub fn scene(case: Case, nu: f32, across: u32) -> Result<Scene, Error> {
    let p = spacing(across)?;
    let (l, w) = (case.length(), WIDTH);
    let size = if case == Case::HangingBar { [w, l, w] } else { [l, w, w] };
    let c = wave_speed();
    let tau = if case.is_static() { VISCOUS_TIME * w as f64 / c } else { 0.0 };
    let material = Material::elastic(YOUNGS_MODULUS, nu, DENSITY).with_viscosity((tau * YOUNGS_MODULUS as f64) as f32);
    if let Material::Elastic(e) = material {
        e.validate("material")?;
    }
    let mut body = BodyDesc::cuboid(size, p)?
        .with_material(material)
        .with_origin(-Vec3::from_array(size) / 2.0)
        .with_name(case.name());
    match case {
        Case::HangingBar => body = body.with_pin(Pin::Face(Face::MaxY)),
        Case::Cantilever => body = body.with_pin(Pin::Face(Face::MinX)),
        Case::Stretch | Case::Wave => {}
    }
    let mut scene = Scene::new(body);
    scene.room = Room { min: Vec3::splat(-10.0), max: Vec3::splat(10.0), ..Room::default() };
    scene.collision.enabled = false;
    let g = gravity(case, nu as f64) as f32;
    scene.forces.gravity = Vec3::new(0.0, -g, 0.0);
    scene.forces.drag = if case.is_static() { (2.0 * slowest_mode(case)) as f32 } else { 0.0 };
    let dt = 0.7 * Stability::with_drag(scene.body(), Integrator::SymplecticEuler, scene.forces.drag).critical_seconds;
    scene.sim = SimParams {
        dt: dt as f32,
        substeps: 1,
        integrator: Integrator::SymplecticEuler,
        sleep_speed: 0.0,
        ..SimParams::default()
    };
    Ok(scene)
}

/// Runs `case` at Poisson's ratio `nu` with `across` particles across on `backend`.
pub fn run(case: Case, nu: f32, across: u32, backend: Backend) -> Result<Vec<ElasticityPoint>, Error> {
    run_with(case, nu, across, &|scene| Simulation::new(scene, backend))
}

/// Runs `case` on the simulation `open` builds from its scene (a test's own GPU device).
pub fn run_with(
    case: Case,
    nu: f32,
    across: u32,
    open: &dyn Fn(&Scene) -> Result<Simulation, Error>,
) -> Result<Vec<ElasticityPoint>, Error> {
    let scene = scene(case, nu, across)?;
    let mut sim = open(&scene)?;
    let lattice = scene.body().lattice()?;
    let rest: Vec<DVec3> = (0..lattice.len()).map(|i| scene.body().rest_position(&lattice, i).as_dvec3()).collect();
    let start = Instant::now();
    let (e, rho, l, g) = (YOUNGS_MODULUS as f64, DENSITY as f64, case.length() as f64, gravity(case, nu as f64));
    let p = scene.body().spacing as f64;
    let (steps, settled, values) = match case {
        Case::HangingBar => {
            let drop = |u: &[DVec3]| vec![-weighted_mean(&lattice, |c| lattice.mass_weight(c) as f64, |i| u[i].y)];
            let (steps, settled, m) = settle(&mut sim, case, &rest, &drop)?;
            (steps, settled, vec![("centroid drop", m[0], theory::hanging_bar_drop(rho, g, l, e))])
        }
        Case::Cantilever => {
            let end = lattice.dims[0] as i32 - 1;
            let deflections = |u: &[DVec3]| {
                vec![
                    -weighted_mean(&lattice, |c| face_weight(&lattice, c, 0, end), |i| u[i].y),
                    -weighted_mean(&lattice, |c| lattice.mass_weight(c) as f64, |i| u[i].y),
                ]
            };
            let (steps, settled, m) = settle(&mut sim, case, &rest, &deflections)?;
            let (tip, mean) = theory::cantilever_deflection(rho, g, l, WIDTH as f64, e, nu as f64);
            (steps, settled, vec![("tip deflection", m[0], tip), ("centroid deflection", m[1], mean)])
        }
        Case::Stretch => {
            let stress = STRAIN * e;
            pull_end_faces(&mut sim, &lattice, stress, p)?;
            let strains = |u: &[DVec3]| {
                let (axial, lateral) = middle_strains(&lattice, p, u);
                vec![axial, lateral]
            };
            let (steps, settled, m) = settle(&mut sim, case, &rest, &strains)?;
            let values = vec![("poisson ratio", -m[1] / m[0], nu as f64), ("youngs modulus", stress / m[0], e)];
            (steps, settled, values)
        }
        Case::Wave => {
            let (steps, period) = ring(&mut sim, &lattice, &rest, scene.sim.dt as f64)?;
            let speed = period.map_or(f64::NAN, |t| 2.0 * l / t);
            (steps, period.is_some(), vec![("wave speed", speed, wave_speed())])
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    let backend = format!("{:?}", sim.engine_choice().engine).to_lowercase();
    Ok(values
        .into_iter()
        .map(|(quantity, measured, analytic)| ElasticityPoint {
            case: case.name().into(),
            quantity: quantity.into(),
            // The decimal the caller wrote (0.45, not the f32's 0.44999998807907104).
            poisson_ratio: (nu as f64 * 1e6).round() / 1e6,
            across,
            spacing: scene.body().spacing as f64,
            particles: lattice.len(),
            measured,
            analytic,
            error: (measured - analytic) / analytic,
            steps,
            settled,
            backend: backend.clone(),
            seconds,
        })
        .collect())
}

/// Steps until every measured value (`measure` of the displacements) has changed by at most
/// [`SETTLED`] of itself over the last slowest-mode period (checked every eighth of one), or
/// until [`MAX_PERIODS`] periods pass: (steps, whether it settled, the last values). Under
/// critical damping the slowest mode loses a factor e^(−2π) ≈ 1/535 of its amplitude per
/// period, so the change over one period is about the distance still to go.
fn settle(
    sim: &mut Simulation,
    case: Case,
    rest: &[DVec3],
    measure: &dyn Fn(&[DVec3]) -> Vec<f64>,
) -> Result<(u64, bool, Vec<f64>), Error> {
    let dt = sim.sim_params().dt as f64;
    let period = 2.0 * PI / slowest_mode(case);
    let chunk = ((period / 8.0 / dt).round() as u64).max(1);
    let limit = (MAX_PERIODS * period / dt) as u64;
    let (mut steps, mut history) = (0u64, Vec::new());
    while steps < limit {
        sim.step(chunk)?;
        steps += chunk;
        let now = measure(&displacements(sim, rest)?);
        let settled = history.len() >= 8 && {
            let before: &Vec<f64> = &history[history.len() - 8];
            now.iter().zip(before).all(|(a, b)| (a - b).abs() <= SETTLED * a.abs())
        };
        if settled {
            return Ok((steps, true, now));
        }
        history.push(now);
    }
    Ok((steps, false, history.pop().unwrap_or_default()))
}

/// Each particle's displacement from its rest position, in f64.
fn displacements(sim: &Simulation, rest: &[DVec3]) -> Result<Vec<DVec3>, Error> {
    Ok(sim.positions()?.iter().zip(rest).map(|(x, r)| x.as_dvec3() - *r).collect())
}

/// Σ w(c)·f(i) / Σ w(c) over the lattice (particles of weight 0 left out).
fn weighted_mean(lattice: &Lattice, weight: impl Fn(IVec3) -> f64, f: impl Fn(usize) -> f64) -> f64 {
    let (mut sum, mut total) = (0.0, 0.0);
    for i in 0..lattice.len() {
        let w = weight(lattice.coord(i));
        if w > 0.0 {
            sum += w * f(i);
            total += w;
        }
    }
    sum / total
}

/// The share of a face's area particle `c` stands for when it lies in layer `layer` across
/// `axis` (1 inside the face, 1/2 on its edges, 1/4 at its corners), else 0: the trapezoidal
/// rule over the face.
fn face_weight(lattice: &Lattice, c: IVec3, axis: usize, layer: i32) -> f64 {
    if c[axis] != layer {
        return 0.0;
    }
    (0..3).filter(|&a| a != axis).map(|a| lattice.axis_share(c[a], a) as f64).product()
}

/// Equal and opposite tractions ±`stress` along x on the two end faces, each particle's force
/// weighed by the face area it stands for (p², p²/2 on an edge, p²/4 at a corner).
fn pull_end_faces(sim: &mut Simulation, lattice: &Lattice, stress: f64, p: f64) -> Result<(), Error> {
    let end = lattice.dims[0] as i32 - 1;
    for i in 0..lattice.len() {
        let c = lattice.coord(i);
        for (layer, sign) in [(0, -1.0), (end, 1.0)] {
            let w = face_weight(lattice, c, 0, layer);
            if w > 0.0 {
                let f = (sign * stress * p * p * w) as f32;
                sim.set_external_force(i as u32, Vec3::new(f, 0.0, 0.0))?;
            }
        }
    }
    Ok(())
}

/// Axial and lateral strain of the block's middle third: the change of distance between the
/// mean positions of its two bounding cross-sections, and the mean over y and z of the change
/// of width between the opposite side faces over the same stretch of x.
fn middle_strains(lattice: &Lattice, p: f64, u: &[DVec3]) -> (f64, f64) {
    let n = lattice.dims[0] as i32 - 1;
    let (a, b) = (n / 3, n - n / 3);
    let section = |layer: i32| weighted_mean(lattice, |c| face_weight(lattice, c, 0, layer), |i| u[i].x);
    let axial = (section(b) - section(a)) / ((b - a) as f64 * p);
    let mut lateral = 0.0;
    for axis in [1usize, 2] {
        let top = lattice.dims[axis] as i32 - 1;
        let side = |layer: i32| {
            weighted_mean(
                lattice,
                |c| if (a..=b).contains(&c.x) { face_weight(lattice, c, axis, layer) } else { 0.0 },
                |i| u[i][axis],
            )
        };
        lateral += 0.5 * (side(top) - side(0)) / WIDTH as f64;
    }
    (axial, lateral)
}

/// Starts the bar in its fundamental free–free mode (velocity V·cos(πx/L) along x, V = c ×
/// [`STRAIN`]) and follows the mode's amplitude (the displacement projected on cos(πx/L) with
/// the trapezoidal weights) through four zero crossings, 40 samples a period, each crossing
/// interpolated linearly: (steps, the period from the first to the last crossing).
fn ring(sim: &mut Simulation, lattice: &Lattice, rest: &[DVec3], dt: f64) -> Result<(u64, Option<f64>), Error> {
    let l = Case::Wave.length() as f64;
    let x0 = rest[0].x;
    let shape: Vec<f64> = rest.iter().map(|r| (PI * (r.x - x0) / l).cos()).collect();
    let v = wave_speed() * STRAIN;
    let velocities: Vec<Vec3> = shape.iter().map(|s| Vec3::new((v * s) as f32, 0.0, 0.0)).collect();
    sim.set_velocities(&velocities)?;
    let amplitude = |sim: &Simulation| -> Result<f64, Error> {
        let u = displacements(sim, rest)?;
        Ok(weighted_mean(lattice, |c| lattice.mass_weight(c) as f64, |i| u[i].x * shape[i]))
    };
    let period = 2.0 * l / wave_speed();
    let chunk = ((period / 40.0 / dt).round() as u64).max(1);
    let limit = (4.0 * period / dt) as u64;
    let (mut steps, mut last, mut crossings) = (0u64, 0.0f64, Vec::new());
    while steps < limit && crossings.len() < 4 {
        sim.step(chunk)?;
        let a = amplitude(sim)?;
        if steps > 0 && (a > 0.0) != (last > 0.0) {
            let t0 = steps as f64 * dt;
            crossings.push(t0 + chunk as f64 * dt * last / (last - a));
        }
        steps += chunk;
        last = a;
    }
    let period = (crossings.len() >= 2)
        .then(|| 2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64);
    Ok((steps, period))
}

/// Least-squares slope of log|error| against log spacing: the observed order of convergence
/// (`None` with fewer than 3 spacings or a zero error).
pub fn observed_order(points: &[(f64, f64)]) -> Option<f64> {
    let logs: Vec<(f64, f64)> =
        points.iter().filter(|(p, e)| *p > 0.0 && e.abs() > 0.0).map(|(p, e)| (p.ln(), e.abs().ln())).collect();
    if logs.len() < 3 || logs.len() < points.len() {
        return None;
    }
    let n = logs.len() as f64;
    let (mx, my) = (logs.iter().map(|l| l.0).sum::<f64>() / n, logs.iter().map(|l| l.1).sum::<f64>() / n);
    let sxy: f64 = logs.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = logs.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
    Some(sxy / sxx)
}

/// The observed order of every (case, quantity, ν, engine) series of `points` with at least 3
/// spacings: (case, quantity, ν, engine, order), in the order the series first appear.
pub fn orders(points: &[ElasticityPoint]) -> Vec<(String, String, f64, String, Option<f64>)> {
    let mut out: Vec<(String, String, f64, String, Option<f64>)> = Vec::new();
    for p in points {
        if out.iter().any(|o| o.0 == p.case && o.1 == p.quantity && o.2 == p.poisson_ratio && o.3 == p.backend) {
            continue;
        }
        let series: Vec<(f64, f64)> = points
            .iter()
            .filter(|q| q.case == p.case && q.quantity == p.quantity && q.poisson_ratio == p.poisson_ratio)
            .filter(|q| q.backend == p.backend)
            .map(|q| (q.spacing, q.error))
            .collect();
        out.push((p.case.clone(), p.quantity.clone(), p.poisson_ratio, p.backend.clone(), observed_order(&series)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_closed_forms_match_their_integrals() {
        // Hanging bar: the mean of u(s) = ρg(Ls − s²/2)/E by the midpoint rule.
        let (rho, g, l, e, w, nu): (f64, f64, f64, f64, f64, f64) = (1000.0, 0.1, 1.0, 1e5, 0.1, 0.3);
        let n = 100_000;
        let mean = (0..n)
            .map(|k| {
                let s = (k as f64 + 0.5) / n as f64 * l;
                rho * g * (l * s - s * s / 2.0) / e
            })
            .sum::<f64>()
            / n as f64;
        assert!((mean / theory::hanging_bar_drop(rho, g, l, e) - 1.0).abs() < 1e-9);
        // Cantilever: Euler–Bernoulli w(x) = qx²(6L² − 4Lx + x²)/(24EI) plus the shear
        // deflection q(Lx − x²/2)/(κGA), at the tip and averaged.
        let (a, i) = (w * w, w.powi(4) / 12.0);
        let q = rho * g * a;
        let kga = SHEAR_COEFFICIENT * e / (2.0 * (1.0 + nu)) * a;
        let deflection =
            |x: f64| q * x * x * (6.0 * l * l - 4.0 * l * x + x * x) / (24.0 * e * i) + q * (l * x - x * x / 2.0) / kga;
        let mean = (0..n).map(|k| deflection((k as f64 + 0.5) / n as f64 * l)).sum::<f64>() / n as f64;
        let (tip, average) = theory::cantilever_deflection(rho, g, l, w, e, nu);
        assert!((deflection(l) / tip - 1.0).abs() < 1e-12);
        assert!((mean / average - 1.0).abs() < 1e-9);
    }

    #[test]
    fn observed_order_of_a_power_law_is_its_exponent() {
        let points: Vec<(f64, f64)> = [0.1, 0.05, 0.025].iter().map(|&p: &f64| (p, -3.0 * p * p)).collect();
        assert!((observed_order(&points).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(observed_order(&points[..2]), None);
    }

    #[test]
    fn too_few_or_too_many_particles_across_is_an_error_naming_across() {
        for across in [0, 2, 65] {
            let err = scene(Case::Wave, 0.25, across).unwrap_err().to_string();
            assert!(err.contains("across") && err.contains("3 ..= 64"), "{err}");
        }
        let err = scene(Case::Wave, 0.1, 4).unwrap_err().to_string();
        assert!(err.contains("poisson_ratio"), "{err}");
    }
}
