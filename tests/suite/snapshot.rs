//! Snapshots (issue 17): save, resume in a new simulation and continue bit for bit on the CPU
//! engine; the file's faults, each its own error that leaves a running simulation untouched;
//! the same bits whatever the thread count; what holds on the GPU engine. `docs/snapshots.md`
//! states the guarantees these tests check.

use crate::common;

use glam::Vec3;
use springcut::experiment::sweep_blade;
use springcut::{Backend, CutMode, Error, Integrator, Scene, Simulation, Snapshot, SnapshotFault};

/// Everything a continuation is judged by, as bits.
#[derive(Debug, PartialEq, Eq)]
struct Bits {
    positions: Vec<[u32; 3]>,
    velocities: Vec<[u32; 3]>,
    masks: Vec<u32>,
    labels: Vec<u32>,
    selected: Vec<u32>,
    active: Vec<bool>,
    steps: u64,
    sleeping: u32,
}

fn vec_bits(v: Vec<Vec3>) -> Vec<[u32; 3]> {
    v.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
}

fn bits(sim: &Simulation) -> Bits {
    Bits {
        positions: vec_bits(sim.positions().unwrap()),
        velocities: vec_bits(sim.velocities().unwrap()),
        masks: sim.alive_masks().to_vec(),
        labels: sim.snapshot().unwrap().labels().to_vec(),
        selected: sim.selected(),
        active: (0..sim.particle_count() as u32).map(|i| sim.is_active(i).unwrap()).collect(),
        steps: sim.steps_taken(),
        sleeping: sim.sleeping_bins(),
    }
}

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("springcut-snapshot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// What a run looked like at the save point and at its end.
struct Resumed {
    at_save: Simulation,
    straight: Simulation,
}

/// `first` steps, a save to a file and a resume in a new simulation, then `second` more
/// steps, equal `first + second` steps in one call of a simulation that never stopped, bit for
/// bit; `prepare` runs on both before they step.
fn resumes_exactly(scene: &Scene, name: &str, first: u64, second: u64, prepare: impl Fn(&mut Simulation)) -> Resumed {
    let mut saved = Simulation::new(scene, Backend::Cpu).unwrap();
    prepare(&mut saved);
    saved.step(first).unwrap();
    let path = temp(&format!("{name}.snap"));
    saved.snapshot().unwrap().write_to(&path).unwrap();

    let mut straight = Simulation::new(scene, Backend::Cpu).unwrap();
    prepare(&mut straight);
    straight.step(first + second).unwrap();

    let mut resumed = Simulation::from_snapshot(&Snapshot::read_from(&path).unwrap(), Backend::Cpu).unwrap();
    resumed.step(second).unwrap();
    assert_eq!(bits(&resumed), bits(&straight), "{name}: the resumed run differs from the straight one");
    Resumed { at_save: saved, straight }
}

#[test]
fn cube_drop_resumes_bit_for_bit_across_contacts_and_sleep() {
    let scene = common::scene("cube-drop.toml");
    let r = resumes_exactly(&scene, "cube-drop", 1000, 1000, |_| {});
    // The save point lies after the landing, with the cube resting on the floor and sleeping
    // by the end: the sleep clock and the contacts cross the save.
    assert!(r.at_save.centroid().unwrap().y < 0.95, "the cube has landed by step 1000");
    assert_eq!(r.at_save.sleeping_bins(), 0, "awake at the save point");
    assert!(r.straight.sleeping_bins() != 0, "asleep by the end");
}

#[test]
fn two_bodies_resume_bit_for_bit() {
    let scene = common::scene("two-bodies.toml");
    resumes_exactly(&scene, "two-bodies", 1000, 1000, |_| {});
}

#[test]
fn a_cut_scene_with_pieces_drags_and_forces_resumes_bit_for_bit() {
    let scene = common::scene("cut-demo.toml");
    let r = resumes_exactly(&scene, "cut-demo", 1000, 1000, |sim| {
        let mut blade = sim.scene().blades[0];
        sweep_blade(sim, &mut blade, CutMode::Swept, None).unwrap();
        assert!(sim.pieces().unwrap().len() >= 2, "the blade cut the block in pieces");
        let top = sim.particle_count() as u32 - 1;
        sim.set_drag(top, Vec3::new(2.5, 2.0, 2.5), 200.0).unwrap();
        sim.set_external_force(0, Vec3::new(5.0, 0.0, 0.0)).unwrap();
        sim.toggle_selected(7).unwrap();
    });
    assert!(r.at_save.pieces().unwrap().len() >= 2);
    assert_eq!(r.at_save.selected(), vec![7]);
}

#[test]
fn every_integrator_resumes_bit_for_bit() {
    for integrator in Integrator::ALL {
        let mut scene = common::scene("cube-drop.toml").with_cube_of(5).unwrap();
        scene.sim.integrator = integrator;
        if integrator == Integrator::ExplicitEuler {
            scene.sim.dt = 2.5e-4; // the scene's dt is explicit Euler's limit on this material
        }
        scene.sim.iterations = if integrator == Integrator::ImplicitEuler { 10 } else { 2 };
        resumes_exactly(&scene, integrator.name(), 1000, 1000, |_| {});
    }
}

#[test]
fn a_snapshot_keeps_blades_the_scene_and_the_facade_state() {
    let scene = common::scene("cut-demo.toml");
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let mut blade = scene.blades[0];
    blade.set_step(0.03).unwrap();
    sim.advance_blade(&mut blade, CutMode::Swept).unwrap();
    sim.set_pick_radius(0.02).unwrap();
    let mut snapshot = sim.snapshot().unwrap();
    snapshot.blades = vec![blade, scene.blades[0]];
    let back = Snapshot::from_bytes(&snapshot.to_bytes().unwrap()).unwrap();
    assert_eq!(back.blades, snapshot.blades, "blades keep their position, step and last advance");
    assert_eq!(back.scene(), sim.scene(), "the scene, dt resolved");
    assert_eq!(back.steps_taken(), sim.steps_taken());
    let resumed = Simulation::from_snapshot(&back, Backend::Cpu).unwrap();
    assert_eq!(resumed.pick_radius(), 0.02);
    assert_eq!(resumed.sim_params().dt.to_bits(), sim.sim_params().dt.to_bits(), "dt is not chosen again");
    // The swept region of the restored blade equals the original's: the last advance came along.
    assert_eq!(back.blades[0].region(CutMode::Swept), blade.region(CutMode::Swept));
}

#[test]
fn restore_replaces_a_simulation_of_another_scene() {
    let cube = common::scene("cube-drop.toml");
    let mut source = Simulation::new(&cube, Backend::Cpu).unwrap();
    source.step(300).unwrap();
    let snapshot = source.snapshot().unwrap();
    let mut other = Simulation::new(&common::scene("two-bodies.toml"), Backend::Cpu).unwrap();
    other.step(10).unwrap();
    other.restore(&snapshot).unwrap();
    assert_eq!(other.particle_count(), source.particle_count());
    assert_eq!(other.scene(), source.scene());
    source.step(200).unwrap();
    other.step(200).unwrap();
    assert_eq!(bits(&other), bits(&source));
}

#[test]
fn a_diverged_snapshot_restores_as_diverged() {
    let mut scene = common::scene("cube-drop.toml").with_cube_of(3).unwrap();
    scene.sim.dt = 0.05; // far beyond the stability limit
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    assert!(matches!(sim.step(400), Err(Error::Diverged { .. })));
    let snapshot = Snapshot::from_bytes(&sim.snapshot().unwrap().to_bytes().unwrap()).unwrap();
    assert!(snapshot.diverged());
    let mut resumed = Simulation::from_snapshot(&snapshot, Backend::Cpu).unwrap();
    assert!(matches!(resumed.step(1), Err(Error::Diverged { .. })), "the verdict comes along");
}

/// The faults a file can have, each written to its own path.
fn bad_files(good: &[u8]) -> Vec<(&'static str, Vec<u8>, SnapshotFault)> {
    let mut corrupted = good.to_vec();
    let last = corrupted.len() - 1;
    corrupted[last] ^= 0x10;
    let mut version = good.to_vec();
    version[8..12].copy_from_slice(&(Snapshot::FORMAT_VERSION + 1).to_le_bytes());
    let mut appended = good.to_vec();
    appended.extend_from_slice(b"tail");
    let png = std::fs::read(format!("{}/docs/cut-demo.png", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let toml = std::fs::read(format!("{}/scenes/cube-drop.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    vec![
        ("empty", Vec::new(), SnapshotFault::Empty),
        ("truncated-header", good[..5].to_vec(), SnapshotFault::Truncated),
        ("truncated-in-header", good[..20].to_vec(), SnapshotFault::Truncated),
        ("truncated-body", good[..good.len() / 2].to_vec(), SnapshotFault::Truncated),
        ("corrupted", corrupted, SnapshotFault::Corrupted),
        ("appended", appended, SnapshotFault::Corrupted),
        ("wrong-version", version, SnapshotFault::Version),
        ("png", png, SnapshotFault::Foreign),
        ("toml", toml, SnapshotFault::Foreign),
    ]
}

#[test]
fn every_bad_file_is_its_own_error_and_leaves_the_simulation_untouched() {
    let scene = common::scene("cube-drop.toml").with_cube_of(4).unwrap();
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    sim.step(50).unwrap();
    let good = sim.snapshot().unwrap().to_bytes().unwrap();
    let before = bits(&sim);
    for (name, bytes, fault) in bad_files(&good) {
        let path = temp(&format!("bad-{name}.snap"));
        std::fs::write(&path, &bytes).unwrap();
        let e = Snapshot::read_from(&path).expect_err(name);
        match &e {
            Error::Snapshot { path: p, fault: f, message, .. } => {
                assert_eq!(*f, fault, "{name}: {e}");
                assert_eq!(p, &path.display().to_string(), "{name}: the error names the file");
                assert!(message.contains("; ") || message.contains(": "), "{name}: says what and the fix: {message}");
            }
            other => panic!("{name}: not a snapshot error: {other}"),
        }
        assert_eq!(bits(&sim), before, "{name}: the running simulation changed");
    }
    let missing = Snapshot::read_from(temp("missing.snap")).unwrap_err();
    assert!(matches!(missing, Error::Snapshot { fault: SnapshotFault::Unreadable, .. }), "{missing}");
    let foreign = Snapshot::read_from(temp("bad-png.snap")).unwrap_err().to_string();
    assert!(foreign.contains("PNG"), "{foreign}");
    let text = Snapshot::read_from(temp("bad-toml.snap")).unwrap_err().to_string();
    assert!(text.contains("scene file"), "{text}");
    let newer = Snapshot::read_from(temp("bad-wrong-version.snap")).unwrap_err().to_string();
    let v = format!("version {}", Snapshot::FORMAT_VERSION + 1);
    assert!(newer.contains(&v) && newer.contains("newer"), "{newer}");
}

/// `bytes` with the header's checksum recomputed: a change the checksum cannot catch.
fn with_checksum(mut bytes: Vec<u8>) -> Vec<u8> {
    let sum = crc(&bytes[24..]);
    bytes[20..24].copy_from_slice(&sum.to_le_bytes());
    bytes
}

#[test]
fn a_snapshot_that_does_not_fit_its_scene_is_refused_and_changes_nothing() {
    // 4³ particles after 50 steps: the record ends with the flags and labels (64 one-byte varints
    // each, after a one-byte length),
    // accelerations and reach (4 × (1 + 64 · 4) bytes), stale, reach-valid, clock (50),
    // asleep (0) and the 32 one-byte last-moved stamps (docs/snapshots.md).
    let scene = common::scene("cube-drop.toml").with_cube_of(4).unwrap();
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    sim.step(50).unwrap();
    let before = bits(&sim);
    let good = sim.snapshot().unwrap().to_bytes().unwrap();
    // After the record (format 3) come the surfaces: per body (body, triangles, cut flags,
    // binding rows, entries) in postcard's encoding, as docs/snapshots.md gives them; then
    // (format 4) each body's slit in progress, (format 5) its new points and (format 6) where
    // it decided its vertices, none here.
    let surfaces: Vec<_> = (sim.surfaces().iter())
        .map(|s| (s.body as u64, &s.triangles, &s.cut, &s.bindings.offsets, &s.bindings.entries))
        .collect();
    let slits = postcard::to_stdvec(&vec![None::<u8>; surfaces.len()]).unwrap().len();
    let stale_at = good.len() - postcard::to_stdvec(&surfaces).unwrap().len() - 3 * slits - 36;
    let last_label_at = stale_at - 4 * (1 + 64 * 4) - 1;
    assert_eq!((good[stale_at], good[stale_at + 1], good[stale_at + 2]), (0, 1, 50), "the layout the docs give");
    assert_eq!(good[last_label_at], 0);
    let mut label = good.clone();
    label[last_label_at] = 100; // no particle 100 among 64
    let mut boolean = good.clone();
    boolean[stale_at] = 2; // neither false nor true
    // The flags (one byte each, 1: active in body 0) end just before the labels' length.
    let last_flag_at = last_label_at - 64 - 1;
    assert_eq!(good[last_flag_at], 1);
    let mut body = good.clone();
    body[last_flag_at] = 1 | 1 << 4; // active in body 1, which the scene does not have
    for (name, bytes, says) in [
        ("label", with_checksum(label), "piece label"),
        ("bool", with_checksum(boolean), "does not decode"),
        ("body", with_checksum(body), "another body"),
    ] {
        let e = Snapshot::from_bytes(&bytes).expect_err(name);
        assert!(matches!(e, Error::Snapshot { fault: SnapshotFault::Inconsistent, .. }), "{name}: {e}");
        assert!(e.to_string().contains(says), "{name}: {e}");
        assert_eq!(bits(&sim), before, "{name}");
    }
    // Writing into a missing directory is refused before anything is written.
    let e = sim.snapshot().unwrap().write_to(temp("no-such-dir/x.snap")).unwrap_err();
    assert!(matches!(e, Error::Snapshot { fault: SnapshotFault::Unwritable, .. }), "{e}");
    assert!(e.to_string().contains("does not exist"), "{e}");
}

/// CRC-32 (IEEE), bit by bit: an independent check of the header's checksum.
fn crc(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { (c >> 1) ^ 0xEDB8_8320 } else { c >> 1 };
        }
    }
    !c
}

#[test]
fn the_header_is_magic_version_length_and_checksum() {
    let sim = Simulation::new(&common::scene("cube-drop.toml").with_cube_of(2).unwrap(), Backend::Cpu).unwrap();
    let bytes = sim.snapshot().unwrap().to_bytes().unwrap();
    assert_eq!(&bytes[..8], b"\x89SPRCUT\n");
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), Snapshot::FORMAT_VERSION);
    assert_eq!(u64::from_le_bytes(bytes[12..20].try_into().unwrap()), bytes.len() as u64 - 24);
    assert_eq!(u32::from_le_bytes(bytes[20..24].try_into().unwrap()), crc(&bytes[24..]));
}

#[test]
fn writing_is_atomic_and_replaces_an_older_snapshot() {
    let scene = common::scene("cube-drop.toml").with_cube_of(3).unwrap();
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let path = temp("atomic.snap");
    sim.snapshot().unwrap().write_to(&path).unwrap();
    sim.step(10).unwrap();
    sim.snapshot().unwrap().write_to(&path).unwrap();
    assert_eq!(Snapshot::read_from(&path).unwrap().steps_taken(), 10);
    let dir = path.parent().unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

/// A run of cut-demo's block at half the spacing (21³ particles), in a rayon pool of `threads`: several of the CPU
/// engine's 4096-particle chunks, above XPBD's parallel threshold (8192), with a cut and the
/// contacts between its pieces (found once per pair and summed per particle).
fn run_in_pool(threads: usize, integrator: Integrator) -> Bits {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut scene = common::scene("cut-demo.toml");
        scene.bodies[0].spacing = 0.05;
        scene.sim.integrator = integrator;
        let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        let mut blade = scene.blades[0];
        sim.step(10).unwrap();
        sweep_blade(&mut sim, &mut blade, CutMode::Swept, None).unwrap();
        sim.step(30).unwrap();
        assert!(sim.pieces().unwrap().len() >= 2);
        bits(&sim)
    })
}

#[test]
fn the_cpu_engine_gives_the_same_bits_whatever_the_thread_count() {
    for integrator in [Integrator::SymplecticEuler, Integrator::Xpbd, Integrator::ImplicitEuler] {
        let one = run_in_pool(1, integrator);
        assert_eq!(run_in_pool(2, integrator), one, "{integrator}: 2 threads differ from 1");
        assert_eq!(run_in_pool(4, integrator), one, "{integrator}: 4 threads differ from 1");
    }
}

/// The binary: `run`/`cut` with `--save` and `--resume`.
#[cfg(feature = "cli")]
mod cli {
    use super::*;
    use springcut::experiment::{CutExperiment, run_cut_experiment_on};
    use std::process::Command;

    fn springcut(args: &[&str]) -> (i32, String, String) {
        let out = Command::new(env!("CARGO_BIN_EXE_springcut"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("springcut runs");
        let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
        (out.status.code().unwrap_or(-1), text(&out.stdout), text(&out.stderr))
    }

    fn path(name: &str) -> String {
        temp(name).display().to_string()
    }

    fn json(line: &str) -> serde_json::Value {
        serde_json::from_str(line.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"))
    }

    #[test]
    fn run_save_then_resume_equals_one_run() {
        let (straight, half, resumed) = (path("cli-straight.snap"), path("cli-half.snap"), path("cli-resumed.snap"));
        let scene = ["--scene", "scenes/cube-drop.toml", "--backend", "cpu"];
        let (code, one, err) =
            springcut(&[&["run"], &scene[..], &["--steps", "2000", "--json", "--save", &straight]].concat());
        assert_eq!(code, 0, "{err}");
        let (code, _, err) = springcut(&[&["run"], &scene[..], &["--steps", "1000", "--save", &half]].concat());
        assert_eq!(code, 0, "{err}");
        let (code, two, err) =
            springcut(&["run", "--resume", &half, "--backend", "cpu", "--steps", "1000", "--json", "--save", &resumed]);
        assert_eq!(code, 0, "{err}");
        assert_eq!(std::fs::read(&resumed).unwrap(), std::fs::read(&straight).unwrap(), "the saved end states differ");
        let (one, two) = (json(&one), json(&two));
        for key in [
            "particles",
            "springs",
            "centroid",
            "kinetic_energy",
            "elastic_energy",
            "gravity_energy",
            "resting",
            "max_speed",
            "contacts",
            "max_penetration",
        ] {
            assert_eq!(one[key], two[key], "{key}");
        }
        assert_eq!(Snapshot::read_from(&resumed).unwrap().steps_taken(), 2000);
    }

    #[test]
    fn resume_with_scene_is_refused() {
        let half = path("cli-refused.snap");
        let (code, _, err) = springcut(&["run", "--resume", &half, "--scene", "scenes/cube-drop.toml"]);
        assert_eq!(code, 2);
        assert!(err.contains("--resume") && err.contains("--scene"), "{err}");
        let (code, _, err) = springcut(&["run", "--steps", "10"]);
        assert_eq!(code, 2, "neither --scene nor --resume: {err}");
    }

    #[test]
    fn save_into_a_missing_directory_is_refused_before_the_run() {
        let bad = path("no-such-dir/end.snap");
        // 10⁹ steps would run for hours: the refusal must come first.
        let (code, out, err) = springcut(&[
            "run",
            "--scene",
            "scenes/cube-drop.toml",
            "--backend",
            "cpu",
            "--steps",
            "1000000000",
            "--save",
            &bad,
        ]);
        assert_eq!(code, 2, "{out}{err}");
        assert!(err.contains(&bad) && err.contains("does not exist"), "{err}");
        assert!(out.is_empty(), "nothing ran: {out}");
    }

    #[test]
    fn resume_from_a_foreign_file_names_it() {
        let (code, _, err) = springcut(&["run", "--resume", "scenes/cube-drop.toml", "--steps", "10"]);
        assert_eq!(code, 2);
        assert!(err.contains("scenes/cube-drop.toml") && err.contains("not a springcut snapshot"), "{err}");
    }

    #[test]
    fn cut_saves_its_blade_and_resumes_with_it() {
        let (first, second) = (path("cli-cut-1.snap"), path("cli-cut-2.snap"));
        let common = ["--backend", "cpu", "--json", "--after", "0.02"];
        let (code, _, err) = springcut(
            &[&["cut", "--scene", "scenes/cut-demo.toml", "--sweep", "0.3", "--save", &first], &common[..]].concat(),
        );
        assert_eq!(code, 0, "{err}");
        let saved = Snapshot::read_from(&first).unwrap();
        assert_eq!(saved.blades.len(), 1, "cut --save keeps the blade");
        let (code, out, err) =
            springcut(&[&["cut", "--resume", &first, "--sweep", "0.3", "--save", &second], &common[..]].concat());
        assert_eq!(code, 0, "{err}");
        assert!(
            json(&out)["links_cut"].as_u64().unwrap() > 0,
            "the second sweep cuts on from where the first stopped: {out}"
        );

        // The same continuation through the library, from the same file, is the same state.
        let mut sim = Simulation::from_snapshot(&saved, Backend::Cpu).unwrap();
        let experiment =
            CutExperiment { blade: saved.blades[0], mode: CutMode::Swept, sweep: Some(0.3), settle: 0.0, after: 0.02 };
        let (_, blade) = run_cut_experiment_on(&mut sim, &experiment).unwrap();
        let mut expected = sim.snapshot().unwrap();
        expected.blades = vec![blade];
        assert_eq!(std::fs::read(&second).unwrap(), expected.to_bytes().unwrap());
        assert_ne!(blade.a(), saved.blades[0].a(), "the blade moved on");
    }
}

/// The GPU engine (lavapipe in CI): what it keeps exactly across a snapshot, and what only
/// within a tolerance.
#[cfg(feature = "gpu")]
mod gpu {
    use super::*;

    fn gpu_sim(scene: &Scene, ctx: &springcut::gpu::context::GpuContext) -> Simulation {
        Simulation::builder().context(ctx.clone()).build(scene).unwrap()
    }

    fn resume_on_gpu(snapshot: &Snapshot, ctx: &springcut::gpu::context::GpuContext) -> Simulation {
        Simulation::builder().context(ctx.clone()).resume(snapshot).unwrap()
    }

    fn max_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
        a.iter().zip(b).map(|(p, q)| p.distance(*q)).fold(0.0, f32::max)
    }

    /// `first` steps, a snapshot through bytes, a resume on a new GPU simulation and `second`
    /// more steps; and `first + second` steps in one call of a simulation that never stopped.
    /// Returns (resumed, straight).
    fn resume_pair(
        scene: &Scene,
        ctx: &springcut::gpu::context::GpuContext,
        first: u64,
        second: u64,
        prepare: impl Fn(&mut Simulation),
    ) -> (Simulation, Simulation) {
        let mut saved = gpu_sim(scene, ctx);
        prepare(&mut saved);
        saved.step(first).unwrap();
        let snapshot = Snapshot::from_bytes(&saved.snapshot().unwrap().to_bytes().unwrap()).unwrap();
        let mut straight = gpu_sim(scene, ctx);
        prepare(&mut straight);
        straight.step(first + second).unwrap();
        let mut resumed = resume_on_gpu(&snapshot, ctx);
        resumed.step(second).unwrap();
        (resumed, straight)
    }

    fn cut(sim: &mut Simulation) {
        let mut blade = sim.scene().blades[0];
        sweep_blade(sim, &mut blade, CutMode::Swept, None).unwrap();
        sim.set_drag(5, Vec3::new(2.5, 2.0, 2.5), 200.0).unwrap();
    }

    #[test]
    fn gpu_resumes_bit_for_bit_without_contacts() {
        let ctx = require_gpu!();
        let mut scene = common::scene("cube-drop.toml");
        scene.collision.enabled = false;
        // Through the landing (about step 640): walls, sleep clock and user forces cross the save.
        let (resumed, straight) = resume_pair(&scene, &ctx, 600, 400, |sim| {
            sim.set_external_force(3, Vec3::new(0.0, 0.0, 20.0)).unwrap();
        });
        assert_eq!(bits(&resumed), bits(&straight));
    }

    #[test]
    fn gpu_with_contacts_resumes_within_a_tolerance_with_the_same_topology() {
        let ctx = require_gpu!();
        let scene = common::scene("cut-demo.toml");
        // The save falls while the cut pieces still touch (contacts in the first ~60 steps).
        let (resumed, straight) = resume_pair(&scene, &ctx, 20, 200, cut);
        let (a, b) = (bits(&resumed), bits(&straight));
        assert_eq!(
            (&a.masks, &a.labels, &a.selected, &a.active, a.steps),
            (&b.masks, &b.labels, &b.selected, &b.active, b.steps)
        );
        let dx = max_distance(&resumed.positions().unwrap(), &straight.positions().unwrap());
        let dv = max_distance(&resumed.velocities().unwrap(), &straight.velocities().unwrap());
        eprintln!("GPU with contacts, resumed vs straight: {dx:e} m, {dv:e} m/s, bit-exact {}", a == b);
        assert!(dx < 1e-5 && dv < 1e-3, "resumed vs straight: {dx:e} m, {dv:e} m/s");
    }

    #[test]
    fn snapshots_move_between_the_engines() {
        let ctx = require_gpu!();
        let scene = common::scene("cut-demo.toml");
        let mut cpu = Simulation::new(&scene, Backend::Cpu).unwrap();
        cut(&mut cpu);
        cpu.step(20).unwrap();
        let from_cpu = cpu.snapshot().unwrap();
        let mut gpu = resume_on_gpu(&from_cpu, &ctx);
        gpu.step(100).unwrap();
        let mut back = Simulation::from_snapshot(&gpu.snapshot().unwrap(), Backend::Cpu).unwrap();
        back.step(100).unwrap();
        cpu.step(200).unwrap();
        assert_eq!(back.alive_masks(), cpu.alive_masks());
        assert_eq!(bits(&back).labels, bits(&cpu).labels);
        assert_eq!(back.steps_taken(), cpu.steps_taken());
        let dx = max_distance(&back.positions().unwrap(), &cpu.positions().unwrap());
        assert!(dx < 1e-4, "CPU → GPU → CPU vs CPU: {dx:e} m");
    }

    #[test]
    fn gpu_restore_keeps_the_device_and_continues_exactly() {
        let ctx = require_gpu!();
        let mut scene = common::scene("cube-drop.toml").with_cube_of(6).unwrap();
        scene.collision.enabled = false;
        let mut sim = gpu_sim(&scene, &ctx);
        sim.step(100).unwrap();
        let snapshot = sim.snapshot().unwrap();
        sim.step(100).unwrap();
        let expected = bits(&sim);
        sim.restore(&snapshot).unwrap();
        assert_eq!(sim.engine_choice().engine, springcut::EngineKind::Gpu);
        assert_eq!(sim.steps_taken(), 100);
        sim.step(100).unwrap();
        assert_eq!(bits(&sim), expected);
    }
}

/// A ν = 0.45 silicone block (a preset with an override, so the material is neither a preset
/// nor the lattice form), falling: the physical material and the density's masses go into
/// the file and come back, and the resumed run continues bit for bit.
const ELASTIC_SCENE: &str = r#"
[sim]
dt = 2e-4
integrator = "symplectic-euler"

[[body]]
size = [0.2, 0.2, 0.2]
spacing = 0.05
origin = [1.9, 0.3, 1.9]
material = "rigid"
poisson_ratio = 0.45
viscosity = 300.0
"#;

#[test]
fn an_elastic_body_keeps_its_material_and_resumes_bit_for_bit() {
    let scene = Scene::from_toml_str(ELASTIC_SCENE).unwrap();
    let body = scene.body();
    assert!(matches!(body.mass, springcut::Mass::FromDensity), "{:?}", body.mass);
    let e = *body.material.as_elastic().expect("a physical material");
    assert_eq!((e.poisson_ratio, e.viscosity), (0.45, 300.0));
    let sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let back = Snapshot::from_bytes(&sim.snapshot().unwrap().to_bytes().unwrap()).unwrap();
    assert_eq!(back.scene(), &scene, "material, mass and the rest of the scene come back as they were");
    resumes_exactly(&scene, "elastic", 300, 300, |_| {});
}

/// A file of format version 1 (spring constants only, before physical materials) is refused
/// with the version error, not misread.
#[test]
fn a_version_1_snapshot_is_refused_as_an_older_format() {
    let sim = Simulation::new(&common::scene("cube-drop.toml").with_cube_of(3).unwrap(), Backend::Cpu).unwrap();
    let mut bytes = sim.snapshot().unwrap().to_bytes().unwrap();
    bytes[8..12].copy_from_slice(&1u32.to_le_bytes());
    match Snapshot::from_bytes(&bytes) {
        Err(e @ Error::Snapshot { fault: SnapshotFault::Version, .. }) => {
            let message = e.to_string();
            assert!(message.contains("format version 1") && message.contains("older springcut"), "{message}");
        }
        other => panic!("expected the version error, got {other:?}"),
    }
}

/// A mesh body (issue 15) comes back from a snapshot with its mesh (no file needed), its
/// sparse lattice and its region pin, and continues bit for bit.
#[test]
fn a_mesh_body_round_trips_and_resumes_bit_for_bit() {
    let mesh = springcut::mesh::TriMesh::uv_sphere(0.25, 12, 24);
    let body = springcut::BodyDesc::from_mesh(&mesh, "ball", 1.0, 0.05)
        .unwrap()
        .with_origin(Vec3::new(1.0, 0.2, 1.0))
        .with_pin(springcut::Pin::Region { min: Vec3::ZERO, max: Vec3::new(4.0, 0.3, 4.0) });
    let scene = Scene::new(body);
    scene.validate().unwrap();
    let sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let back = Snapshot::from_bytes(&sim.snapshot().unwrap().to_bytes().unwrap()).unwrap();
    assert_eq!(back.scene(), &scene, "the mesh, its scale and the region pin come back as they were");
    assert_eq!(back.particle_count(), scene.body().lattice().unwrap().len());
    let restored = back.scene().body().mesh.as_ref().expect("a mesh body");
    assert_eq!(restored.mesh, scene.body().mesh.as_ref().unwrap().mesh);
    resumes_exactly(&scene, "mesh", 200, 200, |_| {});
}
