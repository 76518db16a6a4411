//! The `springcut` command line: run a scene headless, or benchmark the engines. It parses the
//! arguments, calls the library and prints; the benchmarks are `springcut::bench`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::str::FromStr;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand};
use glam::Vec3;
use springcut::bench::{BenchOptions, Collisions, HeadlessRun, Measure, engine_name};
use springcut::experiment::{CutExperiment, ExperimentLine, ExperimentReport, run_cut_experiment};
use springcut::{Backend, Blade, CutMode, Error, Integrator, Material, Scene};

#[derive(Parser)]
#[command(name = "springcut", version, about = "Deformable mass-spring lattices on the GPU, cut with a virtual blade")]
struct Cli {
    /// Without a command: the desktop app on `scenes/cut-demo.toml` (headless demo where no
    /// display is available).
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// The desktop app. Where no display is available it runs the demo headless instead.
    App {
        /// Scene file.
        #[arg(long, default_value = "scenes/cut-demo.toml")]
        scene: PathBuf,
        /// Quit after this many frames.
        #[arg(long)]
        frames: Option<u64>,
        /// Save the last frame as a PNG (with --frames).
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
    },
    /// Runs a scene headless and prints a summary.
    Run {
        #[command(flatten)]
        scene: SceneArgs,
        /// Integration steps to run.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Prints one JSON line instead of the human summary.
        #[arg(long)]
        json: bool,
    },
    /// The cut experiment: settle, sweep the scene's blade through the body, simulate on, and
    /// report each piece's displacement and shape error.
    Cut {
        /// Scene file with a `[[blade]]` (unless `--blade` is given).
        #[arg(long)]
        scene: PathBuf,
        /// Replaces every body's material by a preset.
        #[arg(long, value_parser = named::<Material>(Material::PRESETS))]
        material: Option<Material>,
        /// Engine (default: the scene's).
        #[arg(long, value_parser = named::<Backend>(Backend::NAMES))]
        backend: Option<Backend>,
        /// The blade as ax,ay,az,bx,by,bz,dx,dy,dz,width (overrides the scene's first blade).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        blade: Option<Vec<f32>>,
        /// Blade step Δs in metres (default: the scene's).
        #[arg(long)]
        step: Option<f32>,
        /// How far the blade advances, metres (default: until it has passed the body).
        #[arg(long)]
        sweep: Option<f32>,
        /// Swept (default) or discrete cutting.
        #[arg(long, default_value = "swept", value_parser = named::<CutMode>(CutMode::NAMES))]
        mode: CutMode,
        /// Seconds simulated before the cut.
        #[arg(long, default_value_t = 0.0)]
        settle: f64,
        /// Seconds simulated after the cut.
        #[arg(long, default_value_t = 2.0)]
        after: f64,
        /// Prints one JSON line instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Renders a scene offscreen to a PNG with the app's renderer.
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
    },
    /// The integrator study: error against cost for every integrator, and the largest stable
    /// dt against stiffness; writes pareto.svg/.png, stability.svg/.png, study.json, study.csv.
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
    },
    /// Measures particle-steps per second on cube-drop for several sizes and both engines;
    /// prints one JSON line per case.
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
        /// Wall-clock seconds to measure each case for.
        #[arg(long, default_value_t = BenchOptions::default().seconds)]
        seconds: f64,
        /// JSON lines (the only output format; accepted for symmetry with `run`).
        #[arg(long)]
        json: bool,
        /// Measures one blade step instead (culled and brute force) on each size and engine.
        #[arg(long)]
        cut: bool,
        /// Measures one pick (a ray through the body's centre) instead.
        #[arg(long)]
        pick: bool,
        /// Times each kernel (GPU) or pass (CPU) of a step on its own instead: where a step's
        /// time goes.
        #[arg(long)]
        profile: bool,
        /// Particle contacts: as the scene says (default), on, off, or both (each case twice,
        /// then a `{"case": "contacts", "ratio_to_without": ...}` line).
        #[arg(long, value_parser = named::<Collisions>(Collisions::NAMES))]
        collisions: Option<Collisions>,
    },
}

#[derive(clap::Args)]
struct SceneArgs {
    /// Scene file (TOML).
    #[arg(long)]
    scene: PathBuf,
    /// Engine (default: the scene's `[sim] backend`).
    #[arg(long, value_parser = named::<Backend>(Backend::NAMES))]
    backend: Option<Backend>,
    /// Integrator (default: the scene's).
    #[arg(long, value_parser = named::<Integrator>(Integrator::NAMES))]
    integrator: Option<Integrator>,
    /// Time step in seconds (default: the scene's).
    #[arg(long)]
    dt: Option<f64>,
    /// Replaces the body by an N×N×N-particle cube of the same spacing and material.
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
            eprintln!("springcut: {}", as_flags(e).with_causes());
            ExitCode::from(2)
        }
    }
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
    });
    match command {
        Command::App { scene, frames, screenshot, script, size, report } => {
            app(scene, frames, screenshot, script, size, report)
        }
        Command::Study { scene, out, quick, backends, replot } => {
            if replot {
                replot_study(&out)
            } else {
                study(&scene, &out, quick, backends)
            }
        }
        Command::Run { scene, steps, json } => {
            let (scene, backend) = load(&scene)?;
            print_run(&scene, &HeadlessRun::new(&scene, backend, steps)?, json)
        }
        Command::Cut { scene, material, backend, blade, step, sweep, mode, settle, after, json } => {
            let mut scene = Scene::from_file(&scene)?;
            if let Some(material) = material {
                scene.bodies.iter_mut().for_each(|b| b.material = material);
            }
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
                None => *scene.blades.first().ok_or_else(|| Error::InvalidField {
                    field: "blade".into(),
                    message: "the scene has no [[blade]]; add one or pass --blade".into(),
                })?,
            };
            if let Some(ds) = step {
                blade.set_step(ds)?;
            }
            let experiment = CutExperiment { blade, mode, sweep, settle, after };
            let report = run_cut_experiment(&scene, backend.unwrap_or(scene.backend), &experiment)?;
            print_cut(&report, json);
            Ok(ExitCode::SUCCESS)
        }
        Command::Render { scene, steps, cut, width, height, backend, out } => {
            render(&scene, steps, cut, [width, height], backend, &out)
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
            collisions,
        } => {
            let base = Scene::from_file(&scene)?;
            let measure = match (profile, pick, cut) {
                (true, _, _) => Measure::Profile,
                (_, true, _) => Measure::Pick,
                (_, _, true) => Measure::Cut,
                _ => Measure::Steps,
            };
            let integrators = if all_integrators { Integrator::ALL.to_vec() } else { integrators };
            let options = BenchOptions { sizes, backends, integrators, seconds, measure, collisions };
            springcut::bench::run(&base, &options, &mut |line| {
                println!("{}", serde_json::to_string(&line).expect("a bench line serialises"));
            })?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn load(args: &SceneArgs) -> Result<(Scene, Backend), Error> {
    let mut scene = Scene::from_file(&args.scene)?;
    if let Some(i) = args.integrator {
        scene.sim.integrator = i;
    }
    if let Some(dt) = args.dt {
        // Read as f64 and checked: an f32 parse turned 1e-50 into 0 ("got 0").
        scene.sim.dt = springcut::SimParams::dt_from_seconds("--dt", dt)?;
        scene.sim.auto_accuracy = None;
    }
    if let Some(n) = args.size {
        scene = scene.with_cube_of(n)?;
    }
    scene.validate()?;
    let backend = args.backend.unwrap_or(scene.backend);
    Ok((scene, backend))
}

/// `run`'s JSON line or human summary; exit status 3 where the run diverged.
fn print_run(scene: &Scene, run: &HeadlessRun, json: bool) -> Result<ExitCode, Error> {
    let (sim, centroid, energy) = (&run.sim, run.centroid, run.energy);
    if json {
        println!("{}", serde_json::to_string(&run.report()?).expect("a run report serialises"));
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
            Ok(ExitCode::from(3))
        }
        None => Ok(ExitCode::SUCCESS),
    }
}

fn print_cut(r: &ExperimentReport, json: bool) {
    if json {
        println!("{}", serde_json::to_string(&ExperimentLine::from(r)).expect("a cut report serialises"));
    } else {
        println!(
            "{} blade steps cut {} links ({} link tests on {} particles): {} pieces",
            r.blade_steps, r.cut.links_cut, r.cut.links_tested, r.cut.particles_tested, r.cut.pieces
        );
        println!("{:>6} {:>10} {:>16} {:>16}", "piece", "particles", "displacement m", "shape error m");
        for (n, p) in r.pieces.iter().enumerate() {
            println!("{n:>6} {:>10} {:>16.5} {:>16.5}", p.particles, p.displacement, p.shape_error);
        }
    }
}

#[cfg(feature = "gpu")]
fn render(path: &Path, steps: u64, cut: bool, size: [u32; 2], backend: Backend, out: &Path) -> Result<ExitCode, Error> {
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
    let renderer = save_picture(&sim, size, blade, out)?;
    println!(
        "wrote {} ({}×{}): {} particles, {} pieces, {:.3} s simulated on {}",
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

/// Renders `sim` as the app shows it (room on, no springs or strain) to the PNG `out`.
#[cfg(feature = "gpu")]
fn save_picture(
    sim: &springcut::Simulation,
    size: [u32; 2],
    blade: Option<Blade>,
    out: &Path,
) -> Result<springcut::render::Renderer, Error> {
    use springcut::render::{Renderer, View, default_camera};
    let mut renderer = Renderer::for_simulation(sim, wgpu::TextureFormat::Rgba8UnormSrgb)?;
    let view = View {
        camera: default_camera(sim)?,
        size,
        room: true,
        blade,
        preview: Vec::new(),
        springs: false,
        strain: false,
    };
    renderer.render_image(sim, &view)?.save_png(out)?;
    Ok(renderer)
}

#[cfg(feature = "app")]
fn app(
    scene: PathBuf,
    frames: Option<u64>,
    screenshot: Option<PathBuf>,
    script: Option<PathBuf>,
    size: Option<u32>,
    report: Option<PathBuf>,
) -> Result<ExitCode, Error> {
    let script = match script {
        Some(path) => Some(springcut::app::script::Script::parse(
            &std::fs::read_to_string(&path).map_err(|source| Error::Io { path: path.display().to_string(), source })?,
        )?),
        None => None,
    };
    let options = springcut::app::AppOptions { scene: scene.clone(), frames, screenshot, script, size, report };
    match springcut::app::run(options) {
        Ok(()) => Ok(ExitCode::SUCCESS),
        Err(e @ Error::NoDisplay { .. }) => {
            println!("{}: running the demo headless instead", e.with_causes());
            headless_demo(&scene)
        }
        Err(e) => Err(e),
    }
}

#[cfg(not(feature = "app"))]
fn app(
    scene: PathBuf,
    _: Option<u64>,
    _: Option<PathBuf>,
    _: Option<PathBuf>,
    _: Option<u32>,
    _: Option<PathBuf>,
) -> Result<ExitCode, Error> {
    println!("built without the `app` feature: running the demo headless");
    headless_demo(&scene)
}

/// The demo without a window: cut with the scene's first blade, simulate 2 s, render a PNG.
#[cfg(feature = "gpu")]
fn headless_demo(scene_path: &Path) -> Result<ExitCode, Error> {
    use springcut::Simulation;
    let scene = Scene::from_file(scene_path)?;
    let mut sim = Simulation::new(&scene, Backend::Gpu).or_else(|_| Simulation::new(&scene, Backend::Cpu))?;
    let mut blade = scene.blades.first().copied();
    if let Some(b) = blade.as_mut() {
        let (report, steps) = springcut::experiment::sweep_blade(&mut sim, b, CutMode::Swept, None)?;
        println!("cut: {steps} blade steps broke {} links into {} pieces", report.links_cut, report.pieces);
    }
    sim.step((2.0 / sim.sim_params().dt as f64) as u64)?;
    let out = PathBuf::from("cut-demo.png");
    save_picture(&sim, [1280, 800], blade, &out)?;
    let path = std::fs::canonicalize(&out).unwrap_or(out);
    println!("wrote {}", path.display());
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
fn render(_: &Path, _: u64, _: bool, _: [u32; 2], _: Backend, _: &Path) -> Result<ExitCode, Error> {
    Err(without("render", "gpu"))
}

#[cfg(not(feature = "gpu"))]
fn headless_demo(_: &Path) -> Result<ExitCode, Error> {
    Err(without("app", "gpu"))
}

#[cfg(feature = "study")]
fn study(scene_path: &Path, out: &Path, quick: bool, backends: Vec<Backend>) -> Result<ExitCode, Error> {
    let scene = Scene::from_file(scene_path)?;
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let options = springcut::study::StudyOptions { backends, quick, progress };
    let study = springcut::study::run_study(&scene, &scene_path.display().to_string(), &options, out)?;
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
            "cut: p = {} m ({} particles): {} pieces, mass error {:.2e}, centroid error {:.2e} m, {:.3} s",
            c.spacing, c.particles, c.pieces, c.mass_error, c.centroid_error, c.seconds
        );
    }
    println!("wrote {}/{{pareto,stability}}.{{svg,png}}, study.json, study.csv", out.display());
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
fn study(_: &Path, _: &Path, _: bool, _: Vec<Backend>) -> Result<ExitCode, Error> {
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
