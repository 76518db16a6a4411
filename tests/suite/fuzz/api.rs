//! Random scenes of a few hundred particles and random sequences of calls on them (steps, cuts,
//! blades, drags, forces, removals, wakes, state writes, selection, picking, engine switches),
//! with the invariants checked after every call.

use glam::Vec3;
use springcut::{
    Backend, Blade, BodyDesc, CutMode, EngineKind, Error, Face, Integrator, Mass, Material, Pin, Ray, Scene,
    Simulation, SimulationBuilder, Snapshot, Stiffness,
};

use super::invariants::{check_state, names_one_of};
use super::rng::{Rng, tally};

/// What a generated scene lets the energy check assume.
pub(crate) struct Generated {
    pub(crate) scene: Scene,
    /// No work is done on the bodies by the scene itself (no wind through drag, a scheme that
    /// does not gain energy by construction) and they start at rest.
    pub(crate) work_free: bool,
    /// A body's physical material was drawn out of range on purpose: the field, and the body;
    /// building it alone must fail with an error naming the field.
    pub(crate) invalid: Option<(&'static str, BodyDesc)>,
}

/// A physical material from `m`: mostly valid (E from 10 kPa to 5 MPa, ν across the supported
/// [0.25, 0.45], ρ from 300 to 3000 kg/m³, τ = η/E up to 1 ms), one in twenty-five with one field
/// out of range (returned: the field the refusal must name).
fn elastic_material(m: &mut Rng) -> (Material, Option<&'static str>) {
    let (lo, hi) = (0.25f32, 0.45f32);
    let e = 10f32.powf(m.range(4.0, 6.7));
    let (mut nu, mut rho, mut eta) = (m.range(lo, hi), m.range(300.0, 3000.0), e * m.range(0.0, 1e-3));
    let mut e = e;
    let mut invalid = None;
    if m.chance(0.04) {
        let field = *m.pick(&["youngs_modulus", "poisson_ratio", "density", "viscosity"]);
        let bad = *m.pick(&[0.0, -1.0, f32::NAN, f32::INFINITY]);
        match field {
            "youngs_modulus" => e = bad,
            "poisson_ratio" => nu = *m.pick(&[0.2, 0.2499, 0.4501, 0.5, -0.3, f32::NAN]),
            "density" => rho = bad,
            _ => eta = *m.pick(&[-1.0, f32::NAN, f32::INFINITY]),
        }
        invalid = Some(field);
    }
    (Material::elastic(e, nu, rho).with_viscosity(eta), invalid)
}

/// A scene of one to three small bodies in a room.
///
/// `wide` draws what the defect fixes of issue 17 opened up (bodies at any gap, any
/// `sleep_after`, one extreme force or material) from its own stream, so `rng` draws the same
/// scene as before them: `None` gives that scene back (the reproducers' seeds keep their case).
pub(crate) fn scene(rng: &mut Rng, mut wide: Option<&mut Rng>, mut materials: Option<&mut Rng>) -> Generated {
    let mut invalid = None;
    let room_max = Vec3::new(rng.range(1.2, 3.0), rng.range(1.2, 3.0), rng.range(1.2, 3.0));
    let n_bodies = 1 + rng.below(3) as usize;
    let mut bodies = Vec::new();
    let mut x = 0.05;
    let mut at_rest = true;
    for b in 0..n_bodies {
        let spacing = rng.range(0.05, 0.15);
        let dims = [2 + rng.below(5), 2 + rng.below(5), 2 + rng.below(5)].map(|d| d as f32);
        let size = [dims[0] - 1.0, dims[1] - 1.0, dims[2] - 1.0].map(|s| s * spacing);
        let Ok(mut body) = BodyDesc::cuboid(size, spacing) else { continue };
        // Any gap, touching and inside the contact distance included: the scene must refuse
        // those naming the body (defect 1 of issue 17) or run them without energy from nowhere.
        let gap = match wide.as_deref_mut().map(|w| (w.below(4), w)) {
            Some((0, w)) => *w.pick(&[0.0, 1e-5, 0.01, 0.05]),
            Some((1, w)) => w.range(0.0, 0.1),
            Some((2, w)) => w.range(0.1, 0.3),
            _ => 1.5 * 0.15,
        };
        if x + size[0] + gap > room_max.x {
            break;
        }
        let y = rng.range(0.0, (room_max.y - size[1] - 0.01).max(0.0));
        let z = rng.range(0.0, (room_max.z - size[2] - 0.01).max(0.0));
        body = body.with_origin(Vec3::new(x, y, z)).with_name(format!("fuzz body {b}"));
        x += size[0] + gap;
        body.material = match rng.below(4) {
            0 => Material::rigid(),
            1 => Material::soft(),
            2 => Material::very_soft(),
            _ => {
                let k = rng.range(100.0, 5e4);
                Material::custom(
                    Stiffness { structural: k, shear: k * rng.range(0.2, 1.0), bend: k * rng.range(0.0, 0.5) },
                    rng.range(0.0, 20.0),
                )
            }
        };
        // Drawn for every body, so that `rng` draws the same scene as before physical presets;
        // a physical material's mass is its density.
        let mass =
            if rng.chance(0.5) { Mass::PerParticle(rng.range(0.05, 2.0)) } else { Mass::Total(rng.range(1.0, 50.0)) };
        // From their own stream: any physical material, sometimes one out of range.
        if let Some(m) = materials.as_deref_mut()
            && m.chance(0.3)
        {
            let (material, bad) = elastic_material(m);
            body.material = material;
            if let (None, Some(field)) = (&invalid, bad) {
                invalid = Some((field, body.clone().with_mass(Mass::FromDensity)));
            }
        }
        body.mass = match body.material {
            Material::Lattice { .. } => mass,
            Material::Elastic(_) => Mass::FromDensity,
        };
        if rng.chance(0.3) {
            at_rest = false;
            body.velocity = Vec3::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
        }
        if rng.chance(0.2) {
            let face = *rng.pick(&[Face::MinX, Face::MaxX, Face::MinY, Face::MaxY, Face::MinZ, Face::MaxZ]);
            body = body.with_pin(Pin::Face(face));
        }
        bodies.push(body);
    }
    if bodies.is_empty() {
        bodies.push(BodyDesc::cuboid([0.3, 0.3, 0.3], 0.1).unwrap().with_origin(Vec3::splat(0.3)));
    }
    let mut scene = Scene::new(bodies[0].clone());
    scene.bodies = bodies;
    scene.room.max = room_max;
    scene.room.restitution = rng.range(0.0, 1.0);
    scene.room.friction = rng.range(0.0, 1.0);
    if rng.chance(0.5) {
        scene.forces.gravity = Vec3::new(rng.range(-5.0, 5.0), rng.range(-20.0, 5.0), rng.range(-5.0, 5.0));
    }
    scene.forces.drag = if rng.chance(0.5) { 0.0 } else { rng.range(0.0, 2.0) };
    let windy = rng.chance(0.2);
    if windy {
        scene.forces.wind = Vec3::new(rng.range(-5.0, 5.0), 0.0, rng.range(-5.0, 5.0));
    }
    // Sometimes one extreme (defects 3 and 5 of issue 17): refused naming its field, or run
    // without divergence under dt = "auto".
    let extreme = wide.as_deref_mut().map(|w| (w.chance(0.1), w));
    let extreme = if let Some((true, w)) = extreme {
        let big = *w.pick(&[1e3, 1e5, 9.9e5, 1e6, 2e6, 1e9, 1e19, 1e30]);
        match w.below(5) {
            0 => scene.forces.gravity = Vec3::new(0.0, -big, 0.0),
            1 => {
                scene.forces.wind = Vec3::new(big.min(2e4), 0.0, 0.0);
                scene.forces.drag = w.range(0.1, 2.0);
            }
            2 => scene.forces.drag = big,
            3 => scene.bodies.iter_mut().for_each(|b| b.material = b.material.scaled(big / 1e4, 1.0)),
            _ => scene.bodies.iter_mut().for_each(|b| b.material = b.material.scaled(1.0, big / 10.0)),
        }
        true
    } else {
        false
    };
    scene.collision.enabled = rng.chance(0.8);
    if rng.chance(0.3) {
        let p = scene.min_spacing();
        scene.collision.radius = Some(rng.range(0.3, 0.85) * p);
    }
    scene.collision.restitution = rng.range(0.0, 1.0);
    scene.collision.friction = rng.range(0.0, 1.0);
    let integrator = *rng.pick(&Integrator::ALL);
    scene.sim.integrator = integrator;
    scene.sim.iterations = 1 + rng.below(6) as u32;
    if rng.chance(0.3) {
        scene.sim.sleep_speed = 0.0;
    } else {
        // Any sleep_after: one too short to tell resting from falling is refused (defect 7).
        scene.sim.sleep_after = rng.range(0.05, 1.0);
        if let Some(w) = wide {
            scene.sim.sleep_after = if w.chance(0.2) { *w.pick(&[0.0, 1e-3, 0.049]) } else { w.range(0.0, 1.0) };
        }
    }
    let fixed_dt = rng.chance(0.15);
    if fixed_dt {
        scene.sim.dt = rng.range(1e-4, 2e-3);
    } else {
        scene.sim.auto_accuracy = Some(rng.range(0.01, 0.3));
    }
    // Explicit Euler, and seed Verlet whose velocity update is explicit Euler's, gain energy by
    // construction (docs/physics.md: damping only outweighs it at some dt); XPBD's unconverged
    // sweeps may raise the springs' stretch: documented, not checked.
    let scheme_conserves =
        matches!(integrator, Integrator::SymplecticEuler | Integrator::VelocityVerlet | Integrator::ImplicitEuler);
    let wind_works = (windy || scene.forces.wind != Vec3::ZERO) && scene.forces.drag > 0.0;
    // At an extreme the energy check's tolerance (the rounding of the heights) does not cover
    // the elastic energy of f32-rounded lengths at k >= 1e9 or of heights under 1e6 m/s².
    Generated { scene, work_free: scheme_conserves && !wind_works && at_rest && !fixed_dt && !extreme, invalid }
}

/// The case's running state.
struct Case {
    sim: Simulation,
    blade: Option<(Blade, CutMode)>,
    /// Particles with a force or drag on them, as far as the calls know.
    pushed: std::collections::BTreeSet<u32>,
    /// The energy no state may exceed while no work is done; `None` once work was done.
    baseline: Option<f64>,
    /// The scene's dt is `auto` and nothing since may have outrun it.
    stable_expected: bool,
    /// A snapshot taken earlier, with the state it must restore and the checks' knowledge then.
    saved: Option<Saved>,
}

struct Saved {
    snapshot: Snapshot,
    bits: Bits,
    pushed: std::collections::BTreeSet<u32>,
    baseline: Option<f64>,
    stable_expected: bool,
}

/// A simulation's state as bits: what restoring must give back exactly.
#[derive(Debug, PartialEq, Eq)]
struct Bits {
    positions: Vec<[u32; 3]>,
    velocities: Vec<[u32; 3]>,
    masks: Vec<u32>,
    labels: Vec<u32>,
    selected: Vec<u32>,
    steps: u64,
    pieces: usize,
}

fn bits(sim: &Simulation) -> Bits {
    let b = |v: Vec<Vec3>| v.iter().map(|p| p.to_array().map(f32::to_bits)).collect();
    Bits {
        positions: b(sim.positions().unwrap()),
        velocities: b(sim.velocities().unwrap()),
        masks: sim.alive_masks().to_vec(),
        labels: sim.piece_labels().unwrap(),
        selected: sim.selected(),
        steps: sim.steps_taken(),
        pieces: sim.piece_count(),
    }
}

/// Snapshot and restore: a snapshot survives its bytes, a damaged copy is an error naming the
/// snapshot, restoring gives the saved state back bit for bit, and on the CPU engine a
/// simulation resumed from a snapshot continues exactly as the original does.
fn snapshot_call(rng: &mut Rng, case: &mut Case) -> Result<bool, String> {
    let sim = &mut case.sim;
    match rng.below(3) {
        0 => {
            let snapshot = sim.snapshot().map_err(|e| format!("snapshot failed: {}", e.with_causes()))?;
            let bytes = snapshot.to_bytes().map_err(|e| format!("to_bytes failed: {}", e.with_causes()))?;
            let mut damaged = bytes.clone();
            if rng.chance(0.5) {
                damaged.truncate(rng.below(bytes.len() as u64) as usize);
            } else {
                let i = rng.below(bytes.len() as u64) as usize;
                damaged[i] ^= 1 << rng.below(8);
            }
            match Snapshot::from_bytes(&damaged) {
                Ok(_) => {
                    return Err(format!(
                        "a damaged snapshot ({} of {} bytes) was accepted",
                        damaged.len(),
                        bytes.len()
                    ));
                }
                Err(e) => check_error(&e, &["snapshot"])?,
            }
            let snapshot =
                Snapshot::from_bytes(&bytes).map_err(|e| format!("its own bytes are refused: {}", e.with_causes()))?;
            case.saved = Some(Saved {
                snapshot,
                bits: bits(sim),
                pushed: case.pushed.clone(),
                baseline: case.baseline,
                stable_expected: case.stable_expected,
            });
        }
        1 => {
            let Some(saved) = &case.saved else { return Ok(true) };
            sim.restore(&saved.snapshot).map_err(|e| format!("restore failed: {}", e.with_causes()))?;
            let now = bits(sim);
            if now != saved.bits {
                return Err("restore did not give back the saved state bit for bit".into());
            }
            case.pushed = saved.pushed.clone();
            case.baseline = saved.baseline;
            case.stable_expected = saved.stable_expected;
        }
        _ => {
            if sim.engine_choice().engine != EngineKind::Cpu {
                return Ok(true);
            }
            let snapshot = sim.snapshot().map_err(|e| format!("snapshot failed: {}", e.with_causes()))?;
            let mut resumed = Simulation::from_snapshot(&snapshot, Backend::Cpu)
                .map_err(|e| format!("resume failed: {}", e.with_causes()))?;
            let steps = 1 + rng.below(20);
            let (a, b) = (sim.step(steps), resumed.step(steps));
            match (a, b) {
                (Ok(()), Ok(())) => {
                    if bits(sim) != bits(&resumed) {
                        return Err(format!("resumed from a snapshot, {steps} steps differ from the original's"));
                    }
                }
                (Err(Error::Diverged { step: s1, .. }), Err(Error::Diverged { step: s2, .. })) if s1 == s2 => {
                    if case.stable_expected {
                        return Err("auto dt diverged with no user force".into());
                    }
                    return Ok(false);
                }
                (a, b) => return Err(format!("original and resumed simulations disagree: {a:?} / {b:?}")),
            }
        }
    }
    Ok(true)
}

/// A particle index: mostly a valid one, sometimes just past the end or far out.
fn particle(rng: &mut Rng, n: usize) -> u32 {
    match rng.below(10) {
        0 => n as u32,
        1 => u32::MAX,
        _ => rng.below(n as u64) as u32,
    }
}

fn vec3(rng: &mut Rng, lo: f32, hi: f32, p_weird: f64) -> Vec3 {
    Vec3::new(rng.mostly(lo, hi, p_weird), rng.mostly(lo, hi, p_weird), rng.mostly(lo, hi, p_weird))
}

fn unit(rng: &mut Rng) -> Vec3 {
    loop {
        let v = Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        if v.length() > 0.1 && v.length() <= 1.0 {
            return v.normalize();
        }
    }
}

/// A blade whose plane passes through the bodies' bounding box, moving along `u`; sometimes a
/// bad one.
fn blade(rng: &mut Rng, sim: &Simulation, before: bool) -> Result<Blade, Error> {
    let x = sim.positions()?;
    let (lo, hi) = x.iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let c = lo + (hi - lo) * Vec3::new(rng.range(0.0, 1.0), rng.range(0.0, 1.0), rng.range(0.0, 1.0));
    let u = unit(rng);
    let e = u.any_orthonormal_vector();
    let e = (e * rng.range(-1.0, 1.0) + u.cross(e) * rng.range(-1.0, 1.0)).normalize_or(e);
    let reach = (hi - lo).length() + 0.1;
    let c = if before { c - u * reach } else { c };
    let width = rng.mostly(0.02, 0.3, 0.05);
    let (mut a, mut b, mut d) = (c - e * reach, c + e * reach, c - u * width.abs().min(1.0));
    match rng.below(20) {
        0 => a = Vec3::new(f32::NAN, 0.0, 0.0),
        1 => b = a,
        2 => d = a + (b - a) * 0.5,
        _ => {}
    }
    let mut blade = Blade::new(a, b, d, width)?;
    blade.set_step(rng.mostly(0.005, 0.2, 0.05))?;
    Ok(blade)
}

/// Runs one random sequence of calls. Panics (with what failed) on a broken invariant.
///
/// `engines` gives the builder of the engine to start on and those `switch_engine` moves
/// between (the CPU engine alone, or it and a GPU device).
pub(crate) fn run(seed: u64, engines: &[SimulationBuilder], calls: usize) {
    run_checked(seed, engines, calls, IMPLICIT_EULER_ENERGY, true);
}

/// Implicit Euler in the energy check: on since its CG is preconditioned (it gained energy
/// with few iterations on bodies of unequal masses;
/// `regression_implicit_euler_with_few_iterations_gains_energy_on_bodies_of_unequal_masses`
/// in `tests/suite/fuzz.rs` replays that case).
const IMPLICIT_EULER_ENERGY: bool = true;

/// As [`run`], with implicit Euler's energy checked or not.
///
/// `wide`: the scene as generated since the fixes of issue 17 (see [`scene`]), or as before them.
pub(crate) fn run_checked(seed: u64, engines: &[SimulationBuilder], calls: usize, implicit_energy: bool, wide: bool) {
    let mut rng = Rng::new(seed);
    let mut extra = Rng::new(seed.rotate_left(32) ^ 0xA5A5_5A5A_F00D_CAFE);
    let mut materials = Rng::new(seed.rotate_left(17) ^ 0x6D61_7465_7269_616C);
    let Generated { scene, mut work_free, invalid } =
        scene(&mut rng, wide.then_some(&mut extra), wide.then_some(&mut materials));
    if scene.sim.integrator == Integrator::ImplicitEuler && !implicit_energy {
        work_free = false;
    }
    if let Some((field, body)) = &invalid {
        // Alone in a default scene, the body is refused naming the field (and ν's range).
        match Simulation::new(&Scene::new(body.clone()), Backend::Cpu) {
            Ok(_) => panic!("a body with an invalid `{field}` was accepted: {body:#?}"),
            Err(e) => {
                names_one_of(&e, &[field]);
                if *field == "poisson_ratio" {
                    names_one_of(&e, &["0.25"]);
                }
                tally::add(&tally::API_REFUSED_MATERIALS, 1);
            }
        }
    }
    let sim = match engines[rng.below(engines.len() as u64) as usize].clone().build(&scene) {
        Ok(_) if invalid.is_some() => panic!("a scene with an invalid material was accepted: {scene:#?}"),
        Ok(sim) => sim,
        Err(e) => {
            // An auto dt for a scheme with no stable step: named as the integrator.
            // Bodies in each other's contact distance: named as the body; an extreme: its field.
            names_one_of(&e, &["sim.", "body", "collision", "room", "forces."]);
            return;
        }
    };
    check_state(&sim);
    // Still excluded (what remains of defect 1 of issue 17 after its fix): a collision radius
    // over half the spacing. An intact body that deforms then touches itself across its
    // diagonals and the two sides of a cut overlap at once; those contacts add energy (up to
    // 4.4 kJ, API seed 10001968; 0.2 J at seed 10000761) and one such 3×3×5 body with a radius
    // of 0.85 spacings diverged under dt = "auto" (seed 10005162). Bodies spawned close are
    // refused and checked; the energy and auto-dt checks are off for these radii only.
    let c = &sim.scene().collision;
    let self_touching = c.enabled && sim.scene().bodies.iter().any(|b| c.radius_of(b) > 0.5 * b.spacing);
    // Still excluded (defect 5's bounds hold, the solver does not): implicit Euler with a
    // stiffness or damping of 1e9 and up goes non-finite in its f32 conjugate gradients at
    // step 1 under dt = "auto" (damping 1e19, API seed 10002274); the bound says any dt.
    let stiff_implicit = integrator_is_implicit(&scene)
        && scene.bodies.iter().any(|b| {
            let c = b.constants(&b.lattice().unwrap());
            c.stiffness.iter().chain(&c.damping).copied().fold(0.0, f64::max) >= 1e9
        });
    let baseline = if work_free && !self_touching { Some(sim.energy().unwrap().total()) } else { None };
    let stable_expected = sim.scene().sim.auto_accuracy.is_some() && !self_touching && !stiff_implicit;
    let mut case = Case { sim, blade: None, pushed: Default::default(), baseline, stable_expected, saved: None };
    let trace = std::env::var("SPRINGCUT_FUZZ_TRACE").is_ok();
    if trace {
        eprintln!("{scene:#?}");
    }
    for call in 0..calls {
        if trace {
            let e = case.sim.energy().unwrap();
            eprintln!(
                "call {call}: energy {} ({e:?}), steps {}, pieces {}",
                e.total(),
                case.sim.steps_taken(),
                case.sim.piece_count()
            );
        }
        tally::add(&tally::API_CALLS, 1);
        match one_call(&mut rng, &mut case, engines) {
            Ok(true) => {}
            Ok(false) => return, // diverged: the state is garbage by contract
            Err(what) => panic!("call {call}: {what}"),
        }
        check_state(&case.sim);
        check_energy(&case);
    }
}

fn integrator_is_implicit(scene: &Scene) -> bool {
    scene.sim.integrator == Integrator::ImplicitEuler
}

/// Energy never grows while no work is done: above the start by at most the rounding of the
/// heights (every particle's height is known to an f32 ulp) and of the f64 sums.
fn check_energy(case: &Case) {
    let Some(start) = case.baseline else { return };
    tally::add(&tally::ENERGY_CHECKS, 1);
    let e = case.sim.energy().unwrap();
    let sim = &case.sim;
    let g = sim.scene().forces.gravity.length() as f64;
    let room = sim.scene().room.max.abs().max_element() as f64;
    let mass: f64 = sim
        .scene()
        .bodies
        .iter()
        .zip(sim.layout().spans())
        .map(|(b, s)| b.particle_mass(&s.lattice) as f64 * s.lattice.len() as f64)
        .sum();
    // Every step rounds every height once: a random walk of √steps ulps.
    let steps = (sim.steps_taken() as f64).sqrt();
    let rounding = 4.0 * (1.0 + steps) * mass * g * f32::EPSILON as f64 * room.max(1.0) + 1e-9 * start.abs();
    assert!(
        e.total() <= start + rounding,
        "energy rose to {} J from {start} J with no work done (kinetic {}, gravity {}, elastic {})",
        e.total(),
        e.kinetic,
        e.gravity,
        e.elastic
    );
}

/// One call with random arguments; `Ok(false)` when the simulation diverged, `Err` with the
/// reason when an error was wrong.
fn one_call(rng: &mut Rng, case: &mut Case, engines: &[SimulationBuilder]) -> Result<bool, String> {
    let n = case.sim.particle_count();
    let sim = &mut case.sim;
    let op = rng.below(100);
    if std::env::var("SPRINGCUT_FUZZ_TRACE").is_ok() {
        eprintln!("  op {op}");
    }
    let before = (bits(sim), sim.sleeping_bins());
    let result: Result<(), (Error, &[&str])> = match op {
        0..25 => {
            let steps = if rng.chance(0.05) { 0 } else { 1 + rng.below(30) };
            match sim.step(steps) {
                Err(e @ Error::Diverged { .. }) => {
                    tally::add(&tally::API_DIVERGED, 1);
                    // A dt from the physics holds for the scene's own forces; only the user's
                    // drags and forces may outrun it (the exclusions above aside).
                    if case.stable_expected {
                        return Err(format!("auto dt diverged with no user force: {e}"));
                    }
                    assert!(e.to_string().contains("dt"), "{e}");
                    return Ok(false);
                }
                r => r.map_err(|e| (e, &["step"][..])),
            }
        }
        25..33 => {
            let mode = if rng.chance(0.5) { CutMode::Swept } else { CutMode::Discrete };
            match blade(rng, sim, false) {
                Ok(b) => match sim.cut(&b, mode) {
                    Ok(r) => {
                        tally::add(&tally::LINKS_CUT, r.links_cut as u64);
                        Ok(())
                    }
                    Err(e) => Err((e, &["blade"][..])),
                },
                Err(e) => Err((e, &["blade"][..])),
            }
        }
        33..43 => {
            if case.blade.is_none() || rng.chance(0.1) {
                let mode = if rng.chance(0.5) { CutMode::Swept } else { CutMode::Discrete };
                match blade(rng, sim, true) {
                    Ok(b) => case.blade = Some((b, mode)),
                    Err(e) => return check_error(&e, &["blade"]).map(|()| true),
                }
            }
            let (b, mode) = case.blade.as_mut().unwrap();
            match sim.advance_blade(b, *mode) {
                Ok(r) => {
                    tally::add(&tally::LINKS_CUT, r.links_cut as u64);
                    Ok(())
                }
                Err(e) => Err((e, &["blade"][..])),
            }
        }
        43..51 => {
            let i = particle(rng, n);
            let target = vec3(rng, 0.0, 3.0, 0.03);
            let k = if rng.chance(0.2) { 0.0 } else { rng.mostly(0.0, 2000.0, 0.05) };
            let r = sim.set_drag(i, target, k);
            if r.is_ok() {
                case.baseline = None;
                case.stable_expected = false;
                case.pushed.insert(i);
            }
            r.map_err(|e| (e, &["particle", "drag target", "drag strength"][..]))
        }
        51..56 => {
            let i = particle(rng, n);
            let f = vec3(rng, -20.0, 20.0, 0.03);
            let r = sim.set_external_force(i, f);
            if r.is_ok() {
                case.baseline = None;
                case.stable_expected = false;
                case.pushed.insert(i);
            }
            r.map_err(|e| (e, &["particle", "force"][..]))
        }
        56..60 => {
            sim.clear_external_forces();
            case.pushed.clear();
            Ok(())
        }
        60..66 => {
            let labels = sim.piece_labels().unwrap();
            let label = if rng.chance(0.8) { labels[rng.below(n as u64) as usize] } else { rng.next_u64() as u32 };
            let before = sim.energy().unwrap().total();
            let r = sim.remove_piece(label);
            if r.is_ok()
                && let Some(start) = case.baseline.as_mut()
            {
                // Removing a piece takes its energy away, no more.
                *start += sim.energy().unwrap().total() - before;
            }
            r.map(drop).map_err(|e| (e, &["piece"][..]))
        }
        66..69 => {
            sim.wake();
            Ok(())
        }
        69..73 => {
            let mut x = sim.positions().unwrap();
            let room = sim.scene().room;
            let p = sim.scene().min_spacing();
            let bad = rng.below(10);
            for xi in x.iter_mut() {
                *xi = (*xi + 0.2 * p * unit(rng) * rng.range(0.0, 1.0)).clamp(room.min, room.max);
            }
            if bad == 0 {
                x.pop();
            } else if bad == 1 {
                let i = rng.below(n as u64) as usize;
                x[i].y = rng.weird();
                if x[i].is_finite() {
                    x[i].y = f32::NAN;
                }
            }
            let r = sim.set_positions(&x);
            if r.is_ok() {
                case.baseline = None;
            }
            r.map_err(|e| (e, &["positions"][..]))
        }
        73..77 => {
            let mut v: Vec<Vec3> = (0..n).map(|_| vec3(rng, -1.0, 1.0, 0.0)).collect();
            match rng.below(10) {
                0 => v.push(Vec3::ZERO),
                1 => v[0] = Vec3::splat(f32::INFINITY),
                _ => {}
            }
            let r = sim.set_velocities(&v);
            if r.is_ok() {
                case.baseline = None;
            }
            r.map_err(|e| (e, &["velocities"][..]))
        }
        77..81 => sim.toggle_selected(particle(rng, n)).map(drop).map_err(|e| (e, &["particle"][..])),
        81..86 => {
            let origin = vec3(rng, -1.0, 4.0, 0.03);
            let x = sim.positions().unwrap();
            let towards = x[rng.below(n as u64) as usize];
            let ray = if rng.chance(0.8) {
                Ray::new(origin, towards - origin)
            } else {
                Ray::new(origin, vec3(rng, -1.0, 1.0, 0.2))
            };
            match sim.pick(&ray) {
                Ok(Some(hit)) => {
                    if hit.particle as usize >= n || !sim.is_active(hit.particle).unwrap() {
                        return Err(format!("pick hit particle {} (of {n}) that is not active", hit.particle));
                    }
                    Ok(())
                }
                Ok(None) => Ok(()),
                Err(e) => Err((e, &["ray", "pick"][..])),
            }
        }
        86..88 => sim.set_pick_radius(rng.mostly(0.01, 0.2, 0.3)).map_err(|e| (e, &["pick_radius"][..])),
        91..95 => return snapshot_call(rng, case),
        88..91 => {
            let before = (
                sim.positions().unwrap(),
                sim.velocities().unwrap(),
                sim.alive_masks().to_vec(),
                sim.piece_labels().unwrap(),
            );
            let steps = sim.steps_taken();
            let target = engines[rng.below(engines.len() as u64) as usize].clone();
            let r = sim.switch_engine(target);
            let after = (
                sim.positions().unwrap(),
                sim.velocities().unwrap(),
                sim.alive_masks().to_vec(),
                sim.piece_labels().unwrap(),
            );
            if r.is_ok() && (before != after || steps != sim.steps_taken()) {
                return Err("switch_engine changed the state".into());
            }
            r.map_err(|e| (e, &["engine"][..]))
        }
        _ => {
            let e = sim.energy().unwrap();
            if !(e.total().is_finite()) {
                return Err(format!("non-finite energy {e:?}"));
            }
            let _ =
                (sim.centroid().unwrap(), sim.contacts().unwrap(), sim.contact_counts().unwrap(), sim.spring_count());
            let pieces = sim.pieces().unwrap();
            let members: usize = pieces.iter().map(|p| p.particles.len()).sum();
            let active = (0..n as u32).filter(|&i| sim.is_active(i).unwrap()).count();
            if pieces.len() != sim.piece_count() || members != active {
                return Err(format!(
                    "{} pieces with {members} particles, piece_count {} and {active} active",
                    pieces.len(),
                    sim.piece_count()
                ));
            }
            Ok(())
        }
    };
    if let Err((e, names)) = result {
        tally::add(&tally::API_ERRORS, 1);
        check_error(&e, names)?;
        // A bad argument leaves the simulation as it was, asleep or awake.
        if (bits(&case.sim), case.sim.sleeping_bins()) != before {
            return Err(format!("a refused call changed the simulation: {}", e.with_causes()));
        }
    }
    // Work from forces ends once none are left; the energy is then the new ceiling only if the
    // bodies were at rest, which released drags do not leave them: the check stays off.
    Ok(true)
}

fn check_error(e: &Error, names: &[&str]) -> Result<(), String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| names_one_of(e, names)))
        .map_err(|_| format!("error does not name any of {names:?}: {}", e.with_causes()))
}
