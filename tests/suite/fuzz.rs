//! Fuzzing and invariants (issue 17): mutated scene files, mutated app scripts and random
//! sequences of API calls, each case one seed, each checked for panics, for errors that name
//! what was wrong, and after every call for symmetric alive masks, piece labels equal to the
//! components of the alive links, finite positions inside the room and no energy from nowhere.
//!
//! `cargo test --test suite fuzz::` runs a small count. The large run is one command:
//! `SPRINGCUT_FUZZ_CASES=100000 cargo test --release --test suite -- --ignored fuzz::large_run --nocapture`.
//! A failure names its generator and seed; `SPRINGCUT_FUZZ_KIND=api SPRINGCUT_FUZZ_SEED=N
//! cargo test --test suite -- --ignored fuzz::replay --nocapture` runs that case alone with its panic.
//! What is generated and checked, and the large run's figures: docs/reliability.md.

mod api;
use crate::common;
mod invariants;
mod rng;
mod scenes;
mod scripts;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Once;

use springcut::{Backend, Simulation, SimulationBuilder};

/// API calls per sequence.
const CALLS: usize = 30;

/// The generators, by the name a failure reports.
fn case(kind: &str, seed: u64, engines: &[SimulationBuilder]) {
    match kind {
        "scene" => scenes::run(seed),
        "script" => scripts::run(seed),
        "api" => api::run(seed, engines, CALLS),
        other => panic!("unknown fuzz kind {other}: scene, script or api"),
    }
}

fn env(name: &str) -> Option<u64> {
    std::env::var(name).ok().map(|v| v.parse().unwrap_or_else(|_| panic!("{name} must be a whole number, got {v}")))
}

fn cpu() -> Vec<SimulationBuilder> {
    vec![Simulation::builder().backend(Backend::Cpu)]
}

thread_local! {
    /// Inside a case, whose panic is caught and reported with its seed.
    static IN_CASE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `count` cases of `kind` from seed `first` and fails listing every seed that panicked
/// (each with its message); the panics themselves print nothing while the run goes on.
fn run_cases(kind: &str, first: u64, count: u64, engines: &[SimulationBuilder]) {
    static QUIET: Once = Once::new();
    QUIET.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !IN_CASE.get() {
                default(info);
            }
        }));
    });
    let mut failures = Vec::new();
    for seed in first..first + count {
        IN_CASE.set(true);
        let outcome = catch_unwind(AssertUnwindSafe(|| case(kind, seed, engines)));
        IN_CASE.set(false);
        if let Err(payload) = outcome {
            let message = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            failures.push(format!("{kind} seed {seed}: {message}"));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {count} {kind} cases failed (replay one: SPRINGCUT_FUZZ_KIND={kind} SPRINGCUT_FUZZ_SEED=N cargo test --test suite -- --ignored fuzz::replay --nocapture):\n{}",
        failures.len(),
        failures.iter().take(20).cloned().collect::<Vec<_>>().join("\n")
    );
}

#[test]
fn mutated_scene_files_load_or_name_the_field() {
    run_cases("scene", 0, 1500, &cpu());
}

#[test]
fn mutated_app_scripts_parse_or_name_the_line() {
    run_cases("script", 0, 5000, &cpu());
}

#[test]
fn random_api_calls_keep_the_invariants_on_the_cpu_engine() {
    run_cases("api", 0, 250, &cpu());
}

#[test]
fn random_api_calls_keep_the_invariants_across_both_engines() {
    let ctx = require_gpu!();
    // A handful: every switch onto the GPU engine builds its pipelines (seconds on lavapipe).
    let engines = vec![Simulation::builder().context(ctx), Simulation::builder().backend(Backend::Cpu)];
    run_cases("api", 1_000_000, 4, &engines);
}

/// The large run: `SPRINGCUT_FUZZ_CASES` cases (default 100 000), split 2 : 2 : 1 between scene
/// files, scripts and API sequences, on the CPU engine.
#[test]
#[ignore = "10^5 cases on the CPU engine, hours on 2 cores: run by hand with one command (docs/reliability.md); cargo test runs the same three generators at CI size in the tests above, on both engines"]
fn large_run() {
    let total = env("SPRINGCUT_FUZZ_CASES").unwrap_or(100_000);
    let first = env("SPRINGCUT_FUZZ_SEED").unwrap_or(10_000_000);
    let start = std::time::Instant::now();
    let (scenes, scripts) = (total * 2 / 5, total * 2 / 5);
    let api = total - scenes - scripts;
    let handles: Vec<_> = [("scene", scenes), ("script", scripts), ("api", api)]
        .into_iter()
        .map(|(kind, count)| std::thread::spawn(move || catch_unwind(|| run_cases(kind, first, count, &cpu())).err()))
        .collect();
    let failed: Vec<String> = handles
        .into_iter()
        .filter_map(|h| h.join().unwrap())
        .map(|p| p.downcast_ref::<String>().cloned().unwrap_or_default())
        .collect();
    eprintln!(
        "fuzz large run: {scenes} scene files, {scripts} scripts, {api} API sequences of {CALLS} calls in {:.1} s, {} failed\n{}",
        start.elapsed().as_secs_f64(),
        failed.len(),
        rng::tally::summary()
    );
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// One case by `SPRINGCUT_FUZZ_KIND` and `SPRINGCUT_FUZZ_SEED`, with its panic printed
/// (`SPRINGCUT_FUZZ_TRACE=1` also prints the scene or file and every call); nothing without a
/// seed, so that `-- --ignored` runs the large run alone.
#[test]
#[ignore = "a tool, not a check: replays the one case SPRINGCUT_FUZZ_SEED names and does nothing without it"]
fn replay() {
    let kind = std::env::var("SPRINGCUT_FUZZ_KIND").unwrap_or_else(|_| "api".into());
    let Some(seed) = env("SPRINGCUT_FUZZ_SEED") else {
        eprintln!("replay: set SPRINGCUT_FUZZ_SEED (and SPRINGCUT_FUZZ_KIND) to run one case");
        return;
    };
    let engines = if std::env::var("SPRINGCUT_FUZZ_GPU").is_ok() {
        let ctx = common::gpu().expect("a GPU device");
        vec![Simulation::builder().context(ctx), Simulation::builder().backend(Backend::Cpu)]
    } else {
        cpu()
    };
    case(&kind, seed, &engines);
}

/// Found by the scene fuzzer: `iterations = 4000000000` was accepted, and with XPBD every step
/// then ran four billion sweeps (a hang). A count past the limit is refused, naming the field.
#[test]
fn regression_billions_of_solver_iterations_are_refused_not_a_hang() {
    for integrator in ["xpbd", "implicit-euler"] {
        let text = format!(
            "[sim]\nintegrator = \"{integrator}\"\niterations = 4000000000\n[[body]]\nsize = [0.2, 0.2, 0.2]\nspacing = 0.1\norigin = [1, 1, 1]\n"
        );
        match springcut::Scene::from_toml_str(&text) {
            Err(springcut::Error::InvalidField { field, message }) => {
                assert_eq!(field, "sim.iterations", "{message}");
                assert!(message.contains("4000000000") && message.contains("10000"), "{message}");
            }
            other => panic!("{integrator}: expected a sim.iterations error, got {other:?}"),
        }
    }
}

/// Found by the scene fuzzer: a spacing far above the body's size (`spacing = 1e30` on a 0.3 m
/// body) was accepted as a one-particle lattice whose default collision sphere, half the
/// spacing, filled the room; beside another body the first step blew up (a particle at 234 m/s
/// with dt = "auto"). The spacing is refused, naming the field.
#[test]
fn regression_a_spacing_wider_than_the_room_is_refused() {
    // The lattice form (`mass`), as every body was then: a physical one without a volume (one
    // particle: the spacing exceeds the size) is refused for that first.
    let text = "[[body]]\nsize = [0.4, 0.4, 0.4]\nspacing = 0.1\norigin = [0.8, 0, 1.6]\n\
                [[body]]\nsize = [0.3, 0.3, 0.3]\nspacing = 1e30\norigin = [2.2, 0.8, 1.4]\nmass = 1.0\n";
    match springcut::Scene::from_toml_str(text) {
        Err(springcut::Error::InvalidField { field, message }) => {
            assert_eq!(field, "body[1].spacing", "{message}");
            assert!(message.contains("room"), "{message}");
        }
        other => panic!("expected a body[1].spacing error, got {other:?}"),
    }
}

/// Found by the scene fuzzer: `mass = 3.4e38` (and `1e-45`) per particle was accepted, though
/// its inverse, what every kernel multiplies by, is subnormal (or infinite); the cut-demo block
/// with it went non-finite at step 13 under `dt = "auto"`. Such masses are refused, naming
/// the field.
#[test]
fn regression_masses_whose_inverse_is_not_a_normal_float_are_refused() {
    for (line, field) in [
        ("mass = 3.4e38", "body[0].mass"),
        ("mass = 1e-45", "body[0].mass"),
        ("total_mass = 1e-43", "body[0].total_mass"),
    ] {
        let text = format!("[[body]]\nsize = [0.4, 0.4, 0.4]\nspacing = 0.1\norigin = [1.5, 0, 1.5]\n{line}\n");
        match springcut::Scene::from_toml_str(&text) {
            Err(springcut::Error::InvalidField { field: f, message }) => assert_eq!(f, field, "{line}: {message}"),
            other => panic!("{line}: expected a {field} error, got {other:?}"),
        }
    }
}

/// Found by the API fuzzer: with implicit Euler and one CG iteration, three bodies of unequal
/// particle masses (0.63, 1.59, … kg) that start at rest and fall sideways (gravity [-4.96,
/// -3.99, -4.73]) gained energy, about 2 J per step from step 175 when the lightest met the
/// wall x = 0, 9.4 J over the start by step 180 (collisions and the wall impulse off gave the
/// same). Plain CG scales every body's Δv by one step size α, more than its own for heavy
/// particles; the Jacobi (mass) preconditioner gives each its own. The fuzzer's energy check
/// covers implicit Euler again; this replays the case.
#[test]
fn regression_implicit_euler_with_few_iterations_gains_energy_on_bodies_of_unequal_masses() {
    api::run_checked(10_012_864, &cpu(), CALLS, true, false);
}

/// Found by the API fuzzer (seed 87): XPBD in air of `drag = 1e30` under `dt = "auto"` took
/// dt = 5.6e-3 s (its bound said "dt < inf s": the drag, applied explicitly in XPBD's
/// prediction, was left out) and went non-finite at step 2; `drag = 1e3` did the same. The
/// bound is now 2/drag: 1e3 runs, 1e30 (1e28 steps a frame) is refused naming `sim.dt`.
#[test]
fn regression_xpbd_with_extreme_drag_runs_or_is_refused_under_auto_dt() {
    let text = |drag: &str| {
        format!(
            "[forces]\ndrag = {drag}\n[sim]\nintegrator = \"xpbd\"\ndt = \"auto\"\n\
             [[body]]\nsize = [0.3, 0.1, 0.1]\nspacing = 0.1\norigin = [0.5, 1, 1]\n"
        )
    };
    let scene = springcut::Scene::from_toml_str(&text("1e3")).unwrap();
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    sim.step(30).unwrap();
    assert!(sim.positions().unwrap().iter().all(|p| p.is_finite()));
    let scene = springcut::Scene::from_toml_str(&text("1e30"));
    match scene.and_then(|s| Simulation::new(&s, Backend::Cpu)) {
        Err(springcut::Error::InvalidField { field, message }) => {
            assert_eq!(field, "sim.dt", "{message}");
            assert!(message.contains("use implicit-euler"), "{message}");
        }
        other => panic!("expected a sim.dt error, got {:?}", other.map(|_| ())),
    }
}

/// Found by the scene fuzzer (seed 266): `gravity = [0, 1e-30, 0]` was refused as a
/// `sim.sleep_after` that is too short, "accelerating at 0.000 m/s²", without naming the
/// gravity that sets the bound. The message now names the forces and prints the acceleration.
#[test]
fn regression_a_sleep_after_error_names_the_forces_that_set_its_bound() {
    let text = "[forces]\ngravity = [0, 1e-30, 0]\n[sim]\nsleep_after = 0.5\n\
                [[body]]\nsize = [0.2, 0.2, 0.2]\nspacing = 0.1\norigin = [1, 1, 1]\n";
    match springcut::Scene::from_toml_str(text) {
        Err(springcut::Error::InvalidField { field, message }) => {
            assert_eq!(field, "sim.sleep_after", "{message}");
            assert!(message.contains("forces.gravity") && message.contains("1.000e-30"), "{message}");
        }
        other => panic!("expected a sim.sleep_after error, got {other:?}"),
    }
}

/// Found by the large scene run (seed 10024325): a `total_mass` so small that no auto dt fits a
/// frame was refused as `sim.dt`, "raise the mass", without saying whose. It names the body.
#[test]
fn regression_an_auto_dt_too_small_names_the_body_that_sets_it() {
    let text = "[sim]\ndt = \"auto\"\n[[body]]\nsize = [0.2, 0.2, 0.2]\nspacing = 0.1\norigin = [0.5, 1, 1]\n\
                [[body]]\nsize = [0.2, 0.2, 0.2]\nspacing = 0.1\norigin = [2, 1, 1]\ntotal_mass = 1e-30\n";
    let scene = springcut::Scene::from_toml_str(text);
    match scene.and_then(|s| Simulation::new(&s, Backend::Cpu)) {
        Err(springcut::Error::InvalidField { field, message }) => {
            assert_eq!(field, "sim.dt", "{message}");
            assert!(message.contains("body[1] sets it"), "{message}");
        }
        other => panic!("expected a sim.dt error, got {:?}", other.map(|_| ())),
    }
}
