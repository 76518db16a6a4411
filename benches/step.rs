//! Particle-steps per second of cube-drop from 8³ to 128³, for every integrator on both
//! engines (sleeping off: the cost of a moving scene), without particle contacts; then seed
//! Verlet with contacts (`cube_drop_contacts`), to set against `cube_drop_seed-verlet`.
//! `springcut bench` prints the same cases, and more, as JSON lines.

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use springcut::{Backend, Integrator, Scene, Simulation};

fn step(c: &mut Criterion) {
    let mut base =
        Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cube-drop.toml")).expect("shipped scene");
    base.sim.sleep_speed = 0.0;
    base.collision.enabled = false;
    let with_contacts = {
        let mut s = base.clone();
        s.collision.enabled = true;
        s
    };
    let cases = Integrator::ALL.iter().map(|&i| (format!("cube_drop_{}", i.name()), i, &base));
    let cases = cases.chain(std::iter::once(("cube_drop_contacts".to_string(), base.sim.integrator, &with_contacts)));
    for (group_name, integrator, base) in cases {
        let mut group = c.benchmark_group(group_name);
        group.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
        for n in [8u32, 16, 32, 64, 128] {
            let mut scene = base.clone().with_cube_of(n).expect("cube fits");
            scene.sim.integrator = integrator;
            // cube-drop's 5e-4 s is past explicit Euler's limit: each method gets a step from
            // the physics (the cost of a step barely depends on its length).
            if integrator != base.sim.integrator {
                scene.sim.auto_accuracy = Some(springcut::SimParams::AUTO_ACCURACY);
            }
            // Few steps per sample at the large sizes, so a sample stays under a second.
            let steps: u64 = if n >= 64 { 1 } else { 10 };
            for (name, backend) in [("cpu", Backend::Cpu), ("gpu", Backend::Gpu)] {
                let mut sim = match Simulation::new(&scene, backend) {
                    Ok(sim) => sim,
                    Err(e) => {
                        eprintln!("skipping {name} at {n}³: {e}");
                        continue;
                    }
                };
                sim.step(2).expect("warm-up");
                group.throughput(Throughput::Elements(sim.particle_count() as u64 * steps));
                group.bench_with_input(BenchmarkId::new(name, format!("{n}^3")), &steps, |b, &steps| {
                    b.iter(|| sim.step(steps).expect("stable"));
                });
            }
        }
        group.finish();
    }
}

criterion_group!(benches, step);
criterion_main!(benches);
