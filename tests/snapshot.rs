//! Snapshots: save, resume and continue bit for bit (issue 17), the file's faults, determinism
//! across thread counts, and what holds on the GPU engine. See `docs/snapshots.md`.

mod common;

use springcut::{Backend, CutMode, Integrator, Scene, Simulation, Snapshot};

/// Everything a run's continuation is judged by, as bits.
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

fn bits(sim: &Simulation) -> Bits {
    let b = |v: Vec<glam::Vec3>| v.iter().map(|p| p.to_array().map(f32::to_bits)).collect();
    let snap = sim.snapshot().unwrap();
    Bits {
        positions: b(sim.positions().unwrap()),
        velocities: b(sim.velocities().unwrap()),
        masks: sim.alive_masks().to_vec(),
        labels: snap.labels().to_vec(),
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

/// `first` steps, a file save, a resume in a new simulation and `second` steps equal
/// `first + second` steps straight, bit for bit; `prepare` runs on both before stepping.
fn resumes_exactly(scene: &Scene, name: &str, first: u64, second: u64, prepare: impl Fn(&mut Simulation)) {
    let mut straight = Simulation::new(scene, Backend::Cpu).unwrap();
    prepare(&mut straight);
    straight.step(first).unwrap();
    let path = temp(&format!("{name}.snap"));
    straight.snapshot().unwrap().write_to(&path).unwrap();
    straight.step(second).unwrap();

    let mut resumed = Simulation::from_snapshot(&Snapshot::read_from(&path).unwrap(), Backend::Cpu).unwrap();
    resumed.step(second).unwrap();
    assert_eq!(bits(&resumed), bits(&straight), "{name}: resumed run differs from the straight one");
}

#[test]
fn cube_drop_resumes_bit_for_bit_across_contacts_and_sleep() {
    let scene = common::scene("cube-drop.toml");
    resumes_exactly(&scene, "cube-drop", 1000, 1000, |_| {});
}
