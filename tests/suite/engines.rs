//! Engine selection, the caller's device, the divergence watchdog, pins and user forces, on
//! both engines.

use crate::common;

use glam::Vec3;
use springcut::{
    Backend, BodyDesc, EngineKind, Error, Face, Forces, Integrator, Lattice, Mass, Material, Pin, Scene, SimParams,
    Simulation, Stiffness,
};

fn cube_drop() -> Scene {
    common::scene("cube-drop.toml")
}

#[test]
fn auto_prefers_the_cpu_engine_over_a_software_adapter_and_says_why() {
    let ctx = require_gpu!();
    let sim = Simulation::new(&cube_drop(), Backend::Auto).unwrap();
    let choice = sim.engine_choice();
    if ctx.is_software() && std::env::var("WGPU_ADAPTER_NAME").is_err() {
        assert_eq!(choice.engine, EngineKind::Cpu, "{}", choice.reason);
        assert!(choice.reason.contains("software") && choice.reason.contains(&ctx.info.name), "{}", choice.reason);
        assert!(sim.adapter_info().is_some_and(|a| a.software));
    } else {
        assert_eq!(choice.engine, EngineKind::Gpu, "{}", choice.reason);
    }
}

#[test]
fn gpu_backend_takes_any_adapter_and_reports_it() {
    require_gpu!();
    let sim = Simulation::new(&cube_drop(), Backend::Gpu).unwrap();
    assert_eq!(sim.engine_choice().engine, EngineKind::Gpu);
    assert!(!sim.adapter_info().unwrap().name.is_empty());
}

#[test]
fn runs_on_the_callers_device() {
    let ctx = require_gpu!();
    let name = ctx.info.name.clone();
    let mut sim = Simulation::with_device(&cube_drop(), ctx.device, ctx.queue, ctx.info).unwrap();
    assert_eq!(sim.adapter_info().unwrap().name, name);
    sim.step(10).unwrap();
    assert!(sim.centroid().unwrap().y < 0.95);
}

#[test]
fn counts_and_energies_of_the_shipped_cube() {
    let sim = Simulation::new(&cube_drop(), Backend::Cpu).unwrap();
    assert_eq!(sim.particle_count(), 1000);
    assert_eq!(sim.spring_count() as u64, Lattice::full_cube_spring_count(10));
    let e = sim.energy().unwrap();
    // Centroid at y = 0.5 + 0.45: m·|g|·y summed is 1000 · 9.81 · 0.95.
    assert!((e.gravity - 1000.0 * 9.81 * 0.95).abs() < 1e-2, "{}", e.gravity);
    assert_eq!(e.kinetic, 0.0);
    assert!(e.elastic < 1e-6, "the lattice starts at rest length: {}", e.elastic);
}

fn too_large_dt() -> Scene {
    let mut scene = cube_drop();
    scene.sim.dt = 5e-3; // ten times the scene's, five times seed Verlet's bound 2c/k
    scene
}

#[test]
fn divergence_is_an_error_with_the_step_and_a_safe_dt() {
    let scene = too_large_dt();
    let mut steps_seen = Vec::new();
    let mut sims = vec![Simulation::new(&scene, Backend::Cpu).unwrap()];
    if let Some(ctx) = common::gpu() {
        sims.push(Simulation::builder().context(ctx).build(&scene).unwrap());
    }
    for mut sim in sims {
        let err = sim.step(2000).unwrap_err();
        let Error::Diverged { step, dt, suggested_dt, reason } = &err else { panic!("expected Diverged, got {err}") };
        assert!(*step > 0 && *step <= 2000, "{err}");
        assert_eq!(*dt, 5e-3);
        assert!(*suggested_dt < 1e-3 && *suggested_dt > 0.0, "{err}");
        assert!(!reason.is_empty());
        steps_seen.push(*step);
        // The error sticks: the state is garbage now.
        assert!(matches!(sim.step(1), Err(Error::Diverged { .. })));
        // And the suggestion works.
        let mut fixed = scene.clone();
        fixed.sim.dt = *suggested_dt;
        let mut sim = Simulation::new(&fixed, Backend::Cpu).unwrap();
        sim.step((0.5 / *suggested_dt) as u64).unwrap();
    }
    // Both engines see the state go bad at the same step.
    assert!(steps_seen.windows(2).all(|w| w[0] == w[1]), "{steps_seen:?}");
}

#[test]
fn a_single_step_of_a_huge_dt_is_caught_before_nan_escapes() {
    let mut scene = cube_drop();
    scene.sim.dt = 1.0;
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    // At 1 s per step the springs (ω·dt ≈ 900) blow up within a few steps of touching the
    // floor; no step may hand back a non-finite state as a success.
    for _ in 0..50 {
        match sim.step(1) {
            Ok(()) => {
                assert!(
                    sim.positions().unwrap().iter().all(|p| p.is_finite()),
                    "NaN escaped at step {}",
                    sim.steps_taken()
                )
            }
            Err(Error::Diverged { step, .. }) => {
                assert!(step <= 10, "caught only at step {step}");
                return;
            }
            Err(e) => panic!("{e}"),
        }
    }
    panic!("50 steps of 1 s did not diverge");
}

fn hanging_slab(integrator: Integrator) -> Scene {
    let body = BodyDesc::cuboid([0.5, 0.3, 0.5], 0.1)
        .unwrap()
        .with_origin(Vec3::new(1.75, 2.0, 1.75))
        .with_pin(Pin::Face(Face::MaxY));
    Scene { sim: SimParams { integrator, ..SimParams::default() }, ..Scene::new(body) }
}

#[test]
fn pinned_particles_hold_still_and_the_rest_hangs_below() {
    for integrator in Integrator::ALL {
        let scene = hanging_slab(integrator);
        let lattice = scene.body().lattice().unwrap();
        let mut sims = vec![Simulation::new(&scene, Backend::Cpu).unwrap()];
        if let Some(ctx) = common::gpu() {
            sims.push(Simulation::builder().context(ctx).build(&scene).unwrap());
        }
        for mut sim in sims {
            let start = sim.positions().unwrap();
            sim.step(2000).unwrap();
            let end = sim.positions().unwrap();
            for i in 0..lattice.len() {
                if lattice.coord(i).y == 3 {
                    assert_eq!(start[i], end[i], "pinned particle {i} moved");
                } else {
                    assert!(end[i].y < start[i].y, "particle {i} did not sag");
                }
            }
        }
    }
}

#[test]
fn a_user_force_accelerates_the_centroid_by_f_over_m() {
    // Springs are internal: they cancel pairwise, so the centroid of a free body under one
    // external force F follows ½·(F/M)·t² whatever the body does inside.
    // 64 particles of 1 kg in the lattice form, so the centroid is the centre of mass (a
    // physical material weighs its boundary particles less).
    let springs = Material::custom(Stiffness { structural: 2e4, shear: 2e4, bend: 1e4 }, 10.0);
    let body = BodyDesc::cuboid([0.3, 0.3, 0.3], 0.1)
        .unwrap()
        .with_material(springs)
        .with_mass(Mass::PerParticle(1.0))
        .with_origin(Vec3::new(1.0, 1.0, 1.0));
    let scene = Scene {
        forces: Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 },
        sim: SimParams {
            dt: 5e-4,
            substeps: 1,
            integrator: Integrator::SeedVerlet,
            iterations: 1,
            ..SimParams::default()
        },
        ..Scene::new(body)
    };
    let force = Vec3::new(64.0, 0.0, -32.0); // on a 64 kg body: 1 and −0.5 m/s²
    let mut sims = vec![Simulation::new(&scene, Backend::Cpu).unwrap()];
    if let Some(ctx) = common::gpu() {
        sims.push(Simulation::builder().context(ctx).build(&scene).unwrap());
    }
    let mut finals = Vec::new();
    for mut sim in sims {
        let c0 = sim.centroid().unwrap();
        sim.set_external_force(0, force).unwrap();
        sim.step(1000).unwrap();
        let t = sim.time() as f32;
        let expected = c0 + 0.5 * force / 64.0 * t * t;
        let c = sim.centroid().unwrap();
        assert!(c.distance(expected) < 1e-4, "{:?}: centroid {c}, expected {expected}", sim.engine_choice().engine);
        // Released, the body coasts at a constant centroid velocity.
        sim.clear_external_forces();
        let v = sim.velocities().unwrap().iter().sum::<Vec3>() / 64.0;
        sim.step(1000).unwrap();
        let coast = sim.centroid().unwrap() - c;
        assert!(coast.distance(v * 0.5) < 1e-4, "coasting {coast} vs {}", v * 0.5);
        finals.push(sim.positions().unwrap());
    }
    if finals.len() == 2 {
        let d = finals[0].iter().zip(&finals[1]).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
        assert!(d < 1e-4, "CPU and GPU differ by {d} m under a user force");
    }
}

/// A simulation moved to the other engine mid-run carries its whole state: positions,
/// velocities, the cut and its pieces, a user force and the step count, bit for bit; and then
/// moves as the engine it came from would have (the GPU-vs-CPU tolerance), and back again.
#[test]
fn switching_engines_mid_run_carries_the_state_over() {
    let ctx = require_gpu!();
    let scene = common::scene("cut-demo.toml");
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let mut twin = Simulation::new(&scene, Backend::Cpu).unwrap();
    for s in [&mut sim, &mut twin] {
        s.step(40).unwrap();
        let mut blade = scene.blades[0];
        springcut::experiment::sweep_blade(s, &mut blade, springcut::CutMode::Swept, None).unwrap();
        s.set_external_force(3, Vec3::new(0.0, 2.0, 0.0)).unwrap();
        s.step(20).unwrap();
    }
    assert!(sim.piece_count() >= 2, "the demo's blade cuts the body apart");
    let before = (sim.positions().unwrap(), sim.velocities().unwrap(), sim.piece_labels().unwrap());
    let (masks, steps, pieces) = (sim.alive_masks().to_vec(), sim.steps_taken(), sim.piece_count());

    sim.switch_engine(Simulation::builder().context(ctx)).unwrap();
    assert_eq!(sim.engine_choice().engine, EngineKind::Gpu, "{}", sim.engine_choice().reason);
    assert_eq!(sim.positions().unwrap(), before.0);
    assert_eq!(sim.velocities().unwrap(), before.1);
    assert_eq!(sim.piece_labels().unwrap(), before.2);
    assert_eq!(sim.alive_masks(), masks);
    assert_eq!((sim.steps_taken(), sim.piece_count()), (steps, pieces));

    sim.step(200).unwrap();
    twin.step(200).unwrap();
    let d =
        sim.positions().unwrap().iter().zip(twin.positions().unwrap()).map(|(a, b)| a.distance(b)).fold(0.0, f32::max);
    assert!(d < 1e-4, "after the switch the GPU engine is {d} m from the CPU engine that stayed");

    let on_gpu = sim.positions().unwrap();
    sim.switch_engine(Simulation::builder().backend(Backend::Cpu)).unwrap();
    assert_eq!(sim.engine_choice().engine, EngineKind::Cpu);
    assert_eq!(sim.positions().unwrap(), on_gpu);
    assert_eq!(sim.piece_labels().unwrap(), before.2, "no cut happened since");
}
