//! The long soak: shipped scenes stepped for many thousands of steps with every step computed
//! (sleeping off), checking at every sample that the state stays finite, inside the room and
//! without energy from nowhere.
//!
//! Energy: no user force acts in a soak, so the total (kinetic, gravitational, elastic; see
//! [`springcut::Energy`]) may only fall from its value at the start; a sample may exceed the start
//! by at most [`ENERGY_TOLERANCE`] of the start's magnitude, the f32 state's rounding and the
//! integrators' bounded energy error at these steps. A cut removes springs, so a cut scene's
//! start is taken after the cut.

use std::time::Instant;

use serde::Serialize;

use super::report::engine_name;
use springcut::CutMode;
use springcut::Error;
use springcut::Scene;
use springcut::{Backend, Simulation};

/// How far a sample's total energy may exceed the start's, as a fraction of the start's
/// magnitude.
pub const ENERGY_TOLERANCE: f64 = 1e-3;

/// One soak: a scene, its steps, whether its blade cuts it first.
#[derive(Debug, Clone, PartialEq)]
pub struct SoakRun {
    /// The name the report gives it (the scene file's stem).
    pub name: String,
    /// The scene (its sleeping is turned off for the soak).
    pub scene: Scene,
    /// Steps to run.
    pub steps: u64,
    /// Sweep the scene's first blade through the body (swept mode) before stepping.
    pub cut: bool,
}

/// The soaks of issue 17: cube-drop 2·10⁵ steps, two-bodies 5·10⁴, cut-demo cut and then
/// 5·10⁴ steps with contacts; `scale` multiplies every step count (at least 1 step). `load`
/// reads a shipped scene by file name.
pub fn standard_runs(scale: f64, load: impl Fn(&str) -> Result<Scene, Error>) -> Result<Vec<SoakRun>, Error> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::field("scale", format!("must be a positive finite factor, got {scale}")));
    }
    let plan = [("cube-drop", 200_000u64, false), ("two-bodies", 50_000, false), ("cut-demo", 50_000, true)];
    plan.into_iter()
        .map(|(name, steps, cut)| {
            let steps = ((steps as f64 * scale).round() as u64).max(1);
            Ok(SoakRun { name: name.to_string(), scene: load(&format!("{name}.toml"))?, steps, cut })
        })
        .collect()
}

/// `{"case": "soak", …}`: what one soak found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SoakCase {
    /// [`SoakRun::name`].
    pub scene: String,
    /// [`engine_name`].
    pub backend: &'static str,
    /// Particles in the scene.
    pub particles: usize,
    /// Steps run (fewer than asked where the run diverged).
    pub steps: u64,
    /// Simulated seconds.
    pub simulated_s: f64,
    /// Wall-clock seconds of the whole soak, samples included.
    pub seconds: f64,
    /// Samples taken (every [`SoakCase::sample_every`] steps and at the end).
    pub samples: u64,
    /// Steps between samples.
    pub sample_every: u64,
    /// Total energy at the start (after the cut), joules.
    pub energy_start_j: f64,
    /// Highest total energy of any sample, joules.
    pub energy_max_j: f64,
    /// Total energy at the end, joules.
    pub energy_end_j: f64,
    /// Work done by user forces (none act in a soak), joules.
    pub user_work_j: f64,
    /// Highest sample over the start plus the user work, joules (≤ 0: no growth).
    pub energy_excess_j: f64,
    /// The excess allowed: [`ENERGY_TOLERANCE`] × |start|, joules.
    pub energy_tolerance_j: f64,
    /// The deepest contact overlap of any sampled step, metres.
    pub max_penetration_m: f64,
    /// Links the cut broke (0 without one).
    pub links_cut: u32,
    /// Every sampled position and velocity finite, and no divergence.
    pub finite: bool,
    /// Every sampled active particle inside the room.
    pub inside_room: bool,
    /// No sample's energy above the start plus the user work and the tolerance.
    pub energy_bounded: bool,
    /// All three.
    pub passed: bool,
    /// The first failure, in words (`None` when passed).
    pub failure: Option<String>,
}

/// Runs `run` on `backend`, sampling every `sample_every` steps.
pub fn soak_case(run: &SoakRun, backend: Backend, sample_every: u64) -> Result<SoakCase, Error> {
    if sample_every == 0 {
        return Err(Error::field("sample_every", "must be at least 1 step"));
    }
    let start = Instant::now();
    let mut scene = run.scene.clone();
    scene.sim.sleep_speed = 0.0; // every step computed: a sleeping scene's steps prove nothing
    let mut sim = Simulation::new(&scene, backend)?;
    let mut links_cut = 0;
    if run.cut {
        let Some(&blade) = scene.blades.first() else {
            return Err(Error::field(format!("{}.blade", run.name), "the cut soak needs a scene with a blade"));
        };
        let mut blade = blade;
        links_cut = springcut::experiment::sweep_blade(&mut sim, &mut blade, CutMode::Swept, None)?.0.links_cut;
    }
    let energy_start = sim.energy()?.total();
    let tolerance = ENERGY_TOLERANCE * energy_start.abs();
    let mut case = SoakCase {
        scene: run.name.clone(),
        backend: engine_name(&sim),
        particles: sim.particle_count(),
        steps: 0,
        simulated_s: 0.0,
        seconds: 0.0,
        samples: 0,
        sample_every,
        energy_start_j: energy_start,
        energy_max_j: energy_start,
        energy_end_j: energy_start,
        user_work_j: 0.0,
        energy_excess_j: 0.0,
        energy_tolerance_j: tolerance,
        max_penetration_m: 0.0,
        links_cut,
        finite: true,
        inside_room: true,
        energy_bounded: true,
        passed: true,
        failure: None,
    };
    let room = scene.room;
    while case.steps < run.steps && case.failure.is_none() {
        let batch = sample_every.min(run.steps - case.steps);
        if let Err(e) = sim.step(batch) {
            let Error::Diverged { .. } = e else { return Err(e) };
            case.finite = false;
            case.failure = Some(e.to_string());
            break;
        }
        case.steps += batch;
        case.samples += 1;
        let (x, v) = (sim.positions()?, sim.velocities()?);
        let active: Vec<usize> = (0..x.len()).filter(|&i| sim.is_active(i as u32).unwrap_or(false)).collect();
        if let Some(&i) = active.iter().find(|&&i| !(x[i].is_finite() && v[i].is_finite())) {
            case.finite = false;
            case.failure = Some(format!("particle {i} non-finite at step {}: x = {}, v = {}", case.steps, x[i], v[i]));
        } else if let Some(&i) = active.iter().find(|&&i| x[i].cmplt(room.min).any() || x[i].cmpgt(room.max).any()) {
            case.inside_room = false;
            case.failure = Some(format!("particle {i} left the room at step {}: x = {}", case.steps, x[i]));
        }
        let energy = sim.energy()?.total();
        case.energy_end_j = energy;
        case.energy_max_j = case.energy_max_j.max(energy);
        case.max_penetration_m = case.max_penetration_m.max(sim.contacts()?.max_penetration as f64);
        if case.failure.is_none() && energy > energy_start + case.user_work_j + tolerance {
            case.energy_bounded = false;
            case.failure = Some(format!(
                "energy grew to {energy:.6e} J at step {} from {energy_start:.6e} J (tolerance {tolerance:.3e} J)",
                case.steps
            ));
        }
    }
    case.energy_excess_j = case.energy_max_j - (energy_start + case.user_work_j);
    case.simulated_s = case.steps as f64 * scene.sim.dt as f64;
    case.passed = case.failure.is_none();
    case.seconds = start.elapsed().as_secs_f64();
    Ok(case)
}

/// The soaks as a Markdown table, one row per case.
pub fn soak_table(cases: &[SoakCase]) -> String {
    let mut t = String::from(
        "| scene | engine | particles | steps | wall s | energy start J | max excess J | tolerance J \
         | end J | max penetration m | result |\n| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |\n",
    );
    for c in cases {
        let result = c.failure.as_deref().map_or("pass".to_string(), |f| format!("FAIL: {f}"));
        t += &format!(
            "| {} | {} | {} | {} | {:.1} | {:.3} | {:.3e} | {:.3e} | {:.3} | {:.2e} | {} |\n",
            c.scene,
            c.backend,
            c.particles,
            c.steps,
            c.seconds,
            c.energy_start_j,
            c.energy_excess_j,
            c.energy_tolerance_j,
            c.energy_end_j,
            c.max_penetration_m,
            result
        );
    }
    t
}
