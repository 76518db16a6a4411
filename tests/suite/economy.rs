//! Modelling no more than a scene needs: sleeping (exact, per piece, the same on both
//! engines), `dt = "auto"`, and `BodyDesc::spacing_for`.

use crate::common;

use common::engines;
use glam::Vec3;
use springcut::{Backend, Blade, BodyDesc, CutMode, Face, Material, Pin, Resolution, Scene, SimParams, Simulation};

fn label(sim: &Simulation) -> String {
    format!("{:?}", sim.engine_choice().engine)
}

/// A 5³ cube dropped 5 cm onto the floor: it comes to rest within a few simulated seconds.
fn small_drop() -> Scene {
    let body = BodyDesc::cuboid([0.4, 0.4, 0.4], 0.1).unwrap().with_origin(Vec3::new(1.8, 0.05, 1.8));
    Scene::new(body)
}

/// Steps in batches of `batch` until everything sleeps; returns the steps taken.
fn settle(sim: &mut Simulation, batch: u64, limit_s: f64) -> u64 {
    while !sim.is_resting() {
        assert!(sim.time() < limit_s, "{} did not come to rest within {limit_s} s", label(sim));
        sim.step(batch).unwrap();
    }
    sim.steps_taken()
}

#[test]
fn a_resting_cube_falls_asleep_at_the_same_step_on_both_engines_and_then_nothing_moves() {
    let scene = small_drop();
    let mut asleep_at = Vec::new();
    for mut sim in engines(&scene) {
        let steps = settle(&mut sim, 50, 20.0);
        asleep_at.push(steps);
        let before = sim.positions().unwrap();
        assert!(before.iter().all(|p| p.y >= 0.0), "{}: resting inside the room", label(&sim));
        sim.step(4000).unwrap();
        assert!(sim.is_resting());
        assert_eq!(sim.positions().unwrap(), before, "{}: a sleeping body is not touched", label(&sim));
        assert!((sim.time() - (steps + 4000) as f64 * scene.sim.dt as f64).abs() < 1e-9, "time still passes");
    }
    // The decision is made on the device step by step, so it does not depend on batching either.
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    asleep_at.push(settle(&mut sim, 7, 20.0));
    let first = asleep_at[0];
    assert!(asleep_at.iter().all(|&s| s.abs_diff(first) < 50), "asleep after {asleep_at:?} steps");
}

#[test]
fn waking_resumes_exactly_the_state_it_slept_in() {
    let scene = small_drop();
    for mut sim in engines(&scene) {
        settle(&mut sim, 50, 20.0);
        let (x, v) = (sim.positions().unwrap(), sim.velocities().unwrap());
        // A twin that never sleeps, started from the frozen state: the true continuation.
        let mut awake = Scene { sim: SimParams { sleep_speed: 0.0, ..scene.sim }, ..scene.clone() };
        awake.bodies[0].velocity = Vec3::ZERO;
        let mut twin = Simulation::new(&awake, Backend::Cpu).unwrap();
        twin.set_positions(&x).unwrap();
        twin.set_velocities(&v).unwrap();
        sim.wake();
        assert!(!sim.is_resting());
        sim.step(1).unwrap();
        twin.step(1).unwrap();
        let jump = sim.positions().unwrap().iter().zip(&x).map(|(a, b)| (*a - *b).length()).fold(0.0f32, f32::max);
        assert!(jump < scene.sim.sleep_speed * scene.sim.dt * 4.0, "{}: woke with a jump of {jump} m", label(&sim));
        sim.step(499).unwrap();
        twin.step(499).unwrap();
        let d = sim
            .positions()
            .unwrap()
            .iter()
            .zip(twin.positions().unwrap())
            .map(|(a, b)| (*a - b).length())
            .fold(0.0f32, f32::max);
        assert!(d < 1e-5, "{}: {d} m from the twin that never slept", label(&sim));
    }
}

#[test]
fn grabbing_a_sleeping_body_wakes_it() {
    let scene = small_drop();
    for mut sim in engines(&scene) {
        settle(&mut sim, 50, 20.0);
        let top = sim.positions().unwrap().iter().enumerate().max_by(|a, b| a.1.y.total_cmp(&b.1.y)).unwrap().0 as u32;
        let start = sim.positions().unwrap()[top as usize];
        // 1000 N up on one corner of a 125 kg body: it lifts the corner without lifting the body.
        sim.set_drag(top, start + Vec3::Y * 0.5, 2000.0).unwrap();
        assert!(!sim.is_resting(), "{}", label(&sim));
        sim.step(400).unwrap();
        let lift = sim.positions().unwrap()[top as usize].y - start.y;
        assert!(lift > 5e-3, "{}: the grabbed particle rose {lift} m", label(&sim));
    }
}

/// A slab hanging from its pinned top face, cut in two: the bottom piece falls while the top
/// piece, still hanging, falls asleep on its own.
#[test]
fn a_piece_at_rest_sleeps_while_another_still_moves() {
    let body = BodyDesc::cuboid([0.4, 0.8, 0.4], 0.1)
        .unwrap()
        .with_origin(Vec3::new(1.8, 2.8, 1.8))
        .with_material(Material::rigid())
        .with_pin(Pin::Face(Face::MaxY));
    let scene = Scene::new(body);
    let (nx, cut_layer) = (5u32, 5u32); // the cut runs between layers y = 4 and y = 5
    for mut sim in engines(&scene) {
        let y = 2.8 + 0.45;
        let blade = Blade::new(Vec3::new(1.7, y, 1.7), Vec3::new(2.3, y, 1.7), Vec3::new(1.7, y, 2.5), 0.8).unwrap();
        let report = sim.cut(&blade, CutMode::Discrete).unwrap();
        assert_eq!(report.pieces, 2, "{}", label(&sim));
        let labels = sim.piece_labels().unwrap();
        let (bottom, top) = (labels[0], labels[(nx * cut_layer) as usize]);
        assert_ne!(bottom % 32, top % 32, "the test needs the pieces in different sleep bins");
        let (top_bit, bottom_bit) = (1u32 << (top % 32), 1u32 << (bottom % 32));
        let mut seen = false;
        while sim.time() < 6.0 && !seen {
            sim.step(20).unwrap();
            seen = sim.sleeping_bins() & top_bit != 0 && sim.sleeping_bins() & bottom_bit == 0;
        }
        assert!(seen, "{}: the hanging piece never slept alone (bins {:#x})", label(&sim), sim.sleeping_bins());
        let before = sim.positions().unwrap();
        sim.step(20).unwrap();
        let after = sim.positions().unwrap();
        let (mut top_moved, mut bottom_moved) = (0.0f32, 0.0f32);
        for i in 0..before.len() {
            let d = (after[i] - before[i]).length();
            if labels[i] == top {
                top_moved = top_moved.max(d);
            } else {
                bottom_moved = bottom_moved.max(d);
            }
        }
        assert_eq!(top_moved, 0.0, "{}: the sleeping piece moved", label(&sim));
        assert!(bottom_moved > 0.0, "{}: the awake piece froze", label(&sim));
    }
}

#[test]
fn dt_auto_is_chosen_from_the_physics_and_follows_the_material() {
    let text = |material: &str| {
        format!(
            "[sim]\ndt = \"auto\"\naccuracy = 0.02\nintegrator = \"symplectic-euler\"\n\
             [[body]]\nsize = [0.4, 0.4, 0.4]\nspacing = 0.1\norigin = [1.8, 0.5, 1.8]\nmaterial = \"{material}\"\n"
        )
    };
    let soft = Scene::from_toml_str(&text("soft")).unwrap();
    let expected = soft.auto_params(soft.sim.integrator, 0.02).unwrap();
    assert_eq!((soft.sim.dt, soft.sim.substeps), (expected.dt, expected.substeps));
    assert!((soft.sim.dt * soft.sim.substeps as f32 - SimParams::FRAME).abs() < 1e-6, "whole frames");
    let rigid = Scene::from_toml_str(&text("rigid")).unwrap();
    assert!(rigid.sim.dt < soft.sim.dt, "a stiffer body gets a smaller step: {} vs {}", rigid.sim.dt, soft.sim.dt);
    // Changing the body after loading: the simulation chooses again when it is built.
    let mut stiffened = soft.clone();
    stiffened.bodies[0].material = Material::rigid();
    let sim = Simulation::new(&stiffened, Backend::Cpu).unwrap();
    assert_eq!(sim.sim_params().dt, rigid.sim.dt);
    // The shipped interactive scene uses it; the reference scene keeps its fixed step.
    assert!(common::scene("cut-demo.toml").sim.auto_accuracy.is_some());
    let reference = common::scene("cube-drop.toml");
    assert_eq!((reference.sim.dt, reference.sim.auto_accuracy), (5e-4, None));
}

#[test]
fn dt_auto_mistakes_name_the_field() {
    let body = "[[body]]\nsize = [0.4, 0.4, 0.4]\nspacing = 0.1\n";
    let field = |sim: &str| match Scene::from_toml_str(&format!("[sim]\n{sim}\n{body}")) {
        Err(springcut::Error::InvalidField { field, .. }) => field,
        other => panic!("{sim}: expected a field error, got {other:?}"),
    };
    assert_eq!(field("dt = \"fast\""), "sim.dt");
    assert_eq!(field("dt = 1e-3\naccuracy = 0.1"), "sim.accuracy");
    assert_eq!(field("dt = \"auto\"\nsubsteps = 4"), "sim.substeps");
    assert_eq!(field("dt = \"auto\"\naccuracy = -1.0"), "sim.accuracy");
    assert_eq!(field("sleep_speed = -0.1"), "sim.sleep_speed");
    // `integrator = "auto"` chooses dt and the solver's iterations too.
    assert_eq!(field("dt = 1e-3\nintegrator = \"auto\""), "sim.integrator");
    assert_eq!(field("dt = \"auto\"\nintegrator = \"auto\"\niterations = 8"), "sim.iterations");
    match Scene::from_toml_str(&format!("[sim]\ndt = \"auto\"\nintegrator = \"fastest\"\n{body}")) {
        Err(e @ springcut::Error::Toml(_)) => assert!(e.to_string().contains("\"auto\" or one of seed-verlet"), "{e}"),
        Err(e) => panic!("not a TOML error at its line: {e}"),
        Ok(_) => panic!("an unknown integrator loaded"),
    }
}

/// The shipped silicone ball (`mesh-cut.toml`) with `integrator = "auto"`: a damped body, so
/// velocity Verlet is held to the first-order rule and needs symplectic Euler's steps at more
/// cost a step, and implicit Euler at the same error per step on the fastest mode needs as
/// many steps at 10.5 times the cost: symplectic Euler, at the dt the shipped scene has.
#[test]
fn integrator_auto_takes_symplectic_euler_for_the_shipped_silicone_ball() {
    let shipped = common::scene("mesh-cut.toml");
    let text = std::fs::read_to_string(format!("{}/scenes/mesh-cut.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let text = text.replace("integrator = \"symplectic-euler\"", "integrator = \"auto\"");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let auto = Scene::from_toml_str_in(&text, &dir).unwrap();
    assert!(auto.sim.auto_integrator);
    assert_eq!(auto.sim.integrator, springcut::Integrator::SymplecticEuler);
    assert_eq!((auto.sim.dt, auto.sim.substeps), (shipped.sim.dt, shipped.sim.substeps));
    let choice = auto.choose_integrator(auto.sim.auto_accuracy.unwrap()).unwrap();
    assert_eq!(choice.params, auto.sim);
    let of = |i: springcut::Integrator| *choice.candidates.iter().find(|c| c.integrator == i).expect("a candidate");
    let (se, vv, ie) = (
        of(springcut::Integrator::SymplecticEuler),
        of(springcut::Integrator::VelocityVerlet),
        of(springcut::Integrator::ImplicitEuler),
    );
    assert_eq!(vv.substeps, se.substeps, "damped: first order");
    assert_eq!(ie.substeps, se.substeps, "the same error per step on the fastest mode");
    assert!(se.cost_per_frame < vv.cost_per_frame && vv.cost_per_frame < ie.cost_per_frame);
    assert!(choice.reason.contains("velocity-verlet") && choice.reason.contains("implicit-euler"), "{}", choice.reason);
    // The simulation built from it steps what the shipped scene steps.
    let sim = Simulation::new(&auto, Backend::Cpu).unwrap();
    assert_eq!(sim.sim_params().integrator, springcut::Integrator::SymplecticEuler);
}

/// An undamped lattice body (no link damping, no drag): velocity Verlet is second order there,
/// so at the same accuracy it takes fewer steps than symplectic Euler, enough to pay for its
/// second pass, and `auto` takes it.
#[test]
fn integrator_auto_takes_velocity_verlet_for_an_undamped_body() {
    let text = "[forces]\ndrag = 0.0\n[sim]\ndt = \"auto\"\naccuracy = 0.05\nintegrator = \"auto\"\n\
                [[body]]\nsize = [0.4, 0.4, 0.4]\nspacing = 0.1\norigin = [1.8, 0.5, 1.8]\n\
                stiffness = { structural = 1e4, shear = 1e4, bend = 4e3 }\ndamping = 0.0\n";
    let scene = Scene::from_toml_str(text).unwrap();
    assert_eq!(scene.sim.integrator, springcut::Integrator::VelocityVerlet);
    let symplectic = scene.auto_params(springcut::Integrator::SymplecticEuler, 0.05).unwrap();
    let verlet = scene.auto_params(springcut::Integrator::VelocityVerlet, 0.05).unwrap();
    assert_eq!((scene.sim.dt, scene.sim.substeps), (verlet.dt, verlet.substeps));
    assert!(
        (verlet.substeps as f64) * 1.14 < symplectic.substeps as f64,
        "{} against {}",
        verlet.substeps,
        symplectic.substeps
    );
}

#[test]
fn spacing_for_picks_the_coarsest_lattice_that_resolves_the_finest_feature() {
    let body = BodyDesc::cuboid([0.9, 0.6, 0.3], 0.3).unwrap();
    let budget = Resolution::within(1_000_000);
    let spacing = |r: Resolution| body.spacing_for(&r).unwrap();
    // By hand: each feature's largest spacing, then the coarsest that divides 0.9, 0.6 and 0.3.
    assert!((spacing(Resolution { blade_width: Some(0.05), ..budget }) - 0.05).abs() < 1e-6);
    assert!((spacing(Resolution { pick_radius: Some(0.04), ..budget }) - 0.075).abs() < 1e-6);
    assert!((spacing(Resolution { min_piece: Some(0.2), ..budget }) - 0.1).abs() < 1e-6);
    // 0.9 / 7 does not divide 0.6: the next division that does is 0.9 / 9.
    assert!((spacing(Resolution { min_piece: Some(0.26), ..budget }) - 0.1).abs() < 1e-6);
    let all = Resolution { blade_width: Some(0.05), pick_radius: Some(0.04), min_piece: Some(0.2), ..budget };
    assert!((spacing(all) - 0.05).abs() < 1e-6);
    // Without features: the coarsest lattice that still has cells.
    assert!((spacing(budget) - 0.3).abs() < 1e-6);
    // The result is a valid lattice within the budget.
    let fitted = BodyDesc { spacing: spacing(all), ..body.clone() };
    assert_eq!(fitted.particle_count().unwrap(), 19 * 13 * 7);
    // Over the budget: the error names the feature that asks for it.
    match body.spacing_for(&Resolution { blade_width: Some(0.05), ..Resolution::within(1000) }) {
        Err(springcut::Error::InvalidField { field, message }) => {
            assert_eq!(field, "resolution.blade_width");
            assert!(message.contains("1729"), "{message}");
        }
        other => panic!("expected a budget error, got {other:?}"),
    }
    match body.spacing_for(&Resolution { pick_radius: Some(-1.0), ..budget }) {
        Err(springcut::Error::InvalidField { field, .. }) => assert_eq!(field, "resolution.pick_radius"),
        other => panic!("expected a field error, got {other:?}"),
    }
}

#[test]
fn a_removed_piece_is_gone_from_the_simulation() {
    let scene = common::scene("cut-demo.toml");
    for mut sim in engines(&scene) {
        let mut blade = scene.blades[0];
        springcut::experiment::sweep_blade(&mut sim, &mut blade, CutMode::Swept, None).unwrap();
        let pieces = sim.pieces().unwrap();
        assert_eq!(pieces.len(), 2, "{}", label(&sim));
        let (gone, kept) = (&pieces[0], &pieces[1]);
        assert_eq!(sim.remove_piece(gone.label).unwrap(), gone.particles.len());
        assert_eq!(sim.piece_count(), 1);
        assert_eq!(sim.pieces().unwrap()[0].particles, kept.particles, "{}: the other piece stays whole", label(&sim));
        let springs = sim.spring_count();
        let before = sim.positions().unwrap();
        sim.step(200).unwrap();
        let after = sim.positions().unwrap();
        for &i in &gone.particles {
            assert_eq!(after[i as usize], before[i as usize], "{}: a removed particle moved", label(&sim));
        }
        assert!(kept.particles.iter().any(|&i| after[i as usize] != before[i as usize]), "the rest still moves");
        assert_eq!(sim.spring_count(), springs);
        assert!(
            sim.pick(&springcut::interaction::Ray::new(Vec3::new(2.2, 0.5, -5.0), Vec3::Z))
                .unwrap()
                .is_none_or(|h| { kept.particles.contains(&h.particle) })
        );
        assert!(matches!(sim.remove_piece(gone.label), Err(springcut::Error::InvalidField { .. })));
    }
}
