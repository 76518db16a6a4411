//! The `springcut` command line: run a scene headless, or benchmark the engines. It parses the
//! arguments, calls the library and prints; the benchmarks are `springcut::bench`.

use std::io::ErrorKind;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::str::FromStr;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand};
use glam::Vec3;
use springcut::bench::{BenchOptions, Collisions, HeadlessRun, Measure, engine_name};
use springcut::experiment::{CutExperiment, ExperimentLine, ExperimentReport, run_cut_experiment_on};
use springcut::{Backend, Blade, CutMode, Error, Integrator, IoOperation, Material, Scene, Simulation, Snapshot};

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
    App {
        /// Scene file.
        #[arg(long, default_value = "scenes/cut-demo.toml")]
        scene: PathBuf,
        /// Quit after this many frames (at least 1). Headless: simulate what that many frames
        /// would (each the scene's substeps) instead of 2 s.
        #[arg(long)]
        frames: Option<u64>,
        /// Save the last frame as a PNG (with --frames). Headless: the only picture written.
        #[arg(long)]
        screenshot: Option<PathBuf>,
        /// Scripted input (see `springcut::app::script`).
        #[arg(long)]
        script: Option<PathBuf>,
        /// Replaces the body by an N×N×N-particle cube.
        #[arg(long)]
        size: Option<u32>,
        /// Writes the state the run ended in (JSON: selection, centroid, blade, errors, camera).
        #[arg(long)]
        report: Option<PathBuf>,
        /// Records the input as a script stamped with simulation steps (replay it with --script).
        #[arg(long)]
        record: Option<PathBuf>,
    },
    /// Runs a scene headless and prints a summary.
    #[command(after_help = EXIT_STATUS)]
    Run {
        #[command(flatten)]
        scene: SceneArgs,
        /// Integration steps to run.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Prints one JSON line instead of the human summary.
        #[arg(long)]
        json: bool,
        /// Continues from a snapshot file instead of a scene (the snapshot holds its scene, so
        /// --scene, --integrator, --dt and --size cannot be given with it).
        #[arg(long, conflicts_with_all = ["scene", "integrator", "dt", "size"])]
        resume: Option<PathBuf>,
        /// Writes a snapshot of the end state to this file (checked before the run starts).
        #[arg(long)]
        save: Option<PathBuf>,
        /// Writes each piece's surface at the end as DIR/piece-<n>.obj and DIR/piece-<n>.glb.
        #[arg(long, value_name = "DIR")]
        export: Option<PathBuf>,
    },
    /// The cut experiment: settle, sweep the scene's blade through the body, simulate on, and
    /// report each piece's displacement and shape error.
    #[command(after_help = EXIT_STATUS)]
    Cut {
        /// Scene file with a `[[blade]]` (unless `--blade` is given).
        #[arg(long, required_unless_present = "resume")]
        scene: Option<PathBuf>,
        /// Continues from a snapshot file instead of a scene, with the snapshot's blade unless
        /// --blade is given (--scene and --material cannot be given with it).
        #[arg(long, conflicts_with_all = ["scene", "material"])]
        resume: Option<PathBuf>,
        /// Writes a snapshot of the end state, with the blade where the sweep left it, to this
        /// file (checked before the experiment starts).
        #[arg(long)]
        save: Option<PathBuf>,
        /// Replaces every body's material by a preset (any of `Material::PRESETS`), its mass with it.
        #[arg(long, value_parser = named::<Material>(Material::PRESETS))]
        material: Option<Material>,
        /// Engine (default: the scene's).
        #[arg(long, value_parser = named::<Backend>(Backend::NAMES))]
        backend: Option<Backend>,
        /// The blade as ax,ay,az,bx,by,bz,dx,dy,dz,width (overrides the scene's first blade).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        blade: Option<Vec<f32>>,
        /// Blade step Δs in metres (default: the scene's).
        #[arg(long, allow_negative_numbers = true)]
        step: Option<f32>,
        /// How far the blade advances, metres (default: until it has passed the body).
        #[arg(long, allow_negative_numbers = true)]
        sweep: Option<f32>,
        /// Swept (default) or discrete cutting.
        #[arg(long, default_value = "swept", value_parser = named::<CutMode>(CutMode::NAMES))]
        mode: CutMode,
        /// Seconds simulated before the cut.
        #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
        settle: f64,
        /// Seconds simulated after the cut.
        #[arg(long, allow_negative_numbers = true, default_value_t = 2.0)]
        after: f64,
        /// Prints one JSON line instead of the table.
        #[arg(long)]
        json: bool,
        /// Writes each piece's surface at the end as DIR/piece-<n>.obj and DIR/piece-<n>.glb.
        #[arg(long, value_name = "DIR")]
        export: Option<PathBuf>,
    },
    /// Renders a scene offscreen to a PNG with the app's renderer.
    #[command(after_help = EXIT_STATUS)]
    Render {
        /// Scene file.
        #[arg(long)]
        scene: PathBuf,
        /// Integration steps before the picture (after the cut, with `--cut`).
        #[arg(long, default_value_t = 0)]
        steps: u64,
        /// Sweeps the scene's first blade through the body first.
        #[arg(long)]
        cut: bool,
        /// Image width in pixels.
        #[arg(long, default_value_t = 800)]
        width: u32,
        /// Image height in pixels.
        #[arg(long, default_value_t = 600)]
        height: u32,
        /// Engine (default: the GPU engine, sharing its device with the renderer).
        #[arg(long, default_value = "gpu", value_parser = named::<Backend>(Backend::NAMES))]
        backend: Backend,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
        /// Moves the pieces this far apart (m), each away from their common centre, just before
        /// the picture: an exploded view that shows the cut faces.
        #[arg(long, default_value_t = 0.0)]
        explode: f32,
        /// Draws every particle as a sphere instead of the surfaces.
        #[arg(long)]
        particles: bool,
        /// Shades the surfaces smoothly (with creases) instead of each triangle flat.
        #[arg(long)]
        smooth: bool,
    },
    /// The study: error against cost for every integrator, the largest stable dt against
    /// stiffness, the cut's and the elastic bodies' error against spacing; writes
    /// pareto.svg/.png, stability.svg/.png, elasticity.svg/.png, study.json, study.csv.
    #[command(after_help = EXIT_STATUS)]
    Study {
        /// Scene to study (its bodies must stay clear of the walls: the f64 reference has none).
        #[arg(long, default_value = "scenes/study-cube.toml")]
        scene: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// A small sweep (seconds, not minutes): what CI runs.
        #[arg(long)]
        quick: bool,
        /// Engines to time.
        #[arg(long, value_delimiter = ',', default_value = "cpu", value_parser = named::<Backend>(Backend::NAMES))]
        backends: Vec<Backend>,
        /// Redraws the charts from OUT/study.json instead of measuring.
        #[arg(long)]
        replot: bool,
        /// Runs only these sweeps (comma-separated); without `accuracy`, the other sweeps of an
        /// earlier OUT/study.json are kept.
        #[arg(long, value_delimiter = ',', value_parser = PossibleValuesParser::new(SWEEPS))]
        sweep: Vec<String>,
    },
    /// Measures particle-steps per second on cube-drop for several sizes and both engines;
    /// prints one JSON line per case.
    #[command(after_help = EXIT_STATUS)]
    Bench {
        /// The scene to scale (default: scenes/cube-drop.toml).
        #[arg(long, default_value = "scenes/cube-drop.toml")]
        scene: PathBuf,
        /// Particles per side of each cube.
        #[arg(long, value_delimiter = ',', default_values_t = BenchOptions::default().sizes)]
        sizes: Vec<u32>,
        /// Engines to measure.
        #[arg(long, value_delimiter = ',', default_values = ["cpu", "gpu"], value_parser = named::<Backend>(Backend::NAMES))]
        backends: Vec<Backend>,
        /// Integrators to measure (default: the scene's).
        #[arg(long, alias = "integrator", value_delimiter = ',', value_parser = named::<Integrator>(Integrator::NAMES))]
        integrators: Vec<Integrator>,
        /// Measures every integrator.
        #[arg(long)]
        all_integrators: bool,
        /// Wall-clock seconds to measure each case for (0.001 to 3600).
        #[arg(long, allow_negative_numbers = true, default_value_t = BenchOptions::default().seconds)]
        seconds: f64,
        /// JSON lines (the only output format; accepted for symmetry with `run`).
        #[arg(long)]
        json: bool,
        /// Measures one blade step instead (culled and brute force) on each size and engine.
        /// `--cut`, `--pick`, `--profile`, `--shapes` and `--frame` exclude each other.
        #[arg(long)]
        cut: bool,
        /// Measures one pick (a ray through the body's centre) instead.
        #[arg(long)]
        pick: bool,
        /// Times each kernel (GPU) or pass (CPU) of a step on its own instead: where a step's
        /// time goes.
        #[arg(long)]
        profile: bool,
        /// Measures mesh bodies instead: a sphere and a torus of each size's spacings across
        /// against cubes of as many particles (time per particle-step, bytes per particle).
        #[arg(long)]
        shapes: bool,
        /// Measures the app's frame instead (its substeps, then the picture, 1280×800, GPU
        /// engine): with a mesh sphere of each size's spacings across drawn as a surface of
        /// 100 k triangles, with no body drawn, and with particles as spheres.
        #[arg(long)]
        frame: bool,
        /// Particle contacts: as the scene says (default), on, off, or both (each case twice,
        /// then a `{"case": "contacts", "ratio_to_without": ...}` line).
        #[arg(long, value_parser = named::<Collisions>(Collisions::NAMES))]
        collisions: Option<Collisions>,
    },
    /// The long soak: cube-drop 2·10⁵ steps, two-bodies 5·10⁴, cut-demo cut and then 5·10⁴
    /// steps, every step computed, on each engine; checks that the state stays finite, inside
    /// the room and without energy growth. One JSON line per soak, then a table; exits 1 where a
    /// check failed.
    Soak {
        /// Folder holding cube-drop.toml, two-bodies.toml and cut-demo.toml.
        #[arg(long, default_value = "scenes")]
        scenes: PathBuf,
        /// Engines to soak.
        #[arg(long, value_delimiter = ',', default_values = ["cpu", "gpu"], value_parser = named::<Backend>(Backend::NAMES))]
        backends: Vec<Backend>,
        /// Multiplies every soak's steps (1: the full soak).
        #[arg(long, default_value_t = 1.0)]
        scale: f64,
        /// Steps between two checks.
        #[arg(long, default_value_t = 100)]
        sample_every: u64,
    },
}

#[derive(clap::Args)]
struct SceneArgs {
    /// Scene file (TOML).
    #[arg(long, required_unless_present = "resume")]
    scene: Option<PathBuf>,
    /// Engine (default: the scene's `[sim] backend`).
    #[arg(long, value_parser = named::<Backend>(Backend::NAMES))]
    backend: Option<Backend>,
    /// Integrator (default: the scene's).
    #[arg(long, value_parser = named::<Integrator>(Integrator::NAMES))]
    integrator: Option<Integrator>,
    /// Time step in seconds (default: the scene's).
    #[arg(long, allow_negative_numbers = true)]
    dt: Option<f64>,
    /// Replaces the body by an N×N×N-particle cube of the same spacing and material (a scene
    /// of one body only).
    #[arg(long)]
    size: Option<u32>,
}

/// A library enum as a flag's value: `--help` lists `names`, and the one given parses with the
/// enum's `FromStr`.
fn named<T>(names: &'static [&'static str]) -> impl TypedValueParser<Value = T>
where
    T: FromStr + Clone + Send + Sync + 'static,
    T::Err: std::fmt::Debug,
{
    PossibleValuesParser::new(names).map(|name| name.parse().expect("every listed name parses"))
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            let e = as_flags(e);
            eprintln!("springcut: {}", without_source_locations(&e.with_causes()));
            ExitCode::from(exit_status(&e))
        }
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

/// The library names the arguments of its functions; on the command line they are flags.
fn as_flags(e: Error) -> Error {
    let flag = |field: &str| match field {
        // `Scene::with_cube_of`'s particles per side: `--size` of `run` and `app`, `--sizes` of `bench`.
        "size" => Some("--size"),
        "experiment.settle" => Some("--settle"),
        "experiment.after" => Some("--after"),
        "experiment.sweep" => Some("--sweep"),
        "view.size" => Some("--width/--height"),
        "bench.sizes" => Some("--sizes"),
        "bench.seconds" => Some("--seconds"),
        "bench.backends" => Some("--backends"),
        "bench.collisions" => Some("--collisions"),
        _ => None,
    };
    match e {
        Error::InvalidField { field, message } if flag(&field).is_some() => {
            Error::InvalidField { field: flag(&field).unwrap_or_default().into(), message }
        }
        e => e,
    }
}

fn run(cli: Cli) -> Result<ExitCode, Error> {
    let command = cli.command.unwrap_or(Command::App {
        scene: "scenes/cut-demo.toml".into(),
        frames: None,
        screenshot: None,
        script: None,
        size: None,
        report: None,
        record: None,
    });
    match command {
        Command::App { scene, frames, screenshot, script, size, report, record } => {
            app(AppArgs { scene, frames, screenshot, script, size, report, record })
        }
        Command::Study { scene, out, quick, backends, replot, sweep } => {
            if out.exists() && !out.is_dir() {
                return Err(Error::io(IoOperation::WriteStudy, &out, ErrorKind::NotADirectory.into()));
            }
            if replot {
                let json = out.join("study.json");
                if let Err(source) = std::fs::metadata(&json) {
                    return Err(Error::Io {
                        operation: IoOperation::ReadStudy,
                        path: json.display().to_string(),
                        fix: format!(
                            "--replot redraws the charts of an earlier `springcut study --out {}`; run that first",
                            out.display()
                        ),
                        source,
                    });
                }
                replot_study(&out)
            } else {
                study(&scene, &out, quick, backends, &sweep)
            }
        }
        Command::Run { scene, steps, json, resume, save, export } => {
            if let Some(path) = &save {
                Snapshot::check_destination(path)?;
            }
            if let Some(dir) = &export {
                export_destination(dir)?;
            }
            let run = match &resume {
                Some(path) => {
                    let snapshot = Snapshot::read_from(path)?;
                    let backend = scene.backend.unwrap_or(snapshot.scene().backend);
                    // What was read and made, before the run (which may take long).
                    print_meshes(snapshot.scene(), if json { Out::Quiet } else { Out::Stdout })?;
                    HeadlessRun::of(Simulation::from_snapshot(&snapshot, backend)?, steps)?
                }
                None => {
                    let (scene, backend) = load(&scene)?;
                    print_meshes(&scene, if json { Out::Quiet } else { Out::Stdout })?;
                    HeadlessRun::new(&scene, backend, steps)?
                }
            };
            let code = print_run(run.sim.scene(), &run, json)?;
            if let Some(path) = &save {
                save_snapshot(&run.sim, Vec::new(), path, run.diverged.is_some(), json)?;
            }
            if let Some(dir) = &export {
                export_pieces(&run.sim, dir, run.diverged.is_some(), json)?;
            }
            Ok(code)
        }
        Command::Cut {
            scene,
            resume,
            save,
            material,
            backend,
            blade,
            step,
            sweep,
            mode,
            settle,
            after,
            json,
            export,
        } => {
            if let Some(path) = &save {
                Snapshot::check_destination(path)?;
            }
            if let Some(dir) = &export {
                export_destination(dir)?;
            }
            // The simulation to cut: a scene's, or the one a snapshot continues.
            let (scene, snapshot) = match (&resume, &scene) {
                (Some(path), _) => {
                    let snapshot = Snapshot::read_from(path)?;
                    (snapshot.scene().clone(), Some(snapshot))
                }
                (None, Some(path)) => (Scene::from_file(path)?, None),
                (None, None) => return Err(no_scene()),
            };
            let mut scene = scene;
            if let Some(material) = material {
                // With its mass: a physical preset weighs its density, whatever mass the scene gave.
                scene.bodies.iter_mut().for_each(|b| *b = b.clone().with_material(material));
            }
            let saved_blade = snapshot.as_ref().and_then(|s| s.blades.first().copied());
            let mut blade = match blade {
                Some(v) if v.len() != 10 => {
                    return Err(Error::InvalidField {
                        field: "--blade".into(),
                        message: format!("takes 10 numbers ax,ay,az,bx,by,bz,dx,dy,dz,width; got {}", v.len()),
                    });
                }
                Some(v) => Blade::new(
                    Vec3::new(v[0], v[1], v[2]),
                    Vec3::new(v[3], v[4], v[5]),
                    Vec3::new(v[6], v[7], v[8]),
                    v[9],
                )?,
                None => match saved_blade.or_else(|| scene.blades.first().copied()) {
                    Some(b) => b,
                    None => {
                        let message = if snapshot.is_some() {
                            "neither the snapshot nor its scene has a blade; pass --blade"
                        } else {
                            "the scene has no [[blade]]; add one or pass --blade"
                        };
                        return Err(Error::InvalidField { field: "blade".into(), message: message.into() });
                    }
                },
            };
            if let Some(ds) = step {
                blade.set_step(ds)?;
            }
            print_meshes(&scene, if json { Out::Quiet } else { Out::Stdout })?;
            let experiment = CutExperiment { blade, mode, sweep, settle, after };
            let backend = backend.unwrap_or(scene.backend);
            let mut sim = match &snapshot {
                Some(snapshot) => Simulation::from_snapshot(snapshot, backend)?,
                None => Simulation::new(&scene, backend)?,
            };
            let (report, blade) = run_cut_experiment_on(&mut sim, &experiment)?;
            print_cut(&report, sim.scene(), json)?;
            if let Some(path) = &save {
                save_snapshot(&sim, vec![blade], path, false, json)?;
            }
            if let Some(dir) = &export {
                export_pieces(&sim, dir, false, json)?;
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Render { scene, steps, cut, width, height, backend, out, explode, particles, smooth } => {
            if !(explode.is_finite() && explode >= 0.0) {
                return Err(Error::InvalidField {
                    field: "--explode".into(),
                    message: format!("must be a distance ≥ 0 in metres, got {explode}"),
                });
            }
            let picture = Picture { steps, cut, size: [width, height], backend, explode, particles, smooth };
            render(&scene, &picture, &out)
        }
        Command::Bench {
            scene,
            sizes,
            backends,
            integrators,
            all_integrators,
            seconds,
            json: _,
            cut,
            pick,
            profile,
            shapes,
            frame,
            collisions,
        } => {
            let measure = match (profile, pick, cut, shapes, frame) {
                (false, false, false, false, false) => Measure::Steps,
                (true, false, false, false, false) => Measure::Profile,
                (false, true, false, false, false) => Measure::Pick,
                (false, false, true, false, false) => Measure::Cut,
                (false, false, false, true, false) => Measure::Shapes,
                #[cfg(feature = "gpu")]
                (false, false, false, false, true) => Measure::Frame,
                _ => {
                    let given: Vec<&str> = [
                        (cut, "--cut"),
                        (pick, "--pick"),
                        (profile, "--profile"),
                        (shapes, "--shapes"),
                        (frame, "--frame"),
                    ]
                    .into_iter()
                    .filter_map(|(on, flag)| on.then_some(flag))
                    .collect();
                    return Err(invalid(
                        given.join(" "),
                        "each measure one thing instead of whole steps; give one of them per run",
                    ));
                }
            };
            let base = Scene::from_file(&scene)?;
            // stdout carries the measurements.
            print_meshes(&base, Out::Stderr)?;
            let integrators = if all_integrators { Integrator::ALL.to_vec() } else { integrators };
            let options = BenchOptions { sizes, backends, integrators, seconds, measure, collisions };
            // Every option is checked before the first measurement (`bench::run` does it too).
            options.validate(&base)?;
            springcut::bench::run(&base, &options, &mut |line| {
                println!("{}", serde_json::to_string(&line).expect("a bench line serialises"));
            })?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Soak { scenes, backends, scale, sample_every } => soak(&scenes, &backends, scale, sample_every),
    }
}

/// `soak`: each soak's JSON line as it ends, then the table; exit status 1 where one failed.
fn soak(scenes: &Path, backends: &[Backend], scale: f64, sample_every: u64) -> Result<ExitCode, Error> {
    use springcut::bench::{BenchLine, soak_case, soak_table, standard_runs};
    let runs = standard_runs(scale, |file| Scene::from_file(scenes.join(file)))?;
    let mut cases = Vec::new();
    for run in &runs {
        for &backend in backends {
            let case = soak_case(run, backend, sample_every)?;
            println!("{}", serde_json::to_string(&BenchLine::Soak(case.clone())).expect("a soak line serialises"));
            cases.push(case);
        }
    }
    print!("{}", soak_table(&cases));
    Ok(if cases.iter().all(|c| c.passed) { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// Writes `sim`'s snapshot with `blades` to `path`, unless the run diverged (its state is then
/// nothing to continue from, and an older snapshot there is kept).
/// Refuses an `--export` directory that is a file before any work is done (a missing one is
/// made at the end).
fn export_destination(dir: &Path) -> Result<(), Error> {
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => Err(Error::io(IoOperation::WriteExport, dir, ErrorKind::NotADirectory.into())),
        _ => Ok(()),
    }
}

/// `--export`: each piece's surface as OBJ and GLB; a diverged state is not written.
fn export_pieces(sim: &Simulation, dir: &Path, diverged: bool, json: bool) -> Result<(), Error> {
    if diverged {
        eprintln!("springcut: --export {} not written: the run diverged", dir.display());
        return Ok(());
    }
    let files = sim.export_pieces(dir)?;
    let line = format!("export     {} pieces to {} (OBJ and GLB)", files.len() / 2, dir.display());
    if json {
        eprintln!("{line}")
    } else {
        println!("{line}")
    }
    Ok(())
}

fn save_snapshot(sim: &Simulation, blades: Vec<Blade>, path: &Path, diverged: bool, json: bool) -> Result<(), Error> {
    if diverged {
        eprintln!(
            "springcut: --save {} not written: the run diverged, so its state is not one to continue",
            path.display()
        );
        return Ok(());
    }
    let mut snapshot = sim.snapshot()?;
    snapshot.blades = blades;
    snapshot.write_to(path)?;
    if !json {
        println!("snapshot   {} ({} steps, {:.3} s simulated)", path.display(), sim.steps_taken(), sim.time());
    }
    Ok(())
}

/// `--scene` missing (clap already refuses that unless `--resume` is given).
fn no_scene() -> Error {
    Error::InvalidField { field: "--scene".into(), message: "is required unless --resume is given".into() }
}

fn load(args: &SceneArgs) -> Result<(Scene, Backend), Error> {
    let path = args.scene.as_ref().ok_or_else(no_scene)?;
    let mut scene = Scene::from_file(path)?;
    if let Some(i) = args.integrator {
        scene.sim.integrator = i;
    }
    if let Some(dt) = args.dt {
        // Read as f64 and checked: an f32 parse turned 1e-50 into 0 ("got 0").
        scene.sim.dt = springcut::SimParams::dt_from_seconds("--dt", dt)?;
        scene.sim.auto_accuracy = None;
        // The scene's check words a bad value; it came from the flag, not the file.
        scene.validate().map_err(|e| match e {
            Error::InvalidField { field, message } if field == "sim.dt" => invalid("--dt", message),
            e => e,
        })?;
    }
    if let Some(n) = args.size {
        scene = one_body(scene, path)?.with_cube_of(n)?;
    }
    scene.validate()?;
    let backend = args.backend.unwrap_or(scene.backend);
    Ok((scene, backend))
}

/// [`Error::InvalidField`] on a flag.
fn invalid(field: impl Into<String>, message: impl Into<String>) -> Error {
    Error::InvalidField { field: field.into(), message: message.into() }
}

/// The scene, where it has one body: `--size` replaces the body, and would drop any others.
fn one_body(scene: Scene, path: &Path) -> Result<Scene, Error> {
    match scene.bodies.len() {
        1 => Ok(scene),
        n => Err(invalid(
            "--size",
            format!(
                "replaces the scene's body by a cube, but `{}` has {n} bodies and the others would be dropped; \
                 leave --size out, or change the bodies' sizes in the scene file",
                path.display()
            ),
        )),
    }
}

/// Refuses, before any work, an output file that cannot be written: its directory must exist
/// and the path must not be a directory. Nothing is created.
fn writable(path: &Path, operation: IoOperation) -> Result<(), Error> {
    if path.is_dir() {
        return Err(Error::io(operation, path, ErrorKind::IsADirectory.into()));
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(Error::io(operation, path, ErrorKind::NotADirectory.into())),
        Err(source) => Err(Error::io(operation, path, source)),
    }
}

/// Where [`print_meshes`] writes: stdout with the rest of a human summary, stderr beside
/// machine-read output, or only the warnings.
#[derive(Clone, Copy, PartialEq)]
enum Out {
    Stdout,
    Stderr,
    Quiet,
}

/// Per mesh body, what was read (file, vertices, triangles, closed or how open, volume) and
/// made (particles, springs, N·p³ against the mesh's volume); an open mesh is a warning on
/// stderr whatever `out` is.
fn print_meshes(scene: &Scene, out: Out) -> Result<(), Error> {
    for (n, body) in scene.bodies.iter().enumerate() {
        let Some(m) = body.mesh_report()? else { continue };
        let lines = [
            format!("mesh       body[{n}] `{}` × {}: {}", m.name, m.scale, m.summary),
            format!(
                "voxels     body[{n}] {} particles, {} springs at p = {} m: N·p³ = {:.6} m³, {:+.2} % of the mesh's",
                m.particles,
                m.springs,
                m.spacing,
                m.voxel_volume,
                100.0 * (m.voxel_volume / m.summary.volume - 1.0)
            ),
        ];
        for line in &lines {
            match out {
                Out::Stdout => println!("{line}"),
                Out::Stderr => eprintln!("{line}"),
                Out::Quiet => {}
            }
        }
        if !m.is_closed() {
            eprintln!(
                "springcut: warning: mesh `{}` is not closed ({} of {} edges open, {} non-manifold): each point's \
                 inside is a vote of three rays, so near the holes it is a guess; close the mesh in a modelling tool",
                m.name, m.summary.open_edges, m.summary.edges, m.summary.non_manifold_edges
            );
        }
    }
    Ok(())
}

/// `report` as one JSON line with `meshes` added: per mesh body what [`print_meshes`] prints
/// (file, scale, the mesh's summary, particles, springs, spacing, N·p³), empty for cuboids.
fn with_meshes(report: &impl serde::Serialize, scene: &Scene) -> Result<String, Error> {
    let mut line = serde_json::to_value(report).expect("a report serialises");
    let mut meshes = Vec::new();
    for body in &scene.bodies {
        meshes.extend(body.mesh_report()?);
    }
    line["meshes"] = serde_json::to_value(meshes).expect("a mesh report serialises");
    Ok(line.to_string())
}

/// `run`'s JSON line or human summary; the exit status of a divergence where the run diverged.
fn print_run(scene: &Scene, run: &HeadlessRun, json: bool) -> Result<ExitCode, Error> {
    let (sim, centroid, energy) = (&run.sim, run.centroid, run.energy);
    if json {
        println!("{}", with_meshes(&run.report()?, scene)?);
    } else {
        println!("scene      {} particles, {} springs", sim.particle_count(), sim.spring_count());
        println!("engine     {} ({})", engine_name(sim), sim.engine_choice().reason);
        println!(
            "stepping   {} steps of {:e} s with {} ({:.3} s simulated)",
            run.steps,
            sim.sim_params().dt,
            sim.sim_params().integrator,
            sim.time()
        );
        match run.particle_steps_per_s() {
            Some(rate) => println!("speed      {:.3} s wall, {:.2} M particle-steps/s", run.seconds, rate / 1e6),
            None => println!(
                "speed      {:.3} s wall (no throughput: diverged after {} of {} steps)",
                run.seconds, run.steps, run.requested
            ),
        }
        println!("centroid   [{:.4}, {:.4}, {:.4}] m", centroid.x, centroid.y, centroid.z);
        if scene.collision.enabled {
            let c = sim.contacts()?;
            println!("contacts   {} pairs in the last step, deepest overlap {:.2e} m", c.pairs, c.max_penetration);
        }
        println!(
            "energy     kinetic {:.4} J, elastic {:.4} J, gravity {:.4} J, total {:.4} J",
            energy.kinetic,
            energy.elastic,
            energy.gravity,
            energy.total()
        );
    }
    match &run.diverged {
        Some(e) => {
            eprintln!("springcut: {}", e.with_causes());
            Ok(ExitCode::from(exit_status(e)))
        }
        None => Ok(ExitCode::SUCCESS),
    }
}

fn print_cut(r: &ExperimentReport, scene: &Scene, json: bool) -> Result<(), Error> {
    if json {
        println!("{}", with_meshes(&ExperimentLine::from(r), scene)?);
    } else {
        println!(
            "{} blade steps ({:.4} m) cut {} links ({} link tests on {} particles): {} pieces",
            r.blade_steps, r.blade_travel, r.cut.links_cut, r.cut.links_tested, r.cut.particles_tested, r.cut.pieces
        );
        println!("{:>6} {:>10} {:>16} {:>16}", "piece", "particles", "displacement m", "shape error m");
        for (n, p) in r.pieces.iter().enumerate() {
            println!("{n:>6} {:>10} {:>16.5} {:>16.5}", p.particles, p.displacement, p.shape_error);
        }
    }
    Ok(())
}

#[cfg(feature = "gpu")]
fn render(path: &Path, picture: &Picture, out: &Path) -> Result<ExitCode, Error> {
    let Picture { steps, cut, size, backend, explode, particles, smooth } = *picture;
    writable(out, IoOperation::WriteImage)?;
    let scene = Scene::from_file(path)?;
    let mut sim = springcut::Simulation::new(&scene, backend)?;
    let mut blade = None;
    if cut {
        let mut b = *scene.blades.first().ok_or_else(|| Error::InvalidField {
            field: "blade".into(),
            message: "--cut needs a [[blade]] in the scene".into(),
        })?;
        let (report, _) = springcut::experiment::sweep_blade(&mut sim, &mut b, CutMode::Swept, None)?;
        println!("cut {} links: {} pieces", report.links_cut, report.pieces);
        blade = Some(b);
    }
    sim.step(steps)?;
    if explode > 0.0 {
        explode_pieces(&mut sim, explode)?;
    }
    let renderer = save_picture(&sim, size, blade, [particles, smooth], out)?;
    let engine = match sim.gpu_context() {
        Some(ctx) => format!("the GPU engine on {}", ctx.info.name),
        None => "the CPU engine".to_string(),
    };
    println!(
        "wrote {} ({}×{}): {} particles, {} pieces, {:.3} s simulated on {engine}, drawn on {}",
        out.display(),
        size[0],
        size[1],
        sim.particle_count(),
        sim.pieces()?.len(),
        sim.time(),
        renderer.context().info.name
    );
    Ok(ExitCode::SUCCESS)
}

/// What `springcut render` draws: after how much simulation, how large, how.
#[derive(Clone, Copy)]
#[cfg_attr(not(feature = "gpu"), allow(dead_code))]
struct Picture {
    steps: u64,
    cut: bool,
    size: [u32; 2],
    backend: Backend,
    explode: f32,
    particles: bool,
    smooth: bool,
}

/// Moves each piece `distance` away from the pieces' common centre (horizontally).
#[cfg(feature = "gpu")]
fn explode_pieces(sim: &mut springcut::Simulation, distance: f32) -> Result<(), Error> {
    let pieces = sim.pieces()?;
    let centre = pieces.iter().map(|p| p.centroid).sum::<Vec3>() / pieces.len().max(1) as f32;
    let mut x = sim.positions()?;
    for piece in &pieces {
        let away = (piece.centroid - centre) * Vec3::new(1.0, 0.0, 1.0);
        let shift = away.normalize_or_zero() * distance;
        piece.particles.iter().for_each(|&i| x[i as usize] += shift);
    }
    sim.set_positions(&x)
}

/// Renders `sim` as the app shows it (room on, no springs or strain) to the PNG `out`: the
/// particles as spheres or the surfaces, smooth or flat.
#[cfg(feature = "gpu")]
fn save_picture(
    sim: &springcut::Simulation,
    size: [u32; 2],
    blade: Option<Blade>,
    [particles, smooth]: [bool; 2],
    out: &Path,
) -> Result<springcut::render::Renderer, Error> {
    use springcut::render::{Renderer, View, default_camera};
    let mut renderer = Renderer::for_simulation(sim, wgpu::TextureFormat::Rgba8UnormSrgb)?;
    let camera = default_camera(sim)?;
    let base = if particles { View::particles(camera, size) } else { View::new(camera, size) };
    let view = View { blade, smooth, ..base };
    renderer.render_image(sim, &view)?.save_png(out)?;
    Ok(renderer)
}

/// What `app` was asked for; the headless demo honours all of it but the script.
struct AppArgs {
    scene: PathBuf,
    frames: Option<u64>,
    screenshot: Option<PathBuf>,
    script: Option<PathBuf>,
    size: Option<u32>,
    report: Option<PathBuf>,
    record: Option<PathBuf>,
}

impl AppArgs {
    /// Checks every flag and output path before a window opens or a step runs.
    fn check(&self) -> Result<(), Error> {
        if self.frames == Some(0) {
            return Err(invalid(
                "--frames",
                "must be at least 1: the app quits after that many frames; leave it out to run until the window \
                 is closed",
            ));
        }
        if let Some(path) = &self.screenshot {
            writable(path, IoOperation::WriteImage)?;
        }
        if let Some(path) = &self.report {
            writable(path, IoOperation::WriteReport)?;
        }
        let scene = Scene::from_file(&self.scene)?;
        if self.size.is_some() {
            one_body(scene, &self.scene)?;
        }
        Ok(())
    }
}

#[cfg(feature = "app")]
fn app(args: AppArgs) -> Result<ExitCode, Error> {
    args.check()?;
    let script = match &args.script {
        Some(path) => Some(springcut::app::script::Script::parse(
            &std::fs::read_to_string(path).map_err(|source| Error::io(IoOperation::ReadScript, path, source))?,
        )?),
        None => None,
    };
    let options = springcut::app::AppOptions {
        scene: args.scene.clone(),
        frames: args.frames,
        screenshot: args.screenshot.clone(),
        script,
        size: args.size,
        report: args.report.clone(),
        record: args.record.clone(),
    };
    match springcut::app::run(options) {
        Ok(()) => Ok(ExitCode::SUCCESS),
        Err(Error::NoDisplay { reason, source }) if args.script.is_some() || args.record.is_some() => {
            let flag = if args.script.is_some() { "--script drives" } else { "--record records" };
            Err(Error::NoDisplay { reason: format!("{reason}; {flag} the window and cannot run headless"), source })
        }
        Err(e @ Error::NoDisplay { .. }) => {
            println!("{}: running the demo headless instead", without_source_locations(&e.with_causes()));
            headless_demo(&args)
        }
        Err(e) => Err(e),
    }
}

#[cfg(not(feature = "app"))]
fn app(args: AppArgs) -> Result<ExitCode, Error> {
    args.check()?;
    if args.script.is_some() {
        return Err(invalid(
            "--script",
            "drives the app's window, and this springcut was built without the `app` feature",
        ));
    }
    println!("built without the `app` feature: running the demo headless");
    headless_demo(&args)
}

/// The demo without a window: cut with the scene's first blade, simulate 2 s (or what
/// `--frames` frames would), and write the picture and the report only where they were asked
/// for: no file the user did not name.
#[cfg(feature = "gpu")]
fn headless_demo(args: &AppArgs) -> Result<ExitCode, Error> {
    use springcut::Simulation;
    let mut scene = Scene::from_file(&args.scene)?;
    if let Some(n) = args.size {
        scene = scene.with_cube_of(n)?;
    }
    let mut sim = Simulation::new(&scene, Backend::Gpu).or_else(|_| Simulation::new(&scene, Backend::Cpu))?;
    let start = sim.centroid()?;
    let mut blade = scene.blades.first().copied();
    let mut cut = None;
    if let Some(b) = blade.as_mut() {
        let (report, steps) = springcut::experiment::sweep_blade(&mut sim, b, CutMode::Swept, None)?;
        println!("cut: {steps} blade steps broke {} links into {} pieces", report.links_cut, report.pieces);
        cut = Some((report, steps));
    }
    let params = sim.sim_params();
    let steps = match args.frames {
        Some(frames) => frames.saturating_mul(u64::from(params.substeps.max(1))),
        None => (2.0 / params.dt as f64) as u64,
    };
    sim.step(steps)?;
    match &args.screenshot {
        Some(out) => {
            save_picture(&sim, [1280, 800], blade, [false, false], out)?;
            println!("wrote {}", out.display());
        }
        None => println!("no picture written (--screenshot FILE saves one)"),
    }
    if let Some(path) = &args.report {
        let v = |p: Vec3| [p.x, p.y, p.z];
        let report = serde_json::json!({
            "headless": true,
            "frames": args.frames,
            "steps": steps,
            "engine": sim.engine_choice().engine.name(),
            "time": sim.time(),
            "particles": sim.particle_count(),
            "pieces": sim.piece_count(),
            "centroid_start": v(start),
            "centroid": v(sim.centroid()?),
            "blade_steps": cut.as_ref().map(|c| c.1),
            "links_cut": cut.as_ref().map(|c| c.0.links_cut),
        });
        std::fs::write(path, report.to_string()).map_err(|source| Error::io(IoOperation::WriteReport, path, source))?;
        println!("wrote {}", path.display());
    }
    for (n, p) in sim.pieces()?.iter().enumerate() {
        println!(
            "piece {n}: {} particles, centroid [{:.3}, {:.3}, {:.3}]",
            p.particles.len(),
            p.centroid.x,
            p.centroid.y,
            p.centroid.z
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(not(feature = "gpu"))]
fn render(_: &Path, _: &Picture, _: &Path) -> Result<ExitCode, Error> {
    Err(without("render", "gpu"))
}

#[cfg(not(feature = "gpu"))]
fn headless_demo(_: &AppArgs) -> Result<ExitCode, Error> {
    Err(without("app", "gpu"))
}

/// The study's sweeps by name (`springcut::study::Sweep::NAMES`, repeated here so that the
/// argument parses in a build without the `study` feature).
const SWEEPS: [&str; 4] = ["accuracy", "stability", "cut-resolution", "elasticity"];

#[cfg(feature = "study")]
fn study(
    scene_path: &Path,
    out: &Path,
    quick: bool,
    backends: Vec<Backend>,
    sweep: &[String],
) -> Result<ExitCode, Error> {
    use springcut::study::Sweep;
    let scene = Scene::from_file(scene_path)?;
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let options = springcut::study::StudyOptions { backends, quick, progress };
    let sweeps: Vec<Sweep> = if sweep.is_empty() {
        Sweep::ALL.to_vec()
    } else {
        sweep
            .iter()
            .map(|name| {
                name.parse::<Sweep>()
                    .map_err(|e| Error::InvalidField { field: "--sweep".into(), message: e.to_string() })
            })
            .collect::<Result<_, _>>()?
    };
    let study = springcut::study::run_sweeps(&scene, &scene_path.display().to_string(), &options, &sweeps, out)?;
    for p in springcut::study::charts::pareto_front(&study.points) {
        println!(
            "pareto: {} dt = {:.3e} s ({} steps per 1/60 s): error {:.2e}, {:.3} s per simulated s ({})",
            p.integrator,
            p.dt,
            p.substeps,
            p.error.unwrap_or_default(),
            p.seconds,
            p.backend
        );
    }
    for s in &study.stability {
        println!(
            "stability: {} k = {:.0} N/m, c = {}: measured {:.3e} s, predicted {:.3e} s",
            s.integrator, s.stiffness, s.damping, s.measured_dt, s.predicted_dt
        );
    }
    for why in &study.skipped {
        println!("skipped: {why}");
    }
    for c in &study.cut_resolution {
        println!(
            "cut: p = {} m ({} particles): {} pieces, mass error {:.2e}, centroid error {:.2e} m, surface volume error \
             {:.2e}, {:.3} s",
            c.spacing, c.particles, c.pieces, c.mass_error, c.centroid_error, c.surface_volume_error, c.seconds
        );
    }
    for e in &study.elasticity {
        println!(
            "elasticity: {} {} ν = {} ({} across, p = {:.4} m): measured {:.5e}, analytic {:.5e}, error {:+.2}%{} ({})",
            e.case,
            e.quantity,
            e.poisson_ratio,
            e.across,
            e.spacing,
            e.measured,
            e.analytic,
            100.0 * e.error,
            if e.settled { "" } else { ", NOT settled" },
            e.backend
        );
    }
    for (case, quantity, nu, backend, order) in springcut::study::elasticity::orders(&study.elasticity) {
        if let Some(order) = order {
            println!("elasticity: {case} {quantity} ν = {nu}: observed order {order:.2} ({backend})");
        }
    }
    let charts = if study.elasticity.is_empty() { "{pareto,stability}" } else { "{pareto,stability,elasticity}" };
    println!("wrote {}/{charts}.{{svg,png}}, study.json, study.csv", out.display());
    Ok(ExitCode::SUCCESS)
}

#[cfg(feature = "study")]
fn replot_study(out: &Path) -> Result<ExitCode, Error> {
    let study = springcut::study::Study::read(out)?;
    springcut::study::charts::write_all(&study, out)?;
    println!("redrew {}/{{pareto,stability}}.{{svg,png}} from study.json", out.display());
    Ok(ExitCode::SUCCESS)
}

#[cfg(not(feature = "study"))]
fn replot_study(_: &Path) -> Result<ExitCode, Error> {
    Err(without("study", "study"))
}

#[cfg(not(feature = "study"))]
fn study(_: &Path, _: &Path, _: bool, _: Vec<Backend>, _: &[String]) -> Result<ExitCode, Error> {
    Err(without("study", "study"))
}

/// The error of a command this build left out.
#[cfg(any(not(feature = "gpu"), not(feature = "study")))]
fn without(command: &str, feature: &str) -> Error {
    Error::InvalidField {
        field: command.into(),
        message: format!("this springcut was built without the `{feature}` feature"),
    }
}
