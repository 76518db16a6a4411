//! Time per blade step at 64³ with and without culling, on both engines. The benchmark blade
//! (`experiment::benchmark_blade`) enters the top face over a tenth of its width; after two
//! steps into the body the same position is cut repeatedly, which times the link tests alone.
//! `springcut bench --cut` prints the same cases as JSON lines.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use springcut::experiment::benchmark_blade;
use springcut::{Backend, CutMode, Scene, Simulation};

fn cut(c: &mut Criterion) {
    let base = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cube-drop.toml")).expect("shipped scene");
    let scene = base.with_cube_of(64).expect("cube fits");
    let mut group = c.benchmark_group("blade_step_64");
    group.sample_size(10);
    for (name, backend) in [("cpu", Backend::Cpu), ("gpu", Backend::Gpu)] {
        let mut sim = match Simulation::new(&scene, backend) {
            Ok(sim) => sim,
            Err(e) => {
                eprintln!("skipping {name}: {e}");
                continue;
            }
        };
        sim.step(2).expect("stable");
        let mut blade = benchmark_blade(&scene).expect("valid blade");
        sim.advance_blade(&mut blade, CutMode::Swept).expect("cut");
        sim.advance_blade(&mut blade, CutMode::Swept).expect("cut");
        group.bench_function(BenchmarkId::new(name, "culled"), |b| {
            b.iter(|| sim.cut(&blade, CutMode::Swept).expect("cut"))
        });
        group.bench_function(BenchmarkId::new(name, "brute_force"), |b| {
            b.iter(|| sim.cut_brute_force(&blade, CutMode::Swept).expect("cut"))
        });
    }
    group.finish();
}

criterion_group!(benches, cut);
criterion_main!(benches);
