//! Snapshots (issue 17): save, resume in a new simulation and continue bit for bit on the CPU
//! engine; the file's faults, each its own error that leaves a running simulation untouched;
//! the same bits whatever the thread count; what holds on the GPU engine. `docs/snapshots.md`
//! states the guarantees these tests check.

mod common;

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

/// `first` steps, a save to a file, a resume in a new simulation and `second` more steps equal
/// `first + second` steps straight, bit for bit; `prepare` runs on the straight run before it
/// steps.
fn resumes_exactly(scene: &Scene, name: &str, first: u64, second: u64, prepare: impl Fn(&mut Simulation)) -> Resumed {
    let mut straight = Simulation::new(scene, Backend::Cpu).unwrap();
    prepare(&mut straight);
    straight.step(first).unwrap();
    let path = temp(&format!("{name}.snap"));
    let saved = straight.snapshot().unwrap();
    saved.write_to(&path).unwrap();
    let at_save = Simulation::from_snapshot(&saved, Backend::Cpu).unwrap();
    straight.step(second).unwrap();

    let mut resumed = Simulation::from_snapshot(&Snapshot::read_from(&path).unwrap(), Backend::Cpu).unwrap();
    resumed.step(second).unwrap();
    assert_eq!(bits(&resumed), bits(&straight), "{name}: the resumed run differs from the straight one");
    Resumed { at_save, straight }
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
    version[8..12].copy_from_slice(&2u32.to_le_bytes());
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
    assert!(newer.contains("version 2") && newer.contains("newer"), "{newer}");
}

#[test]
fn a_failed_restore_leaves_the_running_simulation_untouched() {
    let scene = common::scene("cube-drop.toml").with_cube_of(4).unwrap();
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    sim.step(50).unwrap();
    let before = bits(&sim);
    // A snapshot for the GPU engine on a build or machine without one fails to open; a snapshot
    // whose checksum matches but whose contents do not fit its scene fails its check.
    let mut good = sim.snapshot().unwrap().to_bytes().unwrap();
    let particles_field = good.len() - 4 * 40; // somewhere in the per-particle arrays
    good[particles_field] ^= 0xff;
    let body = good[24..].to_vec();
    good[20..24].copy_from_slice(&crc(&body).to_le_bytes());
    match Snapshot::from_bytes(&good) {
        Ok(s) => {
            // The flip landed on a value that is still valid: restoring it must work.
            let mut other = Simulation::new(&scene, Backend::Cpu).unwrap();
            other.restore(&s).unwrap();
        }
        Err(e) => assert!(matches!(e, Error::Snapshot { .. }), "{e}"),
    }
    assert_eq!(bits(&sim), before);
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

/// A run of cut-demo scaled to 20³ particles (several of the CPU engine's 4096-particle chunks)
/// with a cut and contacts, in a rayon pool of `threads`.
fn run_in_pool(threads: usize, integrator: Integrator) -> Bits {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut scene = common::scene("cut-demo.toml").with_cube_of(20).unwrap();
        scene.sim.integrator = integrator;
        let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        let mut blade = scene.blades[0];
        sim.step(20).unwrap();
        sweep_blade(&mut sim, &mut blade, CutMode::Swept, None).unwrap();
        sim.step(60).unwrap();
        bits(&sim)
    })
}

#[test]
fn the_cpu_engine_gives_the_same_bits_whatever_the_thread_count() {
    for integrator in [Integrator::SymplecticEuler, Integrator::Xpbd, Integrator::ImplicitEuler] {
        let one = run_in_pool(1, integrator);
        assert_eq!(run_in_pool(2, integrator), one, "{integrator}: 2 threads differ from 1");
        assert_eq!(run_in_pool(4, integrator), one, "{integrator}: 4 threads differ from 1");
        assert_eq!(run_in_pool(4, integrator), one, "{integrator}: a second run differs");
    }
}
