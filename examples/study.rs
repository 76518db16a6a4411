//! The integrator study as a library call: `cargo run --release --example study [-- --full]`.
//! Writes the charts and tables into `target/study` and prints the Pareto front.

use springcut::{Backend, Scene};
use springcut_cli::study::{StudyOptions, charts::pareto_front, run_study};

fn main() -> Result<(), springcut::Error> {
    let full = std::env::args().any(|a| a == "--full");
    let scene = Scene::from_file("scenes/study-cube.toml")?;
    let options = StudyOptions { backends: vec![Backend::Cpu], quick: !full, progress: true };
    let out = std::path::Path::new("target/study");
    let study = run_study(&scene, "study-cube", &options, out)?;
    for p in pareto_front(&study.points) {
        println!(
            "{:>17} dt {:.2e} s: error {:.2e}, {:.3} s per simulated s",
            p.integrator,
            p.dt,
            p.error.unwrap_or_default(),
            p.seconds
        );
    }
    println!("charts and tables in {}", out.display());
    Ok(())
}
