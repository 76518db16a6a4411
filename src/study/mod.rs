//! The integrator study: error against cost for every integrator (a dt sweep against the f64
//! reference), and the largest stable dt against stiffness (bisection) next to the prediction
//! of [`crate::Stability`], how the error of a cut scene falls with the spacing, and how the
//! elastic bodies of [`elasticity`] approach linear elasticity as the spacing falls. Results are
//! written as they are measured (`study.json`, `study.csv`), so an interrupted study leaves
//! what it finished; charts come from [`charts`]. [`run_sweeps`] runs some of the sweeps only.

pub mod charts;
pub mod elasticity;

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Deserializer, Serialize};

use crate::error::Error;
use crate::params::{Integrator, SimParams};
use crate::reference::{Reference, Trajectory};
use crate::scene::Scene;
use crate::stability::Stability;
use crate::{Backend, Simulation};

/// What to sweep.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    /// Engines to time.
    pub backends: Vec<Backend>,
    /// A small sweep for CI: a short time span, few dt values and bisection steps.
    pub quick: bool,
    /// Progress bars on stderr.
    pub progress: bool,
}

/// One run of the accuracy sweep.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Point {
    /// Integrator name.
    pub integrator: String,
    /// Time step, s.
    pub dt: f64,
    /// Steps per 1/60 s of simulated time.
    pub substeps: u32,
    /// Solver iterations per step (1 for the explicit schemes).
    pub iterations: u32,
    /// Largest RMS particle distance from the reference over the samples, ÷ the body's size;
    /// `None` when the run diverged.
    pub error: Option<f64>,
    /// Largest |E − E_ref| over the samples ÷ the energy the reference exchanges.
    pub energy_drift: Option<f64>,
    /// Wall-clock seconds per simulated second on this machine.
    pub seconds: f64,
    /// Engine.
    pub backend: String,
    /// GPU adapter, when the GPU engine ran.
    pub adapter: Option<String>,
}

/// One bisection of the stability sweep.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StabilityPoint {
    /// Integrator name.
    pub integrator: String,
    /// Structural stiffness, N/m (shear and bend scaled with it as in the scene).
    pub stiffness: f64,
    /// Axial damping, N·s/m.
    pub damping: f64,
    /// Largest dt found stable (energy below 10× its start); 0 when none was; XPBD's search
    /// stops at 1 s.
    pub measured_dt: f64,
    /// `Stability::critical_seconds` (infinite for XPBD and implicit Euler, written `"inf"`
    /// as the CSV writes it; JSON has no infinity).
    #[serde(serialize_with = "write_infinite", deserialize_with = "read_infinite")]
    pub predicted_dt: f64,
}

/// One spacing of the cut-resolution sweep: cut-demo's 1 m block split along the diagonal
/// plane of its top face, whose exact halves are two triangular prisms of half the mass each,
/// with centroids at (2/3, 1/2, 1/3) and (1/3, 1/2, 2/3) of the block.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CutResolutionPoint {
    /// Lattice spacing p in metres.
    pub spacing: f64,
    /// Particles of the block.
    pub particles: usize,
    /// Pieces the cut left (2 when it worked).
    pub pieces: usize,
    /// Largest |mass fraction − 1/2| of the two pieces.
    pub mass_error: f64,
    /// Largest distance of a piece's centroid from its prism's, over the block's size.
    pub centroid_error: f64,
    /// Largest |volume enclosed by a piece's surface / half the uncut surface's − 1| at rest:
    /// the embedded surface's cut faces lie on the blade's plane, so this does not follow the
    /// lattice (absent in studies written before it: 0 read).
    #[serde(default)]
    pub surface_volume_error: f64,
    /// Wall-clock seconds of the whole cut (every blade step and the labelling).
    pub seconds: f64,
}

/// Everything the study measured.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Study {
    /// The scene's name or path.
    pub scene: String,
    /// Simulated seconds of each accuracy run.
    pub span: f64,
    /// The converged reference's dt.
    pub reference_dt: f64,
    /// Accuracy sweep.
    pub points: Vec<Point>,
    /// Stability sweep.
    pub stability: Vec<StabilityPoint>,
    /// Cut error against spacing (absent from studies written before it existed).
    #[serde(default)]
    pub cut_resolution: Vec<CutResolutionPoint>,
    /// Elasticity cases against their closed forms at several spacings (absent from studies
    /// written before it existed).
    #[serde(default)]
    pub elasticity: Vec<elasticity::ElasticityPoint>,
    /// The runs left out and why: a point whose dt would take more than the study's step
    /// budget ([`MAX_RUN_STEPS`], `QUICK_RUN_STEPS`), or a scheme with no stable step.
    #[serde(default)]
    pub skipped: Vec<String>,
}

/// Most steps one run of the full study may take; a point that needs more (a stiffness whose
/// critical dt is 1e-16 s makes 1e16 steps of one second) is skipped and listed instead.
pub const MAX_RUN_STEPS: u64 = 2_000_000;
/// The same budget for `--quick`.
const QUICK_RUN_STEPS: u64 = 200_000;

/// JSON has no infinity (serde_json would write null): an infinite value is written as the
/// string `"inf"`, the CSV's word for it.
fn write_infinite<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_infinite() { s.serialize_str(if *v > 0.0 { "inf" } else { "-inf" }) } else { s.serialize_f64(*v) }
}

/// Reads what [`write_infinite`] wrote, and the null that studies before it wrote.
fn read_infinite<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Value {
        Number(f64),
        Word(String),
    }
    match Option::<Value>::deserialize(d)? {
        None => Ok(f64::INFINITY),
        Some(Value::Number(v)) => Ok(v),
        Some(Value::Word(w)) => w.parse::<f64>().map_err(|_| serde::de::Error::custom(format!("not a number: {w}"))),
    }
}

impl Study {
    /// Reads a `study.json` written by [`Study::write`].
    pub fn read(dir: &Path) -> Result<Self, Error> {
        let path = dir.join("study.json");
        let text = std::fs::read_to_string(&path)
            .map_err(|source| Error::io(crate::error::IoOperation::ReadStudy, &path, source))?;
        serde_json::from_str(&text).map_err(|e| Error::field("study.json", format!("{}: {e}", path.display())))
    }

    /// Writes `study.json` and `study.csv` (both sweeps, one table each, separated by a blank
    /// line) into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), Error> {
        let io = |path: PathBuf| move |source| Error::io(crate::error::IoOperation::WriteStudy, &path, source);
        let json = serde_json::to_string_pretty(self).expect("plain data serialises");
        std::fs::write(dir.join("study.json"), json).map_err(io(dir.join("study.json")))?;
        let mut csv = String::from("integrator,dt,substeps,iterations,error,energy_drift,seconds,backend,adapter\n");
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:e}"));
        for p in &self.points {
            csv += &format!(
                "{},{:e},{},{},{},{},{:e},{},{}\n",
                p.integrator,
                p.dt,
                p.substeps,
                p.iterations,
                opt(p.error),
                opt(p.energy_drift),
                p.seconds,
                p.backend,
                p.adapter.clone().unwrap_or_default().replace(',', ";")
            );
        }
        csv += "\nintegrator,stiffness,damping,measured_dt,predicted_dt\n";
        for s in &self.stability {
            csv += &format!(
                "{},{:e},{:e},{:e},{:e}\n",
                s.integrator, s.stiffness, s.damping, s.measured_dt, s.predicted_dt
            );
        }
        if !self.skipped.is_empty() {
            csv += "\nskipped\n";
            for why in &self.skipped {
                csv += &format!("\"{}\"\n", why.replace('"', "'"));
            }
        }
        csv += "\nspacing,particles,pieces,mass_error,centroid_error,surface_volume_error,seconds\n";
        for c in &self.cut_resolution {
            csv += &format!(
                "{:e},{},{},{:e},{:e},{:e},{:e}\n",
                c.spacing, c.particles, c.pieces, c.mass_error, c.centroid_error, c.surface_volume_error, c.seconds
            );
        }
        csv += "\ncase,quantity,poisson_ratio,across,spacing,particles,measured,analytic,error,steps,settled,backend,seconds\n";
        for e in &self.elasticity {
            csv += &format!(
                "{},{},{},{},{:e},{},{:e},{:e},{:e},{},{},{},{:e}\n",
                e.case,
                e.quantity,
                e.poisson_ratio,
                e.across,
                e.spacing,
                e.particles,
                e.measured,
                e.analytic,
                e.error,
                e.steps,
                e.settled,
                e.backend,
                e.seconds
            );
        }
        std::fs::write(dir.join("study.csv"), csv).map_err(io(dir.join("study.csv")))
    }
}

/// One of the study's sweeps, for [`run_sweeps`] (`springcut study --sweep NAME`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Sweep {
    /// Error against cost for every integrator (needs the f64 reference).
    Accuracy,
    /// The largest stable dt against stiffness and damping.
    Stability,
    /// The cut's error against spacing.
    CutResolution,
    /// The elasticity cases against their closed forms ([`elasticity`]).
    Elasticity,
}

impl Sweep {
    /// Every sweep, in the order the study runs them.
    pub const ALL: [Sweep; 4] = [Sweep::Accuracy, Sweep::Stability, Sweep::CutResolution, Sweep::Elasticity];
    /// Their names, in the order of [`Sweep::ALL`].
    pub const NAMES: &'static [&'static str] = &["accuracy", "stability", "cut-resolution", "elasticity"];

    /// The kebab-case name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

impl std::str::FromStr for Sweep {
    type Err = crate::error::ParseNameError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| crate::error::ParseNameError::new("sweep", name, Self::NAMES))
    }
}

impl std::fmt::Display for Sweep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Sizes of one study.
struct Plan {
    span: f64,
    samples: usize,
    rungs: usize,
    stiffness_factors: &'static [f64],
    damping_factors: &'static [f64],
    stability_span: f32,
    bisections: u32,
    xpbd_iterations: &'static [u32],
    cg_iterations: &'static [u32],
    cut_spacings: &'static [f32],
    /// Particles across the thinnest dimension for each elasticity case (in [`elasticity::Case::ALL`]'s order).
    elastic_across: [&'static [u32]; 4],
    max_steps: u64,
}

/// The Poisson's ratios of the elasticity sweep: the springs' own and the top of the range.
pub const ELASTIC_POISSON_RATIOS: [f32; 2] = [0.25, 0.45];

impl Plan {
    fn of(quick: bool) -> Self {
        if quick {
            Plan {
                span: 0.1,
                samples: 5,
                rungs: 3,
                stiffness_factors: &[0.25, 1.0, 4.0],
                damping_factors: &[],
                stability_span: 0.2,
                bisections: 5,
                xpbd_iterations: &[1, 4],
                cg_iterations: &[20],
                cut_spacings: &[0.25, 0.125],
                // The cantilever at 3 only: at ν = 0.45 and 5 across it settles in ~10 s.
                elastic_across: [&[3, 4], &[3], &[3, 4], &[3, 4]],
                max_steps: QUICK_RUN_STEPS,
            }
        } else {
            Plan {
                span: 1.0,
                samples: 10,
                rungs: 6,
                stiffness_factors: &[0.1, 0.3, 1.0, 3.0, 10.0],
                damping_factors: &[0.0, 0.25, 4.0],
                stability_span: 2.0,
                bisections: 10,
                xpbd_iterations: &[1, 4, 16],
                cg_iterations: &[5, 40],
                cut_spacings: &[0.25, 0.125, 0.0625, 0.03125, 0.015625],
                // p and p/2 pairs: 4 and 7, 7 and 13, 10 and 19 particles across. The static
                // bars stop where one run would take over ten minutes on 2 cores (the ν = 0.45
                // cantilever at 10 across takes about ten; the hanging bar at 19, about as long).
                elastic_across: [&[4, 7, 10, 13], &[4, 7, 10], &[4, 7, 10, 13, 19], &[4, 7, 10, 13, 19]],
                max_steps: MAX_RUN_STEPS,
            }
        }
    }
}

/// Runs every sweep on `scene`, writing results into `out` as they come and the charts at
/// the end.
pub fn run_study(scene: &Scene, name: &str, options: &StudyOptions, out: &Path) -> Result<Study, Error> {
    run_sweeps(scene, name, options, &Sweep::ALL, out)
}

/// Runs the `sweeps` named (the accuracy and stability sweeps on `scene`; the others build
/// their own bodies). Without the accuracy sweep, an earlier `study.json` in `out` keeps the
/// sweeps not run, so one sweep can be redone into a finished study's folder.
pub fn run_sweeps(
    scene: &Scene,
    name: &str,
    options: &StudyOptions,
    sweeps: &[Sweep],
    out: &Path,
) -> Result<Study, Error> {
    std::fs::create_dir_all(out).map_err(|source| Error::io(crate::error::IoOperation::WriteStudy, out, source))?;
    let plan = Plan::of(options.quick);
    let mut study = if sweeps.contains(&Sweep::Accuracy) {
        Study { scene: name.to_string(), span: plan.span, ..Default::default() }
    } else {
        Study::read(out).unwrap_or_else(|_| Study { scene: name.to_string(), ..Default::default() })
    };
    if sweeps.contains(&Sweep::Stability) {
        study.stability.clear();
        study.skipped.retain(|why| !why.starts_with("stability:"));
    }
    if sweeps.contains(&Sweep::CutResolution) {
        study.cut_resolution.clear();
    }
    if sweeps.contains(&Sweep::Elasticity) {
        study.elasticity.clear();
    }
    study.write(out)?;
    if sweeps.contains(&Sweep::Accuracy) {
        accuracy_sweep(scene, options, &plan, &mut study, out)?;
    }
    if sweeps.contains(&Sweep::Stability) {
        stability_sweep(scene, options, &plan, &mut study, out)?;
    }
    if sweeps.contains(&Sweep::CutResolution) {
        let bar = progress(options.progress, plan.cut_spacings.len() as u64, "cut resolution");
        for &spacing in plan.cut_spacings {
            study.cut_resolution.push(cut_resolution_point(spacing)?);
            study.write(out)?;
            bar.inc(1);
        }
        bar.finish();
    }
    if sweeps.contains(&Sweep::Elasticity) {
        elasticity_sweep(options, &plan, &mut study, out)?;
    }
    charts::write_all(&study, out)?;
    Ok(study)
}

/// Every elasticity case at each of the plan's sizes and both of [`ELASTIC_POISSON_RATIOS`],
/// on each of the options' engines.
fn elasticity_sweep(options: &StudyOptions, plan: &Plan, study: &mut Study, out: &Path) -> Result<(), Error> {
    let runs = plan.elastic_across.iter().map(|a| a.len()).sum::<usize>()
        * ELASTIC_POISSON_RATIOS.len()
        * options.backends.len();
    let bar = progress(options.progress, runs as u64, "elasticity");
    // Size by size, so that an interrupted sweep has every case at the coarser sizes.
    let sizes = plan.elastic_across.iter().map(|a| a.len()).max().unwrap_or(0);
    for size in 0..sizes {
        for (case, across) in elasticity::Case::ALL.into_iter().zip(plan.elastic_across) {
            let Some(&n) = across.get(size) else { continue };
            for nu in ELASTIC_POISSON_RATIOS {
                for &backend in &options.backends {
                    study.elasticity.extend(elasticity::run(case, nu, n, backend)?);
                    study.write(out)?;
                    bar.inc(1);
                }
            }
        }
    }
    bar.finish();
    Ok(())
}

/// The dt sweep of every integrator against the converged f64 reference.
fn accuracy_sweep(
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

/// The largest stable dt of every integrator against stiffness and damping, by bisection.
fn stability_sweep(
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

/// Cuts cut-demo's block (its blade, swept down through it) at `spacing` and compares the
/// pieces with the exact prisms. Geometry only: no gravity, no steps between blade steps.
pub fn cut_resolution_point(spacing: f32) -> Result<CutResolutionPoint, Error> {
    use glam::{DVec3, Vec3};
    let origin = Vec3::new(1.5, 0.0, 1.5);
    let body = crate::body::BodyDesc::cuboid([1.0; 3], spacing)?.with_origin(origin);
    let mut scene = Scene::new(body);
    scene.forces.gravity = Vec3::ZERO;
    let mut sim = Simulation::new(&scene, Backend::Cpu)?;
    let mut blade =
        crate::blade::Blade::new(Vec3::new(1.4, 1.2, 1.4), Vec3::new(2.6, 1.2, 2.6), Vec3::new(2.0, 2.0, 2.0), 0.2)?;
    blade.set_step(0.05)?;
    let whole: f64 = sim.piece_meshes()?.iter().map(|p| p.mesh.signed_volume()).sum();
    let start = Instant::now();
    let (report, _) = crate::experiment::sweep_blade(&mut sim, &mut blade, crate::blade::CutMode::Swept, None)?;
    let seconds = start.elapsed().as_secs_f64();
    // The plane through the block's centre halves its surface's volume exactly.
    let surface_volume_error =
        (sim.piece_meshes()?.iter()).map(|p| (p.mesh.signed_volume() / (whole / 2.0) - 1.0).abs()).fold(0.0, f64::max);
    let pieces = sim.pieces()?;
    let n = sim.particle_count() as f64;
    let o = origin.as_dvec3();
    let prisms = [o + DVec3::new(2.0 / 3.0, 0.5, 1.0 / 3.0), o + DVec3::new(1.0 / 3.0, 0.5, 2.0 / 3.0)];
    let (mut mass_error, mut centroid_error) = (0.0f64, 0.0f64);
    for piece in &pieces {
        mass_error = mass_error.max((piece.particles.len() as f64 / n - 0.5).abs());
        let c = piece.centroid.as_dvec3();
        let nearest = prisms.iter().map(|p| (c - *p).length()).fold(f64::INFINITY, f64::min);
        centroid_error = centroid_error.max(nearest);
    }
    Ok(CutResolutionPoint {
        spacing: spacing as f64,
        particles: sim.particle_count(),
        pieces: report.pieces.max(pieces.len()),
        mass_error,
        centroid_error,
        surface_volume_error,
        seconds,
    })
}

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
            crate::EngineKind::Gpu => sim.engine_choice().adapter.as_ref().map(|a| a.name.clone()),
            crate::EngineKind::Cpu => None,
        },
    })
}

/// The scene's body with `body`'s material, gravity off, every particle displaced by up to 2 %
/// of the spacing (a fixed pseudo-random pattern, so that every mode, the fastest included,
/// starts excited) and let go (the pins, if any, hold): stable at dt when the watchdog stays
/// quiet and kinetic plus elastic energy stays below 10× its start over the plan's span.
/// Without the jitter a smooth initial shape leaves the fastest modes at rounding level, and a
/// slowly unstable dt takes longer than any span to show.
fn stable_at(scene: &Scene, body: &crate::body::BodyDesc, integrator: Integrator, dt: f64, span: f32) -> bool {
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
    body: &crate::body::BodyDesc,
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

/// A progress bar, or a hidden one.
fn progress(shown: bool, len: u64, what: &str) -> indicatif::ProgressBar {
    if !shown {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{prefix:>9} {bar:40} {pos}/{len} {elapsed}") {
        bar.set_style(style);
    }
    bar.set_prefix(what.to_string());
    bar
}
