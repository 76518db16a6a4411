//! Physics against independent expectations: analytic motion, the spring period, and a
//! dropped cube that must stay in the room, lose energy and come to rest. Each runs on the
//! CPU engine and on the GPU.

use crate::common;

use common::engines;

use glam::Vec3;
use springcut::{Backend, BodyDesc, Forces, Integrator, Material, Room, Scene, SimParams, Simulation, Stiffness};

fn label(sim: &Simulation) -> String {
    format!("{:?} {}", sim.engine_choice().engine, sim.sim_params().integrator)
}

fn free_particle(integrator: Integrator, v0: Vec3) -> Scene {
    // Near the origin, so that f32 rounding of the coordinates stays small.
    // One particle: a volume-less body, so the lattice form (an elastic material needs a volume).
    let lattice = Material::custom(Stiffness { structural: 2.0e4, shear: 2.0e4, bend: 1.0e4 }, 10.0);
    let body =
        BodyDesc::cuboid([0.0; 3], 0.1).unwrap().with_material(lattice).with_origin(Vec3::ZERO).with_velocity(v0);
    Scene {
        room: Room { min: Vec3::splat(-100.0), max: Vec3::splat(100.0), ..Room::default() },
        forces: Forces { gravity: Vec3::new(0.0, -9.81, 0.0), wind: Vec3::ZERO, drag: 0.0 },
        sim: SimParams { dt: 4e-3, substeps: 1, integrator, iterations: 1, ..SimParams::default() },
        ..Scene::new(body)
    }
}

#[test]
fn free_particle_follows_the_parabola_exactly_with_seed_verlet() {
    let v0 = Vec3::new(3.0, 4.0, -2.0);
    let scene = free_particle(Integrator::SeedVerlet, v0);
    let g = scene.forces.gravity.as_dvec3();
    let x0 = scene.body().origin.as_dvec3();
    for mut sim in engines(&scene) {
        for _ in 0..5 {
            sim.step(50).unwrap();
            let t = sim.time();
            let expected = x0 + v0.as_dvec3() * t + 0.5 * g * t * t;
            let err = (sim.positions().unwrap()[0].as_dvec3() - expected).length();
            // Exact in exact arithmetic; what is left is f32 rounding, at most an ulp of a
            // coordinate (< 8 m here, ulp < 1e-6) per step. A first-order scheme would be off by
            // ½·g·t·h ≈ 2 cm at t = 1 s.
            let rounding = sim.steps_taken() as f64 * 1e-6;
            assert!(err < rounding, "{}: t = {t}: error {err} m", label(&sim));
            let v_err = (sim.velocities().unwrap()[0].as_dvec3() - (v0.as_dvec3() + g * t)).length();
            assert!(v_err < 5e-5, "{}: velocity error {v_err}", label(&sim));
        }
    }
}

#[test]
fn free_particle_with_symplectic_euler_matches_its_closed_form() {
    // v_n = v0 + n·h·g, x_n = x0 + n·h·v0 + h²·g·n(n+1)/2: first order, ahead by ½·g·t·h.
    let v0 = Vec3::new(1.0, 2.0, 0.5);
    let scene = free_particle(Integrator::SymplecticEuler, v0);
    let (h, g, x0) = (scene.sim.dt as f64, scene.forces.gravity.as_dvec3(), scene.body().origin.as_dvec3());
    for mut sim in engines(&scene) {
        let n = 250u64;
        sim.step(n).unwrap();
        let nf = n as f64;
        let expected = x0 + nf * h * v0.as_dvec3() + h * h * g * nf * (nf + 1.0) / 2.0;
        let err = (sim.positions().unwrap()[0].as_dvec3() - expected).length();
        assert!(err < nf * 1e-6, "{}: error {err} m", label(&sim));
        // ...and that closed form is not the exact parabola: the first-order error is there.
        let t = nf * h;
        let parabola = x0 + v0.as_dvec3() * t + 0.5 * g * t * t;
        assert!((sim.positions().unwrap()[0].as_dvec3() - parabola).length() > 0.5 * 0.5 * 9.81 * t * h);
    }
}

/// Two 1 kg particles joined by one structural spring of 100 N/m, stretched by 10%.
fn two_particle_spring(integrator: Integrator, damping: f32) -> Scene {
    let stiffness = Stiffness { structural: 100.0, shear: 0.0, bend: 0.0 };
    let body = BodyDesc::cuboid([0.1, 0.0, 0.0], 0.1)
        .unwrap()
        .with_origin(Vec3::new(1.9, 2.0, 2.0))
        .with_material(Material::custom(stiffness, damping));
    Scene {
        forces: Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 },
        sim: SimParams { dt: 1e-3, substeps: 1, integrator, iterations: 1, ..SimParams::default() },
        ..Scene::new(body)
    }
}

/// Upward zero crossings of the stretch, interpolated linearly, over `steps` steps.
fn stretch_crossings(sim: &mut Simulation, steps: u32) -> Vec<f64> {
    let dt = sim.sim_params().dt as f64;
    let stretch = |sim: &Simulation| {
        let p = sim.positions().unwrap();
        (p[1] - p[0]).length() as f64 - 0.1
    };
    let mut crossings = Vec::new();
    let mut prev = stretch(sim);
    for n in 1..=steps {
        sim.step(1).unwrap();
        let s = stretch(sim);
        if prev < 0.0 && s >= 0.0 {
            crossings.push((n as f64 - 1.0 + prev / (prev - s)) * dt);
        }
        prev = s;
    }
    crossings
}

fn stretch_by_ten_percent(sim: &mut Simulation) {
    let mut p = sim.positions().unwrap();
    p[0].x -= 0.005;
    p[1].x += 0.005;
    sim.set_positions(&p).unwrap();
}

#[test]
fn two_particle_spring_oscillates_with_the_analytic_period() {
    // Reduced mass m/2: ω = √(2k/m), T = 2π/ω ≈ 0.4443 s.
    let period = 2.0 * std::f64::consts::PI / (2.0f64 * 100.0).sqrt();
    for integrator in Integrator::ALL {
        for mut sim in engines(&two_particle_spring(integrator, 0.0)) {
            stretch_by_ten_percent(&mut sim);
            let c = stretch_crossings(&mut sim, 2000);
            assert!(c.len() >= 4, "{}: only {} crossings", label(&sim), c.len());
            let measured = (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64;
            let rel = (measured - period).abs() / period;
            assert!(rel < 0.01, "{}: period {measured} s vs {period} s ({:.3}%)", label(&sim), rel * 100.0);
        }
    }
}

#[test]
fn damped_spring_loses_amplitude_at_the_analytic_rate() {
    // Relative coordinate: μ·s'' = −k·s − c·s' with μ = m/2, so the envelope decays as
    // exp(−(c/m)·t): c = 1 N·s/m, m = 1 kg gives e^(−t).
    let scene = two_particle_spring(Integrator::SymplecticEuler, 1.0);
    for mut sim in engines(&scene) {
        stretch_by_ten_percent(&mut sim);
        let energy0 = sim.energy().unwrap().total();
        sim.step(1000).unwrap(); // 1 s
        // Energy ∝ amplitude², so it decays as e^(−2t) when averaged over a period; at one
        // instant it lies between the kinetic and elastic extremes of that envelope.
        let ratio = sim.energy().unwrap().total() / energy0;
        let envelope = (-2.0f64).exp();
        assert!(
            ratio < envelope * 1.25 && ratio > envelope * 0.75,
            "{}: energy ratio {ratio} vs {envelope}",
            label(&sim)
        );
    }
}

fn cube_drop(integrator: Integrator) -> Scene {
    let mut scene = common::scene("cube-drop.toml");
    scene.sim.integrator = integrator;
    // The scene's dt is exactly explicit Euler's limit c/k on this material: halve it.
    if integrator == Integrator::ExplicitEuler {
        scene.sim.dt *= 0.5;
    }
    scene
}

#[test]
fn dropped_cube_stays_in_the_room_and_never_gains_energy() {
    // Not explicit Euler: its position lags the velocity it has already gained, so even free
    // fall gains energy (½·m·g²·dt per second); that is the method, documented on it. Not
    // XPBD: with one unconverged sweep per step the springs' stretch (and so the elastic
    // energy counted here) can rise a little as the cube lands (1.4 J of 9.3 kJ); it is
    // bounded, see `tests/suite/integrators.rs`.
    let checked = [Integrator::SeedVerlet, Integrator::SymplecticEuler, Integrator::VelocityVerlet];
    for integrator in checked {
        let scene = cube_drop(integrator);
        let (lo, hi) = (scene.room.min, scene.room.max);
        for mut sim in engines(&scene) {
            let start = sim.energy().unwrap().total();
            let mut peak = f64::MIN;
            // Through the fall, the bounce and the settling: every 5th step on the CPU, every
            // 50th on the GPU (each look is a readback).
            let every = if sim.engine_choice().engine == springcut::EngineKind::Cpu { 5 } else { 50 };
            for _ in 0..(3000 / every) {
                sim.step(every).unwrap();
                for p in sim.positions().unwrap() {
                    assert!(p.cmpge(lo).all() && p.cmple(hi).all(), "{}: particle at {p} left the room", label(&sim));
                }
                peak = peak.max(sim.energy().unwrap().total());
            }
            // The floor of f32 rounding: every particle's height is known to an ulp.
            let rounding = sim.particle_count() as f64 * 9.81 * (f32::EPSILON as f64 * hi.y as f64);
            assert!(peak <= start + rounding, "{}: energy rose to {peak} J from {start} J", label(&sim));
        }
    }
}

#[test]
fn dropped_cube_comes_to_rest_on_the_floor() {
    // Impulse walls leave the floor layer a velocity jitter of about |a|·dt between steps (it
    // is pushed into the floor by one step of acceleration, then reflected); "at rest" is
    // therefore judged by displacement over a window, as one would see it. Seed Verlet damps
    // every elastic mode at only half the physical rate (its determinant is
    // 1 − ω²·h·(c/k − h/2) instead of 1 − ω²·h·c/k), so it needs the longer settling time.
    for (integrator, seconds) in [(Integrator::SymplecticEuler, 10.0), (Integrator::SeedVerlet, 24.0)] {
        let scene = cube_drop(integrator);
        let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        sim.step((seconds / scene.sim.dt as f64) as u64).unwrap();
        let before = sim.positions().unwrap();
        sim.step(400).unwrap(); // 0.2 s
        let after = sim.positions().unwrap();
        let moved = before.iter().zip(&after).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
        assert!(moved / 0.2 < 2e-3, "{integrator}: still moving at {} m/s after {seconds} s", moved / 0.2);
        let lowest = after.iter().map(|p| p.y).fold(f32::MAX, f32::min);
        assert!(lowest.abs() < 1e-3, "{integrator}: rests at y = {lowest}, not on the floor");
        // Resting on the floor, the centroid sits near half the height, less the sag.
        let c = sim.centroid().unwrap();
        assert!(c.y > 0.40 && c.y < 0.45, "{integrator}: centroid {c}");
        assert!((c.x - 2.0).abs() < 1e-3 && (c.z - 2.0).abs() < 1e-3, "{integrator}: drifted to {c}");
    }
}

/// A 1D chain carries a long wave at a·√(k/m): a smooth displacement pulse (σ = 10 spacings,
/// so that the lattice's dispersion is small) splits in two, and the right-moving pulse's
/// centre moves between t = 1 s and 2 s at 0.1·√1000 = 3.162 m/s within 1 %.
#[test]
fn a_chain_carries_waves_at_its_sound_speed() {
    let (a, k) = (0.1f32, 1000.0f32);
    let stiffness = Stiffness { structural: k, shear: 0.0, bend: 0.0 };
    let body = BodyDesc::cuboid([20.0, 0.0, 0.0], a)
        .unwrap()
        .with_origin(Vec3::new(1.0, 1.0, 1.0))
        .with_material(Material::custom(stiffness, 0.0));
    let scene = Scene {
        room: Room { min: Vec3::ZERO, max: Vec3::new(22.0, 2.0, 2.0), ..Room::default() },
        forces: Forces { gravity: Vec3::ZERO, wind: Vec3::ZERO, drag: 0.0 },
        // The pulse is 1 cm high and its particles slower than the default sleep speed once it
        // has split: sleeping would freeze the chain.
        sim: SimParams {
            dt: 1e-3,
            substeps: 1,
            integrator: Integrator::SymplecticEuler,
            sleep_speed: 0.0,
            ..SimParams::default()
        },
        ..Scene::new(body)
    };
    let expected = (a * (k / 1.0).sqrt()) as f64;
    for mut sim in engines(&scene) {
        let rest = sim.positions().unwrap();
        let centre = 11.0f32;
        let displaced: Vec<Vec3> =
            rest.iter().map(|p| *p + Vec3::X * 0.01 * (-((p.x - centre) / (10.0 * a)).powi(2) / 2.0).exp()).collect();
        sim.set_positions(&displaced).unwrap();
        // The right-moving pulse's centre: the displacement-weighted mean position right of the
        // centre (robust where a three-point peak fit drowns in f32 rounding of ~15 m coordinates).
        let peak = |sim: &Simulation| {
            let p = sim.positions().unwrap();
            let (mut w, mut wx) = (0.0f64, 0.0f64);
            for (x, r) in p.iter().zip(&rest).filter(|(_, r)| r.x > centre) {
                let u = (x.x - r.x) as f64;
                w += u;
                wx += u * r.x as f64;
            }
            wx / w
        };
        sim.step(1000).unwrap();
        let x1 = peak(&sim);
        sim.step(1000).unwrap();
        let x2 = peak(&sim);
        let speed = x2 - x1;
        assert!((speed - expected).abs() < 0.01 * expected, "{}: {speed} m/s vs {expected}", label(&sim));
    }
}
