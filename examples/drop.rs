//! Drops the shipped cube and prints its height and energy as it bounces and settles.
//!
//! `cargo run --release --example drop [-- cpu|gpu|auto]`

use springcut::{Backend, Scene, Simulation};

fn main() -> Result<(), springcut::Error> {
    let backend = match std::env::args().nth(1).as_deref() {
        Some(name) => name.parse::<Backend>()?,
        None => Backend::Auto,
    };
    let scene = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cube-drop.toml"))?;
    let mut sim = Simulation::new(&scene, backend)?;
    println!(
        "{} particles, {} springs on {:?} ({})",
        sim.particle_count(),
        sim.spring_count(),
        sim.engine_choice().engine,
        sim.engine_choice().reason
    );
    println!("{:>6} {:>10} {:>12} {:>12} {:>12}", "t [s]", "centroid y", "kinetic [J]", "elastic [J]", "total [J]");
    for _ in 0..=20 {
        let e = sim.energy()?;
        println!(
            "{:>6.2} {:>10.4} {:>12.3} {:>12.3} {:>12.3}",
            sim.time(),
            sim.centroid()?.y,
            e.kinetic,
            e.elastic,
            e.total()
        );
        sim.step(400)?; // 0.2 s
    }
    Ok(())
}
