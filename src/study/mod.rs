//! The integrator study: error against cost for every integrator (a dt sweep against the f64
//! reference), and the largest stable dt against stiffness (bisection) next to the prediction
//! of [`springcut::Stability`], how the error of a cut scene falls with the spacing, and how the
//! elastic bodies of [`elasticity`] approach linear elasticity as the spacing falls. Results are
//! written as they are measured (`study.json`, `study.csv`), so an interrupted study leaves
//! what it finished; charts come from [`charts`]. [`run_sweeps`] runs some of the sweeps only.
//!
//! The records are here with the plan of a study and the order of its sweeps; `files.rs` reads
//! and writes them, `accuracy.rs`, `stable_dt.rs` and `cut_resolution.rs` run the sweeps of
//! their names, [`elasticity`] its cases.

mod accuracy;
pub mod charts;
mod cut_resolution;
pub mod elasticity;
mod files;
mod stable_dt;

pub use cut_resolution::cut_resolution_point;

use std::path::Path;

use serde::{Deserialize, Deserializer, Serialize};

use springcut::Backend;
use springcut::Error;
use springcut::Scene;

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
    type Err = springcut::ParseNameError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| springcut::ParseNameError::new("sweep", name, Self::NAMES))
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
                cg_iterations: &[5, 10, 40],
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
    std::fs::create_dir_all(out).map_err(|source| Error::io(springcut::IoOperation::WriteStudy, out, source))?;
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
        accuracy::sweep(scene, options, &plan, &mut study, out)?;
    }
    if sweeps.contains(&Sweep::Stability) {
        stable_dt::sweep(scene, options, &plan, &mut study, out)?;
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
