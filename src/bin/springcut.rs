//! The `springcut` command line: run a scene headless, or benchmark the engines.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use glam::Vec3;
use serde_json::json;
use springcut::experiment::{CutExperiment, ExperimentReport, benchmark_blade, run_cut_experiment, sweep_blade};
use springcut::render::{Renderer, View, default_camera};
use springcut::{Backend, Blade, CutMode, EngineKind, Error, Integrator, Material, Scene, Simulation};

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
        #[arg(long)]
        material: Option<MaterialArg>,
        /// Engine (default: the scene's).
        #[arg(long)]
        backend: Option<BackendArg>,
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
        #[arg(long, default_value = "swept")]
        mode: ModeArg,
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
        #[arg(long, default_value = "gpu")]
        backend: BackendArg,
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
        #[arg(long, value_delimiter = ',', default_value = "cpu")]
        backends: Vec<BackendArg>,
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
        #[arg(long, value_delimiter = ',', default_values_t = [8, 16, 32, 64, 128])]
        sizes: Vec<u32>,
        /// Engines to measure.
        #[arg(long, value_delimiter = ',', default_values_t = [BackendArg::Cpu, BackendArg::Gpu])]
        backends: Vec<BackendArg>,
        /// Integrators to measure (default: the scene's).
        #[arg(long, alias = "integrator", value_delimiter = ',')]
        integrators: Vec<IntegratorArg>,
        /// Measures every integrator.
        #[arg(long)]
        all_integrators: bool,
        /// Wall-clock seconds to measure each case for.
        #[arg(long, default_value_t = 2.0)]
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
        #[arg(long)]
        collisions: Option<CollisionsArg>,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, ValueEnum)]
enum CollisionsArg {
    On,
    Off,
    Both,
}

#[derive(clap::Args)]
struct SceneArgs {
    /// Scene file (TOML).
    #[arg(long)]
    scene: PathBuf,
    /// Engine (default: the scene's `[sim] backend`).
    #[arg(long)]
    backend: Option<BackendArg>,
    /// Integrator (default: the scene's).
    #[arg(long)]
    integrator: Option<IntegratorArg>,
    /// Time step in seconds (default: the scene's).
    #[arg(long)]
    dt: Option<f32>,
    /// Replaces the body by an N×N×N-particle cube of the same spacing and material.
    #[arg(long)]
    size: Option<u32>,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum BackendArg {
    Gpu,
    Cpu,
    Auto,
}

impl std::fmt::Display for BackendArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.to_possible_value().expect("no skipped values").get_name())
    }
}

impl From<BackendArg> for Backend {
    fn from(b: BackendArg) -> Self {
        match b {
            BackendArg::Gpu => Backend::Gpu,
            BackendArg::Cpu => Backend::Cpu,
            BackendArg::Auto => Backend::Auto,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum MaterialArg {
    Rigid,
    Soft,
    VerySoft,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    Swept,
    Discrete,
}

#[derive(Clone, Copy, ValueEnum)]
enum IntegratorArg {
    SeedVerlet,
    SymplecticEuler,
    ExplicitEuler,
    VelocityVerlet,
    Xpbd,
    ImplicitEuler,
}

impl From<IntegratorArg> for Integrator {
    fn from(i: IntegratorArg) -> Self {
        match i {
            IntegratorArg::SeedVerlet => Integrator::SeedVerlet,
            IntegratorArg::SymplecticEuler => Integrator::SymplecticEuler,
            IntegratorArg::ExplicitEuler => Integrator::ExplicitEuler,
            IntegratorArg::VelocityVerlet => Integrator::VelocityVerlet,
            IntegratorArg::Xpbd => Integrator::Xpbd,
            IntegratorArg::ImplicitEuler => Integrator::ImplicitEuler,
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("springcut: {e}");
            ExitCode::from(2)
        }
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
                study(&scene, &out, quick, &backends)
            }
        }
        Command::Run { scene, steps, json } => {
            let (scene, backend) = load(&scene)?;
            run_scene(&scene, backend, steps, json)
        }
        Command::Cut { scene, material, backend, blade, step, sweep, mode, settle, after, json } => {
            let mut scene = Scene::from_file(&scene)?;
            if let Some(m) = material {
                let material = match m {
                    MaterialArg::Rigid => Material::rigid(),
                    MaterialArg::Soft => Material::soft(),
                    MaterialArg::VerySoft => Material::very_soft(),
                };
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
            let mode = match mode {
                ModeArg::Swept => CutMode::Swept,
                ModeArg::Discrete => CutMode::Discrete,
            };
            let backend = backend.map_or(scene.backend, Backend::from);
            let experiment = CutExperiment { blade, mode, sweep, settle, after };
            let report = run_cut_experiment(&scene, backend, &experiment)?;
            print_cut(&report, json);
            Ok(ExitCode::SUCCESS)
        }
        Command::Render { scene, steps, cut, width, height, backend, out } => {
            let scene = Scene::from_file(&scene)?;
            let mut sim = Simulation::new(&scene, backend.into())?;
            let mut blade = None;
            if cut {
                let mut b = *scene.blades.first().ok_or_else(|| Error::InvalidField {
                    field: "blade".into(),
                    message: "--cut needs a [[blade]] in the scene".into(),
                })?;
                let (report, _) = sweep_blade(&mut sim, &mut b, CutMode::Swept, None)?;
                println!("cut {} links: {} pieces", report.links_cut, report.pieces);
                blade = Some(b);
            }
            sim.step(steps)?;
            let mut renderer = Renderer::for_simulation(&sim, wgpu::TextureFormat::Rgba8UnormSrgb)?;
            let view = View {
                camera: default_camera(&sim)?,
                size: [width, height],
                room: true,
                blade,
                preview: Vec::new(),
                springs: false,
                strain: false,
            };
            renderer.render_image(&sim, &view)?.save_png(&out)?;
            println!(
                "wrote {} ({width}×{height}): {} particles, {} pieces, {:.3} s simulated on {}",
                out.display(),
                sim.particle_count(),
                sim.pieces()?.len(),
                sim.time(),
                renderer.context().info.name
            );
            Ok(ExitCode::SUCCESS)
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
            let mut base = Scene::from_file(&scene)?;
            match collisions {
                Some(CollisionsArg::On) => base.collision.enabled = true,
                Some(CollisionsArg::Off) => base.collision.enabled = false,
                _ => {}
            }
            let both = collisions == Some(CollisionsArg::Both);
            let integrators: Vec<Integrator> = if all_integrators {
                Integrator::ALL.to_vec()
            } else if integrators.is_empty() {
                vec![base.sim.integrator]
            } else {
                integrators.into_iter().map(Into::into).collect()
            };
            if !(pick || cut || profile) {
                println!("{}", json!({ "case": "memory", "host_copy_gb_s": host_copy_bandwidth() }));
                // The scene as given (cube-drop's 10³ cube): active, then at rest.
                for &b in &backends {
                    bench_resting(&base, b.into(), seconds)?;
                }
            }
            for &integrator in &integrators {
                let mut base = base.clone();
                base.sim.integrator = integrator;
                for &n in &sizes {
                    let scene = base.clone().with_cube_of(n)?;
                    for &b in &backends {
                        let result = if profile {
                            bench_profile(&scene, b.into())
                        } else if pick {
                            bench_pick(&scene, b.into(), seconds)
                        } else if cut {
                            bench_cut(&scene, b.into(), seconds)
                        } else if both {
                            bench_contacts(&scene, b.into(), seconds)
                        } else {
                            bench(&scene, b.into(), seconds).map(|_| ())
                        };
                        match result {
                            // A size that does not fit one engine is a finding, not a failure.
                            Err(e @ Error::TooLarge { .. }) => println!(
                                "{}",
                                json!({ "case": "too_large", "particles": scene.layout()?.len(),
                                        "backend": format!("{b:?}").to_lowercase(), "error": e.to_string() })
                            ),
                            other => other?,
                        }
                    }
                }
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn load(args: &SceneArgs) -> Result<(Scene, Backend), Error> {
    let mut scene = Scene::from_file(&args.scene)?;
    if let Some(i) = args.integrator {
        scene.sim.integrator = i.into();
    }
    if let Some(dt) = args.dt {
        scene.sim.dt = dt;
        scene.sim.auto_accuracy = None;
    }
    if let Some(n) = args.size {
        scene = scene.with_cube_of(n)?;
    }
    scene.validate()?;
    let backend = args.backend.map_or(scene.backend, Backend::from);
    Ok((scene, backend))
}

fn engine_name(sim: &Simulation) -> &'static str {
    match sim.engine_choice().engine {
        EngineKind::Cpu => "cpu",
        EngineKind::Gpu => "gpu",
    }
}

fn print_cut(r: &ExperimentReport, json: bool) {
    if json {
        let pieces: Vec<_> = r
            .pieces
            .iter()
            .map(|p| json!({"particles": p.particles, "displacement": p.displacement, "shape_error": p.shape_error}))
            .collect();
        let line = json!({
            "links_cut": r.cut.links_cut,
            "links_tested": r.cut.links_tested,
            "particles_tested": r.cut.particles_tested,
            "pieces": r.cut.pieces,
            "blade_steps": r.blade_steps,
            "simulated_seconds": r.simulation_seconds,
            "piece_reports": pieces,
        });
        println!("{line}");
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
        Err(Error::NoDisplay(why)) => {
            println!("no display ({why}): running the demo headless instead");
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
fn headless_demo(scene_path: &std::path::Path) -> Result<ExitCode, Error> {
    let scene = Scene::from_file(scene_path)?;
    let mut sim = Simulation::new(&scene, Backend::Gpu).or_else(|_| Simulation::new(&scene, Backend::Cpu))?;
    let mut blade = scene.blades.first().copied();
    if let Some(b) = blade.as_mut() {
        let (report, steps) = sweep_blade(&mut sim, b, CutMode::Swept, None)?;
        println!("cut: {steps} blade steps broke {} links into {} pieces", report.links_cut, report.pieces);
    }
    sim.step((2.0 / sim.sim_params().dt as f64) as u64)?;
    let mut renderer = Renderer::for_simulation(&sim, wgpu::TextureFormat::Rgba8UnormSrgb)?;
    let view = View {
        camera: default_camera(&sim)?,
        size: [1280, 800],
        room: true,
        blade,
        preview: Vec::new(),
        springs: false,
        strain: false,
    };
    let out = std::path::PathBuf::from("cut-demo.png");
    renderer.render_image(&sim, &view)?.save_png(&out)?;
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

/// The JSON line of `run --json`, also the base of each `bench` line.
fn report(sim: &Simulation, steps: u64, seconds: f64, finite: bool) -> Result<serde_json::Value, Error> {
    let scene = sim.scene();
    let energy = sim.energy()?;
    let contacts = sim.contacts().unwrap_or_default();
    Ok(json!({
        "particles": sim.particle_count(),
        "springs": sim.spring_count(),
        "steps": steps,
        "dt": scene.sim.dt,
        "integrator": scene.sim.integrator.name(),
        "backend": engine_name(sim),
        "adapter": sim.adapter_info().map(|a| a.name.clone()),
        "seconds": seconds,
        "particle_steps_per_s": sim.particle_count() as f64 * steps as f64 / seconds,
        "centroid": sim.centroid()?.to_array(),
        "kinetic_energy": energy.kinetic,
        "elastic_energy": energy.elastic,
        "gravity_energy": energy.gravity,
        "finite": finite,
        "resting": sim.is_resting(),
        "max_speed": sim.velocities()?.iter().map(|v| v.length()).fold(0.0f32, f32::max),
        "contacts": contacts.pairs,
        "max_penetration": contacts.max_penetration,
    }))
}

fn run_scene(scene: &Scene, backend: Backend, steps: u64, json: bool) -> Result<ExitCode, Error> {
    let mut sim = Simulation::new(scene, backend)?;
    let start = Instant::now();
    let outcome = sim.step(steps);
    let seconds = start.elapsed().as_secs_f64();
    let diverged = match outcome {
        Ok(()) => None,
        Err(e @ Error::Diverged { .. }) => Some(e),
        Err(e) => return Err(e),
    };
    let energy = sim.energy()?;
    let centroid = sim.centroid()?;
    let finite = diverged.is_none() && centroid.is_finite() && energy.total().is_finite();
    let rate = sim.particle_count() as f64 * steps as f64 / seconds;
    if json {
        println!("{}", report(&sim, steps, seconds, finite)?);
    } else {
        let choice = sim.engine_choice();
        println!("scene      {} particles, {} springs", sim.particle_count(), sim.spring_count());
        println!("engine     {} ({})", engine_name(&sim), choice.reason);
        println!(
            "stepping   {steps} steps of {:e} s with {} ({:.3} s simulated)",
            sim.sim_params().dt,
            sim.sim_params().integrator,
            sim.time()
        );
        println!("speed      {seconds:.3} s wall, {:.2} M particle-steps/s", rate / 1e6);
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
    match diverged {
        Some(e) => {
            eprintln!("springcut: {e}");
            Ok(ExitCode::from(3))
        }
        None => Ok(ExitCode::SUCCESS),
    }
}

/// Time per blade step with and without culling, for the benchmark blade (see
/// `experiment::benchmark_blade`): after a first step into the body, the same position is cut
/// again and again (no links left to break there, so no relabelling), which times exactly the
/// link tests that culling saves; then one advancing step that breaks links and relabels.
fn bench_cut(scene: &Scene, backend: Backend, seconds: f64) -> Result<(), Error> {
    let mut sim = Simulation::new(scene, backend)?;
    sim.step(2)?;
    let mut blade = benchmark_blade(scene)?;
    sim.advance_blade(&mut blade, CutMode::Swept)?;
    sim.advance_blade(&mut blade, CutMode::Swept)?;
    let mut per_step = Vec::new();
    for culling in [true, false] {
        let mut n = 0u32;
        let mut report = None;
        let start = Instant::now();
        while start.elapsed().as_secs_f64() < seconds / 2.0 || n < 3 {
            report = Some(if culling {
                sim.cut(&blade, CutMode::Swept)?
            } else {
                sim.cut_brute_force(&blade, CutMode::Swept)?
            });
            n += 1;
        }
        let t = start.elapsed().as_secs_f64() / n as f64;
        per_step.push(t);
        let r = report.expect("at least one cut");
        let line = json!({
            "case": "cut",
            "particles": sim.particle_count(),
            "backend": engine_name(&sim),
            "adapter": sim.adapter_info().map(|a| a.name.clone()),
            "culling": culling,
            "seconds_per_blade_step": t,
            "particles_tested": r.particles_tested,
            "links_tested": r.links_tested,
            "repeats": n,
        });
        println!("{line}");
    }
    let start = Instant::now();
    let r = sim.advance_blade(&mut blade, CutMode::Swept)?;
    let line = json!({
        "case": "cut_advancing",
        "particles": sim.particle_count(),
        "backend": engine_name(&sim),
        "seconds_per_blade_step": start.elapsed().as_secs_f64(),
        "links_cut": r.links_cut,
        "pieces": r.pieces,
        "culling_speedup": per_step[1] / per_step[0],
    });
    println!("{line}");
    Ok(())
}

/// Time per pick: a ray from outside through the body's centroid (a hit), repeated.
fn bench_pick(scene: &Scene, backend: Backend, seconds: f64) -> Result<(), Error> {
    let mut sim = Simulation::new(scene, backend)?;
    sim.step(2)?;
    let c = sim.centroid()?;
    let ray = springcut::interaction::Ray::new(c + Vec3::new(5.0, 3.0, 4.0), -Vec3::new(5.0, 3.0, 4.0));
    let hit = sim.pick(&ray)?;
    let mut n = 0u32;
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < seconds || n < 3 {
        std::hint::black_box(sim.pick(&ray)?);
        n += 1;
    }
    let line = json!({
        "case": "pick",
        "particles": sim.particle_count(),
        "backend": engine_name(&sim),
        "adapter": sim.adapter_info().map(|a| a.name.clone()),
        "seconds_per_pick": start.elapsed().as_secs_f64() / n as f64,
        "hit": hit.map(|h| h.particle),
        "repeats": n,
    });
    println!("{line}");
    Ok(())
}

/// Bytes per second of a large host memory copy (read + write), best of five: the memory
/// roofline of the CPU engine, and of lavapipe, which runs on the same memory.
fn host_copy_bandwidth() -> f64 {
    let n = 64 << 20; // 256 MB of f32
    let src = vec![1.0f32; n];
    let mut dst = vec![0.0f32; n];
    let best = (0..5)
        .map(|_| {
            let t = Instant::now();
            dst.copy_from_slice(&src);
            std::hint::black_box(&mut dst);
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    2.0 * (n * 4) as f64 / best / 1e9
}

/// Seconds per step over about `seconds` of wall clock, in doubling batches.
fn time_steps(sim: &mut Simulation, seconds: f64) -> Result<f64, Error> {
    let mut batch = 1u64;
    let mut steps = 0u64;
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < seconds {
        let t = Instant::now();
        sim.step(batch)?;
        steps += batch;
        // (A resting scene's steps are free: the batch stops growing at a million.)
        if t.elapsed().as_secs_f64() < seconds / 10.0 && batch < 1 << 20 {
            batch *= 2;
        }
    }
    Ok(start.elapsed().as_secs_f64() / steps as f64)
}

/// Cost of a step once the scene has come to rest (everything asleep) against the same scene
/// falling: the `{"case": "resting", "ratio_to_active": …}` line.
fn bench_resting(scene: &Scene, backend: Backend, seconds: f64) -> Result<(), Error> {
    if scene.sim.sleep_speed <= 0.0 {
        println!("{}", json!({ "case": "resting", "skipped": "sleeping is off (sim.sleep_speed = 0)" }));
        return Ok(());
    }
    // Active: the same scene with sleeping off, so that no step of the measurement is free.
    let mut awake = scene.clone();
    awake.sim.sleep_speed = 0.0;
    let mut sim = Simulation::new(&awake, backend)?;
    sim.step(2)?;
    let active = time_steps(&mut sim, seconds)?;
    let mut sim = Simulation::new(scene, backend)?;
    let limit = 60.0; // simulated seconds
    let frame = scene.sim.substeps.max(1) as u64;
    while !sim.is_resting() && sim.time() < limit {
        sim.step(frame * 10)?;
    }
    if !sim.is_resting() {
        return Err(Error::InvalidField {
            field: "sim.sleep_speed".into(),
            message: format!("the scene did not come to rest within {limit} s; raise sleep_speed or damping"),
        });
    }
    let settled = sim.time();
    let resting = time_steps(&mut sim, seconds)?;
    let line = json!({
        "case": "resting",
        "backend": engine_name(&sim),
        "particles": sim.particle_count(),
        "asleep_after_s": settled,
        "active_s_per_step": active,
        "resting_s_per_step": resting,
        "ratio_to_active": resting / active,
    });
    println!("{line}");
    Ok(())
}

/// One JSON line per kernel: microseconds per dispatch and its share of a step.
fn bench_profile(scene: &Scene, backend: Backend) -> Result<(), Error> {
    // A moving scene, as `bench` measures it.
    let mut scene = scene.clone();
    scene.sim.sleep_speed = 0.0;
    // Short runs read slow (caches, clocks, thread pool): a trial sizes a ~2 s profile.
    let trial: f64 = Simulation::new(&scene, backend)?.profile(5)?.iter().map(|(_, t)| t).sum();
    let repeats = (2.0 / trial.max(1e-6)).clamp(10.0, 5000.0) as u32;
    let sim = Simulation::new(&scene, backend)?;
    let (engine, particles) = (sim.engine_choice().engine, sim.particle_count());
    let passes = sim.profile(repeats)?;
    let total: f64 = passes.iter().filter(|(name, _)| *name != "submit + wait").map(|(_, t)| t).sum();
    for (name, t) in passes {
        let line = serde_json::json!({
            "case": "profile",
            "backend": format!("{engine:?}").to_lowercase(),
            "particles": particles,
            "kernel": name,
            "us": t * 1e6,
            "share": t / total,
        });
        println!("{line}");
    }
    Ok(())
}

/// `bench` without and with particle contacts, then the ratio of their step times.
fn bench_contacts(scene: &Scene, backend: Backend, seconds: f64) -> Result<(), Error> {
    let off = bench(
        &Scene { collision: springcut::Collision { enabled: false, ..scene.collision }, ..scene.clone() },
        backend,
        seconds,
    )?;
    let on = bench(
        &Scene { collision: springcut::Collision { enabled: true, ..scene.collision }, ..scene.clone() },
        backend,
        seconds,
    )?;
    let interleaved = interleaved_ratio(scene, backend, seconds)?;
    println!(
        "{}",
        json!({ "case": "contacts", "backend": on.engine, "particles": on.particles,
                "integrator": scene.sim.integrator.to_string(), "ratio_to_without": on.step / off.step,
                "interleaved_ratio_to_without": interleaved, "contacts": on.contacts })
    );
    Ok(())
}

/// Step time with contacts over step time without: the median over rounds of the two
/// simulations stepped one after the other in equal batches from the same start, so that both
/// pass through the same motion and the machine's drift falls on both alike (the two runs above
/// each measure their own stretch of time and of motion).
fn interleaved_ratio(scene: &Scene, backend: Backend, seconds: f64) -> Result<f64, Error> {
    const ROUNDS: u32 = 21;
    let make = |enabled| -> Result<Simulation, Error> {
        let collision = springcut::Collision { enabled, ..scene.collision };
        let mut sim = Simulation::new(&bench_scene(&Scene { collision, ..scene.clone() }), backend)?;
        sim.step(2)?;
        Ok(sim)
    };
    let mut sims = [make(false)?, make(true)?];
    sims[0].step(1)?;
    let start = Instant::now();
    sims[1].step(1)?;
    let batch = (seconds / (2 * ROUNDS) as f64 / start.elapsed().as_secs_f64()).clamp(1.0, 1e5) as u64;
    let mut ratios: Vec<f64> = (0..ROUNDS)
        .map(|round| {
            let mut t = [0.0; 2];
            for k in [round as usize % 2, 1 - round as usize % 2] {
                let start = Instant::now();
                sims[k].step(batch)?;
                t[k] = start.elapsed().as_secs_f64();
            }
            Ok(t[1] / t[0])
        })
        .collect::<Result<_, Error>>()?;
    ratios.sort_by(f64::total_cmp);
    Ok(ratios[ratios.len() / 2])
}

/// What `bench` measured of one case.
struct Measured {
    engine: &'static str,
    particles: usize,
    /// Seconds per step.
    step: f64,
    contacts: u32,
}

/// The scene as `bench` runs it. The cost of a moving scene: a cube that came to rest and slept
/// would make steps free.
fn bench_scene(scene: &Scene) -> Scene {
    let mut scene = scene.clone();
    scene.sim.sleep_speed = 0.0;
    // A method the scene's dt is too long for gets a step from the physics (the cost of a
    // step barely depends on its length).
    let critical = springcut::Stability::of_scene(&scene, scene.sim.integrator).critical_dt;
    if scene.sim.dt >= critical {
        scene.sim.auto_accuracy = Some(springcut::SimParams::AUTO_ACCURACY);
    }
    scene
}

fn bench(scene: &Scene, backend: Backend, seconds: f64) -> Result<Measured, Error> {
    let scene = bench_scene(scene);
    let mut sim = Simulation::new(&scene, backend)?;
    sim.step(2)?; // warm-up: pipelines, caches, thread pool
    let before = sim.steps_taken();
    // Batches grow to about a tenth of the budget, so a batch's sync is a small cost.
    let per_step = time_steps(&mut sim, seconds)?;
    let steps = sim.steps_taken() - before;
    let mut line = report(&sim, steps, per_step * steps as f64, sim.centroid()?.is_finite())?;
    line["bytes_per_particle"] = sim.bytes_per_particle().into();
    let traffic = sim.traffic_per_particle_step();
    line["traffic_per_particle_step"] = traffic.into();
    line["bandwidth_gb_s"] = traffic.map(|t| t as f64 * sim.particle_count() as f64 / per_step / 1e9).into();
    line["collisions"] = scene.collision.enabled.into();
    let contacts = sim.contacts()?.pairs;
    line["contacts"] = contacts.into();
    println!("{line}");
    Ok(Measured { engine: engine_name(&sim), particles: sim.particle_count(), step: per_step, contacts })
}

#[cfg(feature = "study")]
fn study(
    scene_path: &std::path::Path,
    out: &std::path::Path,
    quick: bool,
    backends: &[BackendArg],
) -> Result<ExitCode, Error> {
    let scene = Scene::from_file(scene_path)?;
    let options = springcut::study::StudyOptions {
        backends: backends.iter().map(|&b| b.into()).collect(),
        quick,
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
    };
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
fn replot_study(out: &std::path::Path) -> Result<ExitCode, Error> {
    let study = springcut::study::Study::read(out)?;
    springcut::study::charts::write_all(&study, out)?;
    println!("redrew {}/{{pareto,stability}}.{{svg,png}} from study.json", out.display());
    Ok(ExitCode::SUCCESS)
}

#[cfg(not(feature = "study"))]
fn replot_study(_: &std::path::Path) -> Result<ExitCode, Error> {
    Err(Error::field("study", "this springcut was built without the `study` feature"))
}

#[cfg(not(feature = "study"))]
fn study(_: &std::path::Path, _: &std::path::Path, _: bool, _: &[BackendArg]) -> Result<ExitCode, Error> {
    Err(Error::field("study", "this springcut was built without the `study` feature"))
}
