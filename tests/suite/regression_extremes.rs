//! Regressions from issue 17's bad-input run, the physics side: bodies placed inside each
//! other's reach, stability bounds and `dt = "auto"` at extreme stiffness, damping and drag,
//! forces that overflow f32, a diverged run's report, sleeping in mid-air, and the messages
//! that printed a saturated count or a dt rounded to 0.

use crate::common;

use glam::Vec3;
use springcut::{Backend, BodyDesc, Error, Integrator, Material, Scene, SimParams, Simulation, Stability, Stiffness};
use springcut_cli::bench::HeadlessRun;

/// A 0.3 m cube of spacing 0.1 (64 particles of 1 kg) in mid-air, no gravity, the integrator
/// given, stiffness `k` on every family and damping `c`.
fn cube(integrator: Integrator, k: f32, c: f32) -> Scene {
    let body = BodyDesc::cuboid([0.3; 3], 0.1)
        .unwrap()
        .with_origin(Vec3::splat(1.0))
        .with_material(Material::custom(Stiffness { structural: k, shear: k, bend: k }, c));
    let mut scene = Scene::new(body);
    scene.forces.gravity = Vec3::ZERO;
    scene.sim = SimParams { integrator, sleep_speed: 0.0, ..SimParams::default() };
    scene
}

/// The cube's particles moved off the lattice by up to 1 % of the spacing (a fixed pattern),
/// so that the fastest modes start excited.
fn jittered(sim: &mut Simulation) {
    let x = sim.positions().unwrap();
    let moved: Vec<Vec3> = x
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let h = |a: usize| ((i * 7 + a * 13) % 11) as f32 / 11.0 - 0.5;
            *p + 0.002 * Vec3::new(h(0), h(1), h(2))
        })
        .collect();
    sim.set_positions(&moved).unwrap();
}

/// Steps `scene` 200 steps at `dt` from a jittered start on the CPU engine: no divergence, and
/// the mechanical energy (kinetic + elastic, no gravity) does not grow (symplectic Euler's
/// oscillates by O(ω·dt) about its start, some 10 % at the auto dt; an unstable dt grows it
/// exponentially).
fn runs_stably(mut scene: Scene, dt: f32, what: &str) {
    scene.sim.dt = dt;
    scene.sim.auto_accuracy = None;
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    jittered(&mut sim);
    let mechanical = |sim: &Simulation| {
        let e = sim.energy().unwrap();
        e.kinetic + e.elastic
    };
    let start = mechanical(&sim);
    for _ in 0..20 {
        sim.step(10).unwrap_or_else(|e| panic!("{what}: dt = {dt:e} s diverged: {e}"));
        let now = mechanical(&sim);
        assert!(now <= 1.3 * start, "{what}: dt = {dt:e} s: energy grew from {start} J to {now} J");
    }
}

#[test]
fn stability_bound_at_stiffness_1e19_does_not_overflow_f32() {
    // Before: the power iteration overflowed f32 and the bound came out as dt < 1.75e-2 s.
    let s = Stability::of(cube(Integrator::SymplecticEuler, 1e19, 1.0).body(), Integrator::SymplecticEuler);
    // ω_max² ≤ 2·Σk/m: 24 links of 1e19 N/m on 1 kg, ω_max ≤ 2.2e10 rad/s, 2/ω ≥ 9e-11 s.
    assert!(s.omega_estimate > 1e10 && s.omega_estimate <= s.omega_max, "{s:?}");
    assert!(s.critical_dt > 5e-11 && s.critical_dt < 2e-10, "{s:?}");
    // And what auto picks runs (the stiffness in f32 is at its limit: the test uses 1e12, where
    // f32 rounding does not yet heat the lattice, for the energy; see docs/physics.md).
    let scene = cube(Integrator::SymplecticEuler, 1e19, 1.0);
    let auto = scene.auto_params(Integrator::SymplecticEuler, 0.05).unwrap();
    assert!(auto.dt <= 0.5 * s.critical_dt, "auto {} over half the limit {}", auto.dt, s.critical_dt);
    let mut stiff = scene.clone();
    stiff.sim = auto;
    Simulation::new(&stiff, Backend::Cpu).unwrap().step(200).expect("the auto dt diverged at 1e19 N/m");
    let scene = cube(Integrator::SymplecticEuler, 1e12, 1.0);
    let auto = scene.auto_params(Integrator::SymplecticEuler, 0.05).unwrap();
    runs_stably(scene, auto.dt, "k = 1e12, auto");
}

#[test]
fn auto_dt_with_drag_1e6_includes_the_drag_and_runs() {
    // Before: the drag was left out of the bound, and the dt it suggested diverged.
    let mut scene = cube(Integrator::SymplecticEuler, 1e4, 1.0);
    scene.forces.drag = 1e6;
    let auto = scene.auto_params(Integrator::SymplecticEuler, 0.05).unwrap();
    // γ = 1e6 1/s dominates: dt ≤ 2/γ.
    assert!(auto.dt <= 2e-6, "auto dt {} ignores the drag", auto.dt);
    runs_stably(scene.clone(), auto.dt, "drag 1e6, auto");
    for integrator in [Integrator::SeedVerlet, Integrator::ExplicitEuler] {
        let mut scene = scene.clone();
        scene.sim.integrator = integrator;
        let auto = scene.auto_params(integrator, 0.05).unwrap();
        runs_stably(scene, auto.dt, &format!("{integrator}, drag 1e6, auto"));
    }
}

#[test]
fn damping_1e30_gives_a_bound_below_1e30_s_and_auto_refuses_it() {
    // Before: "dt < 1e26 s". γ_max ~ 1e31 1/s: dt ≤ 2/γ ~ 1e-31 s.
    let scene = cube(Integrator::SymplecticEuler, 1e4, 1e30);
    let s = scene.stability(Integrator::SymplecticEuler);
    assert!(s.critical_seconds < 1e-30 && s.critical_seconds > 0.0, "{s:?}");
    let err = scene.auto_params(Integrator::SymplecticEuler, 0.05).unwrap_err();
    assert!(matches!(&err, Error::InvalidField { field, .. } if field == "sim.dt"), "{err}");
    assert!(err.to_string().contains("steps per 1/60 s frame"), "{err}");
}

#[test]
fn seed_verlet_auto_dt_at_stiffness_1e30_is_refused_not_picked_above_its_limit() {
    // Before: substeps saturated u32 and dt came out at 3.9e-12 s, over the 2e-30 s limit.
    let scene = cube(Integrator::SeedVerlet, 1e30, 1.0);
    let err = scene.auto_params(Integrator::SeedVerlet, 0.05).unwrap_err();
    assert!(err.to_string().contains("sim.dt") && err.to_string().contains("4294967295"), "{err}");
    // A fixed dt diverges, and what the error suggests is under the limit, or nothing.
    let mut fixed = scene.clone();
    fixed.sim.dt = 5e-4;
    let err = Simulation::new(&fixed, Backend::Cpu).unwrap().step(10).unwrap_err();
    let Error::Diverged { suggested_dt, .. } = err else { panic!("{err}") };
    let limit = fixed.stability(Integrator::SeedVerlet).critical_seconds;
    assert!((suggested_dt as f64) <= 0.5 * limit, "suggested {suggested_dt} over the limit {limit}");
}

#[test]
fn auto_dt_is_accepted_for_a_body_with_no_stiffness_and_no_damping() {
    // Before: seed Verlet's bound came out 0 ("gains energy at every dt") for a body without
    // springs, which a fixed dt runs: free particles are integrated exactly.
    let mut scene = cube(Integrator::SeedVerlet, 0.0, 0.0);
    scene.forces.gravity = Vec3::new(0.0, -9.81, 0.0);
    let auto = scene.auto_params(Integrator::SeedVerlet, 0.05).unwrap();
    assert_eq!(auto.substeps, 1, "no springs: one step per frame");
    scene.sim = auto;
    Simulation::new(&scene, Backend::Cpu).unwrap().step(30).unwrap();
    // With springs and still no damping there is no stable step, and the error says why.
    let err = cube(Integrator::SeedVerlet, 1e4, 0.0).auto_params(Integrator::SeedVerlet, 0.05).unwrap_err();
    assert!(err.to_string().contains("without damping"), "{err}");
}

#[test]
fn a_run_that_diverges_at_step_1_reports_one_step_and_no_throughput() {
    // Before: 2000 steps, 1.000 s simulated and 340 M particle-steps/s.
    let mut scene = cube(Integrator::SymplecticEuler, 1e30, 1.0);
    scene.sim.dt = 5e-4;
    let run = HeadlessRun::new(&scene, Backend::Cpu, 2000).unwrap();
    assert_eq!((run.steps, run.requested), (1, 2000));
    assert_eq!(run.sim.steps_taken(), 1);
    assert!((run.sim.time() - 5e-4).abs() < 1e-9, "{} s simulated", run.sim.time());
    assert_eq!(run.particle_steps_per_s(), None);
    let report = run.report().unwrap();
    assert_eq!((report.steps, report.steps_requested), (1, 2000));
    assert!(!report.finite && report.particle_steps_per_s.is_none());
    let diverged = report.diverged.as_ref().expect("the divergence is reported");
    assert!(diverged.step == 1 && diverged.reason.contains("faster than"), "{diverged:?}");
    let json = serde_json::to_value(&report).unwrap();
    assert!(json["particle_steps_per_s"].is_null() && json["diverged"]["step"] == 1, "{json}");
}

#[test]
fn gravity_or_wind_of_1e30_is_refused_with_the_range() {
    // Before: accepted, and the run reported `"finite": true, "max_speed": null`.
    let mut scene = cube(Integrator::SymplecticEuler, 1e4, 1.0);
    scene.forces.gravity = Vec3::new(0.0, -1e30, 0.0);
    let err = scene.validate().unwrap_err().to_string();
    assert!(err.contains("forces.gravity") && err.contains("1e6 m/s²"), "{err}");
    let mut scene = cube(Integrator::SymplecticEuler, 1e4, 1.0);
    scene.forces.wind = Vec3::new(1e30, 0.0, 0.0);
    scene.forces.drag = 0.1;
    let err = scene.validate().unwrap_err().to_string();
    assert!(err.contains("forces.wind") && err.contains("1e4 m/s"), "{err}");
}

#[test]
fn velocities_that_overflow_f32_are_caught_by_the_watchdog() {
    // A launch speed of 1e25 m/s is finite, but its square and the speed limit's were not: the
    // watchdog compared inf > inf, saw nothing, and the run reported success.
    for engine in common::engines(&cube(Integrator::SymplecticEuler, 1e4, 1.0)) {
        let kind = engine.engine_choice().engine;
        let backend = if kind == springcut::EngineKind::Gpu { Backend::Gpu } else { Backend::Cpu };
        let mut scene = cube(Integrator::SymplecticEuler, 1e4, 1.0);
        scene.bodies[0].velocity = Vec3::new(1e25, 0.0, 0.0);
        let run = HeadlessRun::new(&scene, backend, 5).unwrap();
        assert!(run.diverged.is_some(), "{kind:?}: an overflowing speed went unseen");
        let report = run.report().unwrap();
        assert!(!report.finite, "{kind:?}: {report:?}");
        assert!(report.max_speed.is_finite() && report.max_speed > 1e20, "{kind:?}: max_speed {}", report.max_speed);
    }
}

#[test]
fn sleep_after_too_short_to_tell_falling_from_resting_is_refused() {
    let mut scene = common::scene("cube-drop.toml");
    for bad in [0.0, 0.001] {
        scene.sim.sleep_after = bad;
        let err = scene.validate().unwrap_err().to_string();
        assert!(err.contains("sim.sleep_after") && err.contains("at least"), "{bad}: {err}");
    }
}

#[test]
fn a_body_dropped_with_the_shortest_sleep_after_reaches_the_floor() {
    // Before: sleep_after = 0 froze the falling cube in mid-air after one step.
    let mut scene = common::scene("cube-drop.toml");
    scene.sim.sleep_after = 0.05; // the shortest accepted with cube-drop's forces
    scene.validate().unwrap();
    let drop = scene.body().origin.y - scene.room.min.y;
    let fall = (2.0 * drop / 9.81f32).sqrt();
    for mut sim in common::engines(&scene) {
        let kind = sim.engine_choice().engine;
        let start = sim.centroid().unwrap().y;
        sim.step((1.2 * fall / scene.sim.dt) as u64).unwrap();
        let y = sim.centroid().unwrap().y;
        assert!(start - y > 0.9 * drop, "{kind:?}: fell {} of {drop} m", start - y);
    }
}

#[test]
fn under_weak_gravity_a_falling_body_does_not_sleep_in_mid_air() {
    // At 0.01 m/s² a body stays under the 0.02 m/s sleep speed for 2 s: the default 0.5 s of
    // quiet put it to sleep in mid-air. That is refused now; the shortest accepted (8 s) lets
    // it fall on both engines.
    let mut scene = cube(Integrator::SymplecticEuler, 1e4, 1.0);
    scene.forces.gravity = Vec3::new(0.0, -0.01, 0.0);
    scene.sim.sleep_speed = SimParams::SLEEP_SPEED;
    scene.sim.dt = 2e-3;
    let err = scene.validate().unwrap_err().to_string();
    assert!(err.contains("sim.sleep_after") && err.contains("8.000e0 s"), "{err}");
    scene.sim.sleep_after = 8.0;
    for mut sim in common::engines(&scene) {
        let kind = sim.engine_choice().engine;
        let start = sim.centroid().unwrap().y;
        sim.step(2000).unwrap(); // 4 s: ½·g·t² = 8 cm
        assert!(!sim.is_resting() && sim.sleeping_bins() == 0, "{kind:?}: asleep in mid-air");
        let fallen = start - sim.centroid().unwrap().y;
        assert!((fallen - 0.08).abs() < 0.01, "{kind:?}: fell {fallen} m, not 0.08");
    }
}

#[test]
fn bodies_placed_inside_each_others_contact_distance_are_refused() {
    // Before: accepted, and blown apart from rest (649 J after 10 steps).
    for gap in [1e-5, 0.05] {
        let a = BodyDesc::cuboid([0.3; 3], 0.1).unwrap().with_origin(Vec3::splat(1.0));
        let b = a.clone().with_origin(Vec3::new(1.3 + gap, 1.0, 1.0));
        let mut scene = Scene::new(a);
        scene.bodies.push(b);
        let err = scene.validate().unwrap_err().to_string();
        for part in ["body[1]", "body[0]", "contact distance of 0.1 m", "move them"] {
            assert!(err.contains(part), "gap {gap}: {err} lacks {part}");
        }
        scene.bodies[1].origin.x = 1.4;
        scene.validate().unwrap();
    }
}

#[test]
fn bodies_pushed_into_overlap_from_rest_gain_only_a_bounded_energy() {
    // Two 0.3 m cubes (64 kg each) at rest, then moved as the issue placed them: 1e-5 m and
    // 0.05 m apart, inside their 0.1 m contact distance. Before, the overlap push turned that
    // into 649 J of kinetic energy in 10 steps. A push now moves a particle at most
    // CONTACT_PUSH_SPEED (1 m/s) per contact and step, so the bodies come apart with no more
    // kinetic energy than both moving at that speed: ½·128 kg·(1 m/s)² = 64 J.
    let bound = 0.5 * 128.0 * 1.0;
    for gap in [1e-5f32, 0.05] {
        let a = BodyDesc::cuboid([0.3; 3], 0.1).unwrap().with_origin(Vec3::splat(1.0));
        let b = a.clone().with_origin(Vec3::new(1.4, 1.0, 1.0));
        let mut scene = Scene::new(a);
        scene.bodies.push(b);
        scene.forces.gravity = Vec3::ZERO;
        scene.sim.sleep_speed = 0.0;
        for mut sim in common::engines(&scene) {
            let kind = sim.engine_choice().engine;
            let second = sim.layout().spans()[1].range();
            let shift = Vec3::new(0.1 - gap, 0.0, 0.0);
            let x: Vec<Vec3> = sim
                .positions()
                .unwrap()
                .iter()
                .enumerate()
                .map(|(i, p)| if second.contains(&i) { *p - shift } else { *p })
                .collect();
            sim.set_positions(&x).unwrap();
            let mut most = 0.0f64;
            for _ in 0..40 {
                sim.step(50).unwrap();
                most = most.max(sim.energy().unwrap().kinetic);
            }
            eprintln!("{kind:?}, gap {gap} m: most kinetic energy {most} J");
            assert!(most < bound, "{kind:?}, gap {gap} m: the overlap became {most} J of kinetic energy");
        }
    }
}

#[test]
fn messages_never_show_a_saturated_count_or_a_dt_rounded_to_zero() {
    let huge = BodyDesc { size: Vec3::splat(1e30), spacing: 1e-10, ..BodyDesc::cuboid([0.3; 3], 0.1).unwrap() };
    let err = huge.lattice().unwrap_err().to_string();
    assert!(!err.contains("18446744073709551615") && err.contains("more than"), "{err}");
    let long = BodyDesc { size: Vec3::new(1e6, 0.0, 0.0), spacing: 1e-4, ..huge.clone() };
    let err = long.lattice().unwrap_err().to_string();
    // 1e6 m / 1e-4 m: about 1e10 particles along x, counted, not saturated.
    assert!(err.starts_with("lattice of 10000000") && err.contains("along one axis"), "{err}");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cube-drop.toml")).unwrap();
    let text = text.replace("dt = 5e-4", "dt = 1e-50");
    let err = Scene::from_toml_str(&text).unwrap_err().to_string();
    assert!(err.contains("sim.dt") && err.contains("1e-50"), "{err}");
}

#[cfg(feature = "cli")]
#[test]
fn run_with_dt_1e_50_names_the_value_given_not_zero() {
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cube-drop.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_springcut"))
        .args(["run", "--scene", scene, "--backend", "cpu", "--steps", "1", "--dt", "1e-50"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("--dt") && err.contains("1e-50"), "{err}");
    assert!(!err.contains("got 0"), "{err}");
}
