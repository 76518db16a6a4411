//! The `springcut` command line: the desktop app, a scene run headless, the cut experiment, a
//! picture, the study, the benchmarks and the soak. It parses the arguments, calls the library
//! and prints; what it computes lives in the library (`springcut_cli::bench`, `springcut_cli::demo`,
//! `springcut::experiment`, `springcut_cli::study`).

mod args;
mod bench;
mod headless;
mod picture;
mod study;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use springcut::{Argument, Error};
use springcut_cli::cluster;

use crate::args::AppArgs;

/// What each exit status means; `--help` prints it, the README's command table points here.
const EXIT_STATUS: &str = "Exit status: 0 done; 2 bad input (an argument, a scene, or a file that cannot be \
read or written; the message names it); 3 the simulation diverged (the message names the step and a \
stable dt); 4 no GPU adapter, no display, or a GPU error.";

/// The exit status of a failure (see [`EXIT_STATUS`]): one per kind, whichever command met it.
fn exit_status(e: &Error) -> u8 {
    match e {
        Error::Diverged { .. } => 3,
        Error::NoAdapter { .. } | Error::NoDisplay { .. } | Error::Gpu { .. } => 4,
        _ => 2,
    }
}

#[derive(Parser)]
#[command(
    name = "springcut",
    version,
    about = "Deformable mass-spring lattices on the GPU, cut with a virtual blade",
    after_help = EXIT_STATUS
)]
struct Cli {
    /// Without a command: the desktop app on `scenes/cut-demo.toml` (headless demo where no
    /// display is available).
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// The desktop app. Where no display is available it runs the demo headless instead.
    #[command(after_help = EXIT_STATUS)]
    App(AppArgs),
    /// Runs a scene headless and prints a summary.
    #[command(after_help = EXIT_STATUS)]
    Run(headless::RunArgs),
    /// The cut experiment: settle, sweep the scene's blade through the body, simulate on, and
    /// report each piece's displacement and shape error.
    #[command(after_help = EXIT_STATUS)]
    Cut(headless::CutArgs),
    /// Renders a scene offscreen to a PNG with the app's renderer.
    #[command(after_help = EXIT_STATUS)]
    Render(picture::RenderArgs),
    /// The study: error against cost for every integrator, the largest stable dt against
    /// stiffness, the cut's and the elastic bodies' error against spacing; writes
    /// pareto.svg/.png, stability.svg/.png, elasticity.svg/.png, study.json, study.csv.
    #[command(after_help = EXIT_STATUS)]
    Study(study::StudyArgs),
    /// Measures particle-steps per second on cube-drop for several sizes and both engines;
    /// prints one JSON line per case.
    #[command(after_help = EXIT_STATUS)]
    Bench(bench::BenchArgs),
    /// The long soak: cube-drop 2·10⁵ steps, two-bodies 5·10⁴, cut-demo cut and then 5·10⁴
    /// steps, every step computed, on each engine; checks that the state stays finite, inside
    /// the room and without energy growth. One JSON line per soak, then a table; exits 1 where a
    /// check failed.
    Soak(bench::SoakArgs),
}

fn main() -> ExitCode {
    // A big mesh takes seconds to read and voxelize: say how it goes.
    springcut::mesh::on_progress(|line| eprintln!("springcut: {line}"));
    // No command is the app with its defaults.
    let command = Cli::parse().command.unwrap_or_else(|| Command::App(AppArgs::parse_from(["springcut"])));
    let ranks = match cluster::join() {
        Ok(ranks) => ranks,
        Err(e) => {
            eprintln!("springcut: {}", e.with_causes());
            return ExitCode::from(exit_status(&e));
        }
    };
    let code = match run(command) {
        Ok(code) => code,
        Err(e) => {
            let e = as_flags(e);
            let text = without_source_locations(&e.with_causes());
            match ranks {
                // Every rank says what it saw, and none waits for a rank that stopped.
                Some((rank, _)) => {
                    eprintln!("springcut: rank {rank}: {text}");
                    cluster::abort(&text);
                }
                None => eprintln!("springcut: {text}"),
            }
            ExitCode::from(exit_status(&e))
        }
    };
    cluster::leave();
    code
}

fn run(command: Command) -> Result<ExitCode, Error> {
    // Each rank would do the whole of these, and write the same files at once.
    let single = match &command {
        Command::Render(_) => Some("render"),
        Command::Study(_) => Some("study"),
        Command::Soak(_) => Some("soak"),
        _ => None,
    };
    if let (Some(name), Some(_)) = (single, cluster::world()) {
        return Err(Error::Distributed {
            rank: cluster::world().map_or(0, |w| w.rank()),
            message: format!(
                "`{name}` runs in one process; start it without mpirun (run, cut, bench and app split a scene)"
            ),
        });
    }
    match command {
        // Under mpirun the app is rank 0's: it leads, the other ranks serve its engine calls.
        Command::App(_) if !cluster::is_root() => cluster::serve().map(|()| ExitCode::SUCCESS),
        Command::App(args) => {
            let done = picture::app(args);
            cluster::release()?;
            done
        }
        Command::Run(args) => headless::run(args),
        Command::Cut(args) => headless::cut(args),
        #[cfg(feature = "gpu")]
        Command::Render(args) => picture::render(args),
        #[cfg(not(feature = "gpu"))]
        Command::Render(_) => Err(without("render", "gpu")),
        #[cfg(feature = "study")]
        Command::Study(args) => study::study(args),
        #[cfg(not(feature = "study"))]
        Command::Study(_) => Err(without("study", "study")),
        Command::Bench(args) => bench::bench(args),
        Command::Soak(args) => bench::soak(args),
    }
}

/// The library names the arguments of its functions ([`Argument`]); on the command line they
/// are flags.
fn as_flags(e: Error) -> Error {
    let flag = match e.argument() {
        // `Scene::with_cube_of`'s particles per side: `--size` of `run` and `app` (`bench`
        // words its sizes as `--sizes`).
        Some(Argument::CubeSize) => "--size",
        Some(Argument::ExperimentSettle) => "--settle",
        Some(Argument::ExperimentAfter) => "--after",
        Some(Argument::ExperimentSweep) => "--sweep",
        Some(Argument::ViewSize) => "--width/--height",
        Some(Argument::BenchSizes) => "--sizes",
        Some(Argument::BenchSeconds) => "--seconds",
        Some(Argument::BenchBackends) => "--backends",
        Some(Argument::BenchCollisions) => "--collisions",
        Some(Argument::BenchMeasure) => "--measure",
        Some(Argument::DemoScreenshot) => "--screenshot",
        _ => return e,
    };
    match e {
        Error::InvalidField { message, .. } => invalid(flag, message),
        e => e,
    }
}

/// `text` without the `os error at /path/to/winit/src/….rs:765: ` that winit puts before its
/// message: a path on the machine that built the binary, of no use to whoever runs it.
fn without_source_locations(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(at) = rest.find("os error at ") {
        let tail = &rest[at..];
        match tail.find(".rs:").and_then(|rs| tail[rs..].find(": ").map(|colon| rs + colon + 2)) {
            Some(skip) => {
                out.push_str(&rest[..at]);
                rest = &tail[skip..];
            }
            None => break,
        }
    }
    out.push_str(rest);
    out
}

/// [`Error::InvalidField`] on a flag.
fn invalid(field: impl Into<String>, message: impl Into<String>) -> Error {
    Error::InvalidField { field: field.into(), message: message.into() }
}

/// The error of a command this build left out.
#[cfg(any(not(feature = "gpu"), not(feature = "study")))]
fn without(command: &str, feature: &str) -> Error {
    invalid(command, format!("this springcut was built without the `{feature}` feature"))
}
