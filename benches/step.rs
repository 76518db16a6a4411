//! Particle-steps per second of cube-drop (seed Verlet) at 10³, 32³ and 64³ on both engines.
//! `springcut bench` prints the same cases as JSON lines.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use springcut::{Backend, Scene, Simulation};

const STEPS: u64 = 10;

fn step(c: &mut Criterion) {
    let base = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cube-drop.toml")).expect("shipped scene");
    let mut group = c.benchmark_group("cube_drop_seed_verlet");
    group.sample_size(10);
    for n in [10u32, 32, 64] {
        let scene = base.clone().with_cube_of(n).expect("cube fits");
        for (name, backend) in [("cpu", Backend::Cpu), ("gpu", Backend::Gpu)] {
            let mut sim = match Simulation::new(&scene, backend) {
                Ok(sim) => sim,
                Err(e) => {
                    eprintln!("skipping {name} at {n}³: {e}");
                    continue;
                }
            };
            sim.step(2).expect("warm-up");
            group.throughput(Throughput::Elements(sim.particle_count() as u64 * STEPS));
            group.bench_with_input(BenchmarkId::new(name, format!("{n}^3")), &STEPS, |b, &steps| {
                b.iter(|| sim.step(steps).expect("stable"));
            });
        }
    }
    group.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
