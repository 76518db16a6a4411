//! XPBD's volume constraint (issue 27): each lattice cell's ½κV₀(J − 1)² projected as a
//! constraint C = J − 1 of compliance 1/(κV₀) in every sweep, after the links, instead of an
//! explicit force. A nearly incompressible body (ν = 0.45) then steps a whole 1/60 s frame at a
//! time on both engines and settles; the volume is kept as the material says (better than by
//! the links alone); and how soft a few sweeps per step leave a ν = 0.45 cantilever, measured.
//! The GPU against the CPU twin is in `gpu_vs_cpu`; one projection against a hand-computed Δλ
//! in the library (`cpu::xpbd::tests`).

use crate::common::{self, engines};

use glam::{IVec3, Vec3};
use springcut::{
    Backend, BodyDesc, Face, Forces, Integrator, Lattice, Material, Pin, Room, Scene, SimParams, Simulation, Stability,
};

/// A 60 Hz frame: the step a game or the app would like to take.
const FRAME: f32 = 1.0 / 60.0;
/// Young's modulus (Pa) and density (kg/m³): soft silicone.
const E: f32 = 1.0e5;
const RHO: f32 = 1000.0;
const P: f32 = 0.05;

/// A bar of `size` with an elastic material of Poisson's ratio `nu` in a room far from it,
/// XPBD at one frame per step with `iterations` sweeps, gravity, sleeping and contacts off.
fn xpbd_scene(body: BodyDesc, iterations: u32, drag: f32) -> Scene {
    Scene {
        room: Room { min: Vec3::splat(-10.0), max: Vec3::splat(10.0), ..Room::default() },
        forces: Forces { gravity: Vec3::new(0.0, -9.81, 0.0), wind: Vec3::ZERO, drag },
        collision: springcut::Collision { enabled: false, ..springcut::Collision::default() },
        sim: SimParams {
            dt: FRAME,
            substeps: 1,
            integrator: Integrator::Xpbd,
            iterations,
            sleep_speed: 0.0,
            ..SimParams::default()
        },
        ..Scene::new(body)
    }
}

fn max_speed(sim: &Simulation) -> f32 {
    sim.velocities().unwrap().iter().map(|v| v.length()).fold(0.0, f32::max)
}

/// J = det F of every intact cell of a cuboid body (F at the cell's centre from its 12 edges,
/// as `volume_forces` computes it), written out here rather than taken from the crate.
fn cell_jacobians(x: &[Vec3], lattice: &Lattice, p: f32) -> Vec<f32> {
    let d = lattice.dims;
    let mut out = Vec::new();
    for z in 0..d[2] as i32 - 1 {
        for y in 0..d[1] as i32 - 1 {
            for xi in 0..d[0] as i32 - 1 {
                let m = IVec3::new(xi, y, z);
                let at = |a: i32, b: i32, c: i32| x[lattice.index(m + IVec3::new(a, b, c))];
                let mut f = [Vec3::ZERO; 3];
                for (u, v) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    f[0] += at(1, u, v) - at(0, u, v);
                    f[1] += at(u, 1, v) - at(u, 0, v);
                    f[2] += at(u, v, 1) - at(u, v, 0);
                }
                let f = f.map(|c| c / (4.0 * p));
                out.push(f[0].dot(f[1].cross(f[2])));
            }
        }
    }
    out
}

/// A silicone cantilever (ν = 0.45, E = 1.32 MPa; 0.4 × 0.1 × 0.1 m, 9 × 3 × 3 particles, the
/// x = 0 face clamped; Euler–Bernoulli's tip sag qL⁴/(8EI) ≈ 29 mm) at 1/60 s per step with 10
/// sweeps, 56 × symplectic Euler's critical step (0.30 ms; the volume term's own modes, taken
/// explicitly, bounded XPBD before the constraint): it stays finite, sags under gravity, keeps
/// every cell's volume within 5 % and comes to rest within 10 s, on both engines. (10 sweeps
/// leave it soft: measured 91 mm at the tip on 3 particles across; see
/// `xpbd_cantilever_sag_at_few_sweeps`.)
#[test]
fn a_nearly_incompressible_cantilever_steps_a_frame_at_a_time_and_settles() {
    let body = BodyDesc::cuboid([0.4, 0.1, 0.1], P)
        .unwrap()
        .with_material(Material::silicone())
        .with_pin(Pin::Face(Face::MinX));
    // Half the critical damping of the first bending mode, 1.875²·√(EI/ρA)/L² ≈ 23 rad/s.
    let scene = xpbd_scene(body, 10, 23.0);
    let explicit = Stability::of(scene.body(), Integrator::SymplecticEuler).critical_dt;
    eprintln!("symplectic Euler's critical dt {explicit:.3e} s");
    assert!(explicit < FRAME / 20.0, "the explicit limit {explicit} s is far below a frame");
    let xpbd = Stability::with_drag(scene.body(), Integrator::Xpbd, scene.forces.drag);
    assert!(xpbd.critical_seconds > FRAME as f64, "XPBD's only bound is the drag's: {xpbd:?}");
    let lattice = scene.body().lattice().unwrap();
    for mut sim in engines(&scene) {
        let engine = sim.engine_choice().engine;
        let rest = sim.positions().unwrap();
        for second in 0..10 {
            sim.step(60).unwrap();
            let x = sim.positions().unwrap();
            assert!(x.iter().all(|p| p.is_finite() && p.abs().max_element() < 10.0), "{engine:?} at {second} s");
        }
        let before = sim.positions().unwrap();
        sim.step(60).unwrap();
        let x = sim.positions().unwrap();
        let moved = x.iter().zip(&before).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
        let tip: Vec<f32> = (0..x.len())
            .filter(|&i| lattice.coord(i).x == lattice.dims[0] as i32 - 1)
            .map(|i| rest[i].y - x[i].y)
            .collect();
        let sag = tip.iter().sum::<f32>() / tip.len() as f32;
        let speed = max_speed(&sim);
        let volume = cell_jacobians(&x, &lattice, P).into_iter().map(|j| (j - 1.0).abs()).fold(0.0, f32::max);
        eprintln!(
            "{engine:?}: tip sag {sag:.3e} m, moved {moved:.2e} m in the 11th second, speed {speed:.2e} m/s, \
             largest |J − 1| {volume:.2e}"
        );
        assert!(sag > 0.02 && sag < 0.2, "{engine:?}: the tip sags ({sag} m)");
        assert!(speed < 1e-3, "{engine:?}: still moving at {speed} m/s");
        assert!(moved < 1e-5, "{engine:?}: moved {moved} m in the last second");
        assert!(volume < 0.05, "{engine:?}: a cell's volume is off by {volume}");
    }
}

/// The shipped silicone ball (`scenes/mesh-cut.toml`, a mesh body of 2176 particles, ν = 0.45)
/// with XPBD at 1/60 s per step, as a user would switch it: it stays finite, in the room and
/// round (the volume constraint holds its centroid up; the same ball at ν = 1/4, links only,
/// slumps to 0.11 m), and it stays where it landed, on both engines. Before the walls were
/// constraints inside the sweeps (`xpbd_walls`), squashed by its landing it rolled off at about
/// 0.3 m/s (0.22 m in 1 s), its floor particles at about 1 m/s in the wall response. At 10 sweeps
/// it still is not at rest (some particles at 0.3–0.5 m/s, the sweeps unconverged; measured:
/// centroid 0.327–0.331 m, within 10 µm of x = z = 2 m).
#[test]
fn the_shipped_silicone_ball_stays_round_with_xpbd_at_a_frame_per_step() {
    let mut scene = common::scene("mesh-cut.toml");
    assert!(scene.body().material.as_elastic().is_some_and(|e| e.poisson_ratio > 0.25), "a volume term");
    scene.sim.integrator = Integrator::Xpbd;
    scene.sim.auto_accuracy = None;
    scene.sim.dt = FRAME;
    scene.sim.substeps = 1;
    scene.sim.iterations = 10;
    let (lo, hi) = (scene.room.min, scene.room.max);
    for mut sim in engines(&scene) {
        let engine = sim.engine_choice().engine;
        let start = sim.centroid().unwrap();
        for _ in 0..6 {
            sim.step(30).unwrap(); // 3 s in all
            let x = sim.positions().unwrap();
            assert!(x.iter().all(|p| p.is_finite() && p.cmpge(lo).all() && p.cmple(hi).all()), "{engine:?}");
            let (centroid, speed) = (sim.centroid().unwrap(), max_speed(&sim));
            eprintln!("{engine:?}: centroid {start} -> {centroid}, largest speed {speed:.2} m/s");
            assert!(centroid.y > 0.3, "{engine:?}: the ball keeps its shape (centroid at {} m)", centroid.y);
            let drift = (centroid - start).with_y(0.0).length();
            assert!(drift < 0.01, "{engine:?}: the ball rolled {drift} m");
            assert!(speed < 3.0, "{engine:?}: a particle at {speed} m/s");
        }
    }
}

/// A ν = 0.45 cube pinned by its bottom face and squeezed by its own weight at 5 g keeps its
/// volume as the material says: its cells' mean |J − 1| is a fraction of that of the same
/// links without the volume term (ν = 1/4 with the same shear modulus μ = E/(2(1 + ν))). Linear
/// elasticity puts the ratio at (1 − 2ν)/E over (1 − 2ν′)/E′ = 0.1 / (0.5·2.9/2.5) ≈ 0.17
/// (measured: 0.0071 against 0.039, 0.18; the same at 1 ms steps).
#[test]
fn the_volume_constraint_keeps_a_squeezed_cube_closer_to_its_volume() {
    let squeezed = |nu: f32, e: f32| -> f32 {
        let body = BodyDesc::cuboid([0.2; 3], P)
            .unwrap()
            .with_origin(Vec3::splat(-0.1))
            .with_material(Material::elastic(e, nu, RHO).with_viscosity(5.0))
            .with_pin(Pin::Face(Face::MinY));
        let mut scene = xpbd_scene(body, 20, 20.0);
        scene.forces.gravity = Vec3::new(0.0, -5.0 * 9.81, 0.0);
        let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        sim.step(180).unwrap(); // 3 s: at rest
        assert!(max_speed(&sim) < 1e-3, "ν = {nu}: at rest");
        let lattice = scene.body().lattice().unwrap();
        let j = cell_jacobians(&sim.positions().unwrap(), &lattice, P);
        j.iter().map(|j| (j - 1.0).abs()).sum::<f32>() / j.len() as f32
    };
    let with = squeezed(0.45, E);
    let without = squeezed(0.25, E * 2.5 / 2.9);
    eprintln!("mean |J − 1|: {with:.3e} with the volume constraint (ν = 0.45), {without:.3e} without (ν = 1/4)");
    assert!(without > 0.01, "the cube is squeezed ({without})");
    assert!(with < 0.3 * without, "the volume constraint keeps the volume: {with} vs {without}");
}

/// How soft XPBD is at few sweeps: the ν = 0.45 cantilever of docs/validation.md (4 across,
/// tip deflection 10⁻³ L by the closed form) at 1/60 s per step, settled, for 5, 10, 20 and 40
/// sweeps per step. Printed, not asserted; the figures are in docs/physics.md (the 1/60 s step
/// and the sweeps are the solver's error; symplectic Euler at its small step on the same lattice
/// gives 943 µm, docs/validation.md).
#[cfg(feature = "study")]
#[test]
#[ignore = "a measurement (about 7 minutes on 2 cores): cargo test --test suite xpbd_volume::xpbd_cantilever_sag -- --ignored --nocapture"]
fn xpbd_cantilever_sag_at_few_sweeps() {
    use springcut_cli::study::elasticity::{Case, DENSITY, WIDTH, YOUNGS_MODULUS, scene, theory};
    let base = scene(Case::Cantilever, 0.45, 4).unwrap();
    let g = -base.forces.gravity.y as f64;
    let (tip_theory, _) = theory::cantilever_deflection(
        DENSITY as f64,
        g,
        Case::Cantilever.length() as f64,
        WIDTH as f64,
        YOUNGS_MODULUS as f64,
        0.45,
    );
    // The first bending mode's period (the scene's drag is 2ω₁), over which a settled tip
    // changes by under 10⁻⁵ of itself.
    let omega = base.forces.drag / 2.0;
    let period = (2.0 * std::f32::consts::PI / omega / FRAME).ceil() as u64;
    let lattice = base.body().lattice().unwrap();
    let end = lattice.dims[0] as i32 - 1;
    let tip_of = |x: &[Vec3], rest: &[Vec3]| -> f64 {
        // Area weights over the end face: 1 inside, 1/2 on an edge, 1/4 at a corner.
        let (mut sum, mut weight) = (0.0f64, 0.0f64);
        for i in (0..x.len()).filter(|&i| lattice.coord(i).x == end) {
            let c = lattice.coord(i);
            let w: f64 = [c.y, c.z]
                .iter()
                .zip([lattice.dims[1], lattice.dims[2]])
                .map(|(&v, n)| if v == 0 || v == n as i32 - 1 { 0.5 } else { 1.0 })
                .product();
            sum += w * (rest[i].y - x[i].y) as f64;
            weight += w;
        }
        sum / weight
    };
    for iterations in [5u32, 10, 20, 40] {
        let mut scene = base.clone();
        scene.sim = SimParams { dt: FRAME, substeps: 1, integrator: Integrator::Xpbd, iterations, ..scene.sim };
        let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        let rest = sim.positions().unwrap();
        let (mut last, mut tip, mut steps, mut settled) = (f64::NAN, 0.0, 0, false);
        for _ in 0..30 {
            sim.step(period).unwrap();
            steps += period;
            tip = tip_of(&sim.positions().unwrap(), &rest);
            settled = (tip - last).abs() <= 1e-5 * tip.abs();
            if settled {
                break;
            }
            last = tip;
        }
        let how = if settled { "settled" } else { "still changing (30 periods)" };
        println!(
            "XPBD, {iterations:2} sweeps, dt 1/60 s: tip deflection {:.2} µm vs {:.2} µm closed form ({:+.1} %), \
             {how} after {steps} steps",
            tip * 1e6,
            tip_theory * 1e6,
            100.0 * (tip / tip_theory - 1.0)
        );
    }
}
