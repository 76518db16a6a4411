//! The integrator study (`--quick`, as CI runs it): files, charts that are real images, and
//! results that say what the theory says: smaller dt, smaller error; velocity Verlet more
//! accurate than the first-order schemes at the same dt; measured stability limits at or just
//! above the predicted ones for the leapfrog schemes. Also the f64 reference and
//! `Scene::auto_params`.
#![cfg(feature = "study")]

use crate::common;

use springcut::reference::{Reference, max_distance};
use springcut::{Backend, Integrator, SimParams, Simulation, Stability};
use springcut_cli::study::{StudyOptions, Sweep, run_study};

fn png_size_and_colours(path: &std::path::Path) -> (u32, u32, usize) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let step = info.color_type.samples();
    let colours: std::collections::HashSet<&[u8]> = buf[..info.buffer_size()].chunks(step).collect();
    (info.width, info.height, colours.len())
}

#[test]
fn quick_study_writes_both_charts_and_consistent_results() {
    let scene = common::scene("study-cube.toml");
    let out = std::env::temp_dir().join(format!("springcut-study-{}", std::process::id()));
    let options = StudyOptions { backends: vec![Backend::Cpu], quick: true, progress: false };
    let study = run_study(&scene, "study-cube", &options, &out).unwrap();
    for name in ["pareto.svg", "pareto.png", "stability.svg", "stability.png", "study.json", "study.csv"] {
        assert!(out.join(name).metadata().unwrap().len() > 500, "{name} is missing or tiny");
    }
    for chart in ["pareto.png", "stability.png"] {
        let (w, h, colours) = png_size_and_colours(&out.join(chart));
        assert_eq!((w, h), (960, 640));
        assert!(colours > 20, "{chart} has only {colours} colours: nothing drawn");
    }
    let back = springcut_cli::study::Study::read(&out).unwrap();
    assert_eq!((back.points.len(), back.stability.len()), (study.points.len(), study.stability.len()));
    // The cut-resolution sweep: a lattice of n particles per side puts the n² particles on the
    // diagonal plane all on one side, so a piece holds n(n+1)/2·n of n³: an error of 1/(2n).
    assert_eq!(back.cut_resolution.len(), 2);
    for c in &back.cut_resolution {
        let n = (1.0 / c.spacing).round() + 1.0;
        assert_eq!(c.pieces, 2);
        assert!((c.mass_error - 1.0 / (2.0 * n)).abs() < 1e-12, "p = {}: {} vs 1/(2n)", c.spacing, c.mass_error);
        assert!(c.centroid_error < c.spacing, "p = {}: centroid off by {}", c.spacing, c.centroid_error);
        // The surfaces' volumes are the exact halves whatever the spacing (the 1 %).
        assert!(c.surface_volume_error < 0.01, "p = {}: surface volume off by {}", c.spacing, c.surface_volume_error);
    }
    assert!(back.cut_resolution[1].centroid_error < 0.6 * back.cut_resolution[0].centroid_error, "first order");
    assert!(back.stability.iter().any(|s| s.predicted_dt.is_infinite()), "XPBD's unbounded limit survives JSON");
    // The elasticity sweep: every case at both ν, its chart, its table; each value near its
    // closed form even at 3 particles across (the cantilever is the worst: −16 %).
    assert_eq!(back.elasticity.len(), study.elasticity.len());
    for case in springcut_cli::study::elasticity::Case::NAMES {
        for nu in [0.25, 0.45] {
            assert!(back.elasticity.iter().any(|e| e.case == *case && e.poisson_ratio == nu), "{case} ν {nu} missing");
        }
    }
    assert!(back.elasticity.iter().all(|e| e.settled && e.error.abs() < 0.2), "{:?}", back.elasticity);
    let (w, h, colours) = png_size_and_colours(&out.join("elasticity.png"));
    assert!((w, h) == (960, 640) && colours > 20, "elasticity.png: {w}×{h}, {colours} colours");
    assert!(std::fs::read_to_string(out.join("study.csv")).unwrap().contains("case,quantity,poisson_ratio"));
    // One sweep again into the same folder keeps the others.
    let again =
        springcut_cli::study::run_sweeps(&scene, "study-cube", &options, &[Sweep::CutResolution], &out).unwrap();
    assert_eq!(
        (again.points.len(), again.stability.len(), again.elasticity.len(), again.cut_resolution.len()),
        (study.points.len(), study.stability.len(), study.elasticity.len(), 2)
    );
    let svg = std::fs::read_to_string(out.join("pareto.svg")).unwrap();
    assert!(svg.contains("velocity-verlet") && svg.contains("Pareto front"), "legend missing");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("study.json")).unwrap()).unwrap();
    let first = &json["points"][0];
    for key in ["integrator", "dt", "substeps", "iterations", "error", "energy_drift", "seconds", "backend", "adapter"]
    {
        assert!(first.get(key).is_some(), "points lack {key}");
    }
    let stab = &json["stability"][0];
    for key in ["integrator", "stiffness", "damping", "measured_dt", "predicted_dt"] {
        assert!(stab.get(key).is_some(), "stability lacks {key}");
    }

    for integrator in Integrator::ALL {
        let mine: Vec<_> = study.points.iter().filter(|p| p.integrator == integrator.name()).collect();
        // Three dt rungs; XPBD at 1 and at 4 sweeps per step.
        let runs = if integrator == Integrator::Xpbd { 2 } else { 1 };
        assert_eq!(mine.len(), 3 * runs, "{integrator}");
        for pair in mine.windows(2).filter(|w| w[0].iterations == w[1].iterations) {
            let (coarse, fine) = (pair[0].error.unwrap(), pair[1].error.unwrap());
            assert!(pair[1].dt < pair[0].dt && fine < coarse, "{integrator}: error {coarse} → {fine} as dt halves");
        }
    }
    // At the same dt the second-order scheme beats the first-order leapfrog.
    let at = |name: &str, i: usize| study.points.iter().filter(|p| p.integrator == name).nth(i).unwrap();
    for i in 0..3 {
        let (vv, se) = (at("velocity-verlet", i), at("symplectic-euler", i));
        assert_eq!(vv.dt, se.dt);
        assert!(vv.error.unwrap() < 0.5 * se.error.unwrap(), "dt {}: VV {:?} vs SE {:?}", vv.dt, vv.error, se.error);
    }
    // The leapfrog schemes' prediction comes from power-iteration estimates of ω_max and γ_max
    // (which may belong to different modes, so with damping it is not exact): the measured
    // limit lands within −20 %/+60 % of it (bisection resolution, the 10× energy criterion).
    for s in study.stability.iter().filter(|s| s.integrator == "symplectic-euler" || s.integrator == "velocity-verlet")
    {
        let ratio = s.measured_dt / s.predicted_dt;
        assert!((0.8..1.6).contains(&ratio), "{} at k = {}: measured/predicted = {ratio}", s.integrator, s.stiffness);
    }
}

/// The reference and the engine are independent implementations of the same model: velocity
/// Verlet on the CPU engine in f32 at a small dt stays within 5e-5 of the body size of the
/// converged f64 reference over 0.2 s of swinging (f32 rounding of ~1.5 m coordinates over
/// 2000 steps, and the O(dt) error the half-step velocity puts into the damping).
#[test]
fn the_f64_reference_converges_and_the_engine_follows_it() {
    let scene = common::scene("study-cube.toml");
    let times: Vec<f64> = (1..=4).map(|i| 0.05 * i as f64).collect();
    let reference = Reference::new(&scene).unwrap();
    let converged = reference.converged(1e-4, &times, 0.5, 6).unwrap();
    let check = reference.run(converged.dt / 2.0, &times).unwrap();
    assert!(max_distance(&converged, &check) < 1e-6 * 0.5, "halving dt again moves it");
    let mut s = scene.clone();
    s.sim = SimParams {
        dt: 1e-4,
        substeps: 1,
        integrator: Integrator::VelocityVerlet,
        iterations: 1,
        ..SimParams::default()
    };
    let mut sim = Simulation::new(&s, Backend::Cpu).unwrap();
    let mut worst: f64 = 0.0;
    let mut moved: f64 = 0.0;
    for (k, x_ref) in converged.positions.iter().enumerate() {
        sim.step(500).unwrap();
        let x = sim.positions().unwrap();
        for (i, (a, b)) in x.iter().zip(x_ref).enumerate() {
            worst = worst.max(a.as_dvec3().distance(*b));
            if k == 3 {
                moved = moved.max(b.distance(converged.positions[0][i]));
            }
        }
    }
    assert!(moved > 1e-3, "the cube barely moved ({moved} m): the check would be empty");
    assert!(worst < 5e-5 * 0.5, "engine vs reference: {worst} m (the cube moved {moved} m)");
}

#[test]
fn auto_dt_is_stable_fits_the_frame_and_respects_the_accuracy() {
    let scene = common::scene("cut-demo.toml");
    for integrator in [Integrator::SymplecticEuler, Integrator::VelocityVerlet, Integrator::SeedVerlet] {
        let params = scene.auto_params(integrator, 0.05).unwrap();
        let limit = Stability::of(scene.body(), integrator).critical_dt;
        assert!(params.dt <= 0.5 * limit, "{integrator}: {} vs limit {limit}", params.dt);
        assert!((params.dt * params.substeps as f32 - SimParams::FRAME).abs() < 1e-6, "{integrator}: whole frames");
        let tighter = scene.auto_params(integrator, 0.005).unwrap();
        assert!(tighter.dt <= params.dt, "{integrator}: a tighter accuracy never takes a larger step");
        let mut s = scene.clone();
        s.sim = params;
        let mut sim = Simulation::new(&s, Backend::Cpu).unwrap();
        sim.step(60 * params.substeps as u64).unwrap(); // one simulated second, no divergence
    }
    // Undamped, seed Verlet has no stable step: a clear error, not a tiny dt. (The air drag
    // damps every mode too, and is part of the bound: without it as well.)
    let mut undamped = scene.clone();
    undamped.bodies[0].material = undamped.bodies[0].material.scaled(1.0, 0.0);
    undamped.forces.drag = 0.0;
    let e = undamped.auto_params(Integrator::SeedVerlet, 0.05).unwrap_err().to_string();
    assert!(e.contains("no stable time step") && e.contains("damping"), "{e}");
    assert!(scene.auto_params(Integrator::SymplecticEuler, f32::NAN).is_err());
}

/// Regression: an undamped scene gave seed Verlet and explicit Euler a critical dt of 0, which
/// the accuracy sweep turned into ~1e20 steps per run: `study` hung with an empty study.json.
/// Such runs are now skipped, and study.json, study.csv and the study itself say so.
#[test]
fn study_of_an_undamped_scene_skips_the_schemes_with_no_stable_step() {
    let mut scene = common::scene("study-cube.toml");
    scene.bodies[0].material = scene.bodies[0].material.scaled(1.0, 0.0);
    scene.forces.drag = 0.0;
    let out = std::env::temp_dir().join(format!("springcut-study-undamped-{}", std::process::id()));
    let options = StudyOptions { backends: vec![Backend::Cpu], quick: true, progress: false };
    let study = run_study(&scene, "undamped", &options, &out).unwrap();
    for name in ["seed-verlet", "explicit-euler"] {
        assert!(study.points.iter().all(|p| p.integrator != name), "{name} has accuracy points");
        assert!(study.skipped.iter().any(|s| s.contains(name) && s.contains("damping")), "{:?}", study.skipped);
    }
    assert!(study.points.iter().any(|p| p.integrator == "symplectic-euler"));
    let json = std::fs::read_to_string(out.join("study.json")).unwrap();
    assert!(json.contains("\"skipped\"") && json.contains("seed-verlet: no run"), "study.json says nothing");
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    assert!(csv.contains("\nskipped\n"), "study.csv says nothing");
    // JSON has no infinity: XPBD's unbounded prediction is written as the CSV writes it.
    assert!(json.contains("\"predicted_dt\": \"inf\""), "infinite prediction written as null");
    assert!(!json.contains("\"predicted_dt\": null"), "infinite prediction written as null");
    std::fs::remove_dir_all(&out).ok();
}
