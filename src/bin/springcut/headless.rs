//! `run` and `cut`: a scene (or a snapshot) simulated headless, its summary, snapshot and
//! export; and the mesh bodies' report that every command prints.

use std::path::PathBuf;
use std::process::ExitCode;

use glam::Vec3;
use springcut::experiment::{CutExperiment, ExperimentLine, ExperimentReport, run_cut_experiment_on};
use springcut::{Blade, CutMode, Error, Material, Scene, Simulation, Snapshot};
use springcut_cli::bench::{HeadlessRun, engine_name};

use crate::args::{EngineArg, Outputs, SceneArgs, names, no_scene, preset};
use crate::{exit_status, invalid};

#[derive(clap::Args)]
pub(crate) struct RunArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Integration steps to run.
    #[arg(long, default_value_t = 2000)]
    steps: u64,
    /// Continues from a snapshot file instead of a scene (the snapshot holds its scene, so
    /// --scene, --integrator, --dt and --size cannot be given with it).
    #[arg(long, conflicts_with_all = ["scene", "integrator", "dt", "size"])]
    resume: Option<PathBuf>,
    #[command(flatten)]
    outputs: Outputs,
}

#[derive(clap::Args)]
pub(crate) struct CutArgs {
    /// Scene file with a `[[blade]]` (unless `--blade` is given).
    #[arg(long, required_unless_present = "resume")]
    scene: Option<PathBuf>,
    /// Continues from a snapshot file instead of a scene, with the snapshot's blade unless
    /// --blade is given (--scene and --material cannot be given with it).
    #[arg(long, conflicts_with_all = ["scene", "material"])]
    resume: Option<PathBuf>,
    /// Replaces every body's material by a preset (any of `Material::PRESETS`), its mass with it.
    #[arg(long, value_parser = preset())]
    material: Option<Material>,
    #[command(flatten)]
    engine: EngineArg,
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
    #[arg(long, default_value = "swept", value_parser = names::<CutMode>())]
    mode: CutMode,
    /// Seconds simulated before the cut.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    settle: f64,
    /// Seconds simulated after the cut.
    #[arg(long, allow_negative_numbers = true, default_value_t = 2.0)]
    after: f64,
    #[command(flatten)]
    outputs: Outputs,
}

/// `run`: the summary (or JSON line), then the snapshot and the export; the exit status of a
/// divergence where the run diverged.
pub(crate) fn run(args: RunArgs) -> Result<ExitCode, Error> {
    let RunArgs { scene, steps, resume, outputs } = args;
    outputs.check()?;
    let meshes = if outputs.json { Out::Quiet } else { Out::Stdout };
    let run = match &resume {
        Some(path) => {
            let snapshot = Snapshot::read_from(path)?;
            let backend = scene.engine.backend.unwrap_or(snapshot.scene().backend);
            // What was read and made, before the run (which may take long).
            print_meshes(snapshot.scene(), meshes)?;
            HeadlessRun::of(springcut_cli::cluster::builder().backend(backend).resume(&snapshot)?, steps)?
        }
        None => {
            let (scene, backend) = scene.load()?;
            print_meshes(&scene, meshes)?;
            HeadlessRun::new(&scene, backend, steps)?
        }
    };
    print_run(run.sim.scene(), &run, outputs.json)?;
    let diverged = run.diverged.is_some();
    write_outputs(&run.sim, Vec::new(), &outputs, diverged)?;
    match &run.diverged {
        Some(e) => {
            eprintln!("springcut: {}", e.with_causes());
            Ok(ExitCode::from(exit_status(e)))
        }
        None => Ok(ExitCode::SUCCESS),
    }
}

/// `cut`: the experiment on a scene's simulation or the one a snapshot continues.
pub(crate) fn cut(args: CutArgs) -> Result<ExitCode, Error> {
    args.outputs.check()?;
    let (mut scene, snapshot) = match (&args.resume, &args.scene) {
        (Some(path), _) => {
            let snapshot = Snapshot::read_from(path)?;
            (snapshot.scene().clone(), Some(snapshot))
        }
        (None, Some(path)) => (Scene::from_file(path)?, None),
        (None, None) => return Err(no_scene()),
    };
    if let Some(material) = args.material {
        // With its mass: a physical preset weighs its density, whatever mass the scene gave.
        scene.bodies.iter_mut().for_each(|b| *b = b.clone().with_material(material));
    }
    let saved_blade = snapshot.as_ref().and_then(|s| s.blades.first().copied());
    let mut blade = match &args.blade {
        Some(v) => blade_of(v)?,
        None => match saved_blade.or_else(|| scene.blades.first().copied()) {
            Some(b) => b,
            None if snapshot.is_some() => {
                return Err(invalid("blade", "neither the snapshot nor its scene has a blade; pass --blade"));
            }
            None => return Err(invalid("blade", "the scene has no [[blade]]; add one or pass --blade")),
        },
    };
    if let Some(ds) = args.step {
        blade.set_step(ds)?;
    }
    print_meshes(&scene, if args.outputs.json { Out::Quiet } else { Out::Stdout })?;
    let experiment =
        CutExperiment { blade, mode: args.mode, sweep: args.sweep, settle: args.settle, after: args.after };
    let backend = args.engine.backend.unwrap_or(scene.backend);
    let mut sim = match &snapshot {
        Some(snapshot) => springcut_cli::cluster::builder().backend(backend).resume(snapshot)?,
        None => springcut_cli::cluster::builder().backend(backend).build(&scene)?,
    };
    let (report, blade) = run_cut_experiment_on(&mut sim, &experiment)?;
    print_cut(&report, sim.scene(), args.outputs.json)?;
    write_outputs(&sim, vec![blade], &args.outputs, false)?;
    Ok(ExitCode::SUCCESS)
}

/// `--blade ax,ay,az,bx,by,bz,dx,dy,dz,width`.
fn blade_of(v: &[f32]) -> Result<Blade, Error> {
    match *v {
        [ax, ay, az, bx, by, bz, dx, dy, dz, width] => {
            Blade::new(Vec3::new(ax, ay, az), Vec3::new(bx, by, bz), Vec3::new(dx, dy, dz), width)
        }
        _ => Err(invalid("--blade", format!("takes 10 numbers ax,ay,az,bx,by,bz,dx,dy,dz,width; got {}", v.len()))),
    }
}

/// `--save` (with `blades`) and `--export`, unless the run diverged: its state is then nothing
/// to continue from or to look at, and what an earlier run wrote there is kept.
fn write_outputs(sim: &Simulation, blades: Vec<Blade>, outputs: &Outputs, diverged: bool) -> Result<(), Error> {
    if let Some(path) = &outputs.save {
        if diverged {
            eprintln!(
                "springcut: --save {} not written: the run diverged, so its state is not one to continue",
                path.display()
            );
        } else {
            let mut snapshot = sim.snapshot()?;
            snapshot.blades = blades;
            // Distributed, every rank gathered the state above; rank 0 writes it.
            if !springcut_cli::cluster::is_root() {
                return Ok(());
            }
            snapshot.write_to(path)?;
            if !outputs.json {
                springcut_cli::outln!(
                    "snapshot   {} ({} steps, {:.3} s simulated)",
                    path.display(),
                    sim.steps_taken(),
                    sim.time()
                );
            }
        }
    }
    if let Some(dir) = &outputs.export {
        if diverged {
            eprintln!("springcut: --export {} not written: the run diverged", dir.display());
            return Ok(());
        }
        if !springcut_cli::cluster::is_root() {
            sim.piece_meshes()?; // the gathers of rank 0's export (its meshes, then the files)
            return Ok(());
        }
        let files = sim.export_pieces(dir)?;
        let line = format!("export     {} pieces to {} (OBJ and GLB)", files.len() / 2, dir.display());
        if outputs.json { eprintln!("{line}") } else { springcut_cli::outln!("{line}") }
    }
    Ok(())
}

/// Where [`print_meshes`] writes: stdout with the rest of a human summary, stderr beside
/// machine-read output, or only the warnings.
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Out {
    Stdout,
    Stderr,
    Quiet,
}

/// Per mesh body, what was read and made ([`springcut::MeshReport::lines`]); an open mesh is a
/// warning on stderr whatever `out` is.
pub(crate) fn print_meshes(scene: &Scene, out: Out) -> Result<(), Error> {
    for (n, body) in scene.bodies.iter().enumerate() {
        let Some(m) = body.mesh_report()? else { continue };
        for line in m.lines(n) {
            match out {
                Out::Stdout => springcut_cli::outln!("{line}"),
                Out::Stderr => eprintln!("{line}"),
                Out::Quiet => {}
            }
        }
        if let Some(warning) = m.repeated_warning() {
            eprintln!("springcut: warning: {warning}");
        }
        if let Some(warning) = m.open_warning() {
            eprintln!("springcut: warning: {warning}");
        }
    }
    Ok(())
}

/// `report` as one JSON line with `meshes` added: per mesh body what [`print_meshes`] prints,
/// empty for cuboids.
fn with_meshes(report: &impl serde::Serialize, scene: &Scene) -> Result<String, Error> {
    let mut line = serde_json::to_value(report).expect("a report serialises");
    let mut meshes = Vec::new();
    for body in &scene.bodies {
        meshes.extend(body.mesh_report()?);
    }
    line["meshes"] = serde_json::to_value(meshes).expect("a mesh report serialises");
    Ok(line.to_string())
}

/// `run`'s JSON line or human summary.
fn print_run(scene: &Scene, run: &HeadlessRun, json: bool) -> Result<(), Error> {
    let (sim, centroid, energy) = (&run.sim, run.centroid, run.energy);
    if json {
        springcut_cli::outln!("{}", with_meshes(&run.report()?, scene)?);
        return Ok(());
    }
    springcut_cli::outln!("scene      {} particles, {} springs", sim.particle_count(), sim.spring_count());
    springcut_cli::outln!("engine     {} ({})", engine_name(sim), sim.engine_choice().reason);
    let params = sim.sim_params();
    // This run's steps; a resumed simulation's earlier ones show only in where it ended (t).
    let simulated = run.steps as f64 * params.dt as f64;
    let ended = if sim.steps_taken() > run.steps { format!(", to t = {:.3} s", sim.time()) } else { String::new() };
    springcut_cli::outln!(
        "stepping   {} steps of {:e} s with {} ({simulated:.3} s simulated{ended})",
        run.steps,
        params.dt,
        params.integrator
    );
    if let (true, Some(accuracy)) = (params.auto_integrator, params.auto_accuracy) {
        springcut_cli::outln!("integrator auto: {}", scene.choose_integrator(accuracy)?.reason);
    }
    match run.particle_steps_per_s() {
        Some(rate) if run.computed < run.steps => springcut_cli::outln!(
            "speed      {:.3} s wall, {:.2} M particle-steps/s ({} steps computed, the other {} asleep)",
            run.seconds,
            rate / 1e6,
            run.computed,
            run.steps - run.computed
        ),
        Some(rate) => {
            springcut_cli::outln!("speed      {:.3} s wall, {:.2} M particle-steps/s", run.seconds, rate / 1e6)
        }
        None if run.diverged.is_some() => springcut_cli::outln!(
            "speed      {:.3} s wall (no throughput: diverged after {} of {} steps)",
            run.seconds,
            run.steps,
            run.requested
        ),
        None => springcut_cli::outln!(
            "speed      {:.3} s wall (no throughput: every piece asleep, no step computed)",
            run.seconds
        ),
    }
    springcut_cli::outln!("centroid   [{:.4}, {:.4}, {:.4}] m", centroid.x, centroid.y, centroid.z);
    if scene.collision.enabled {
        let c = sim.contacts()?;
        springcut_cli::outln!(
            "contacts   {} pairs in the last step, deepest overlap {:.2e} m",
            c.pairs,
            c.max_penetration
        );
    }
    springcut_cli::outln!(
        "energy     kinetic {:.4} J, elastic {:.4} J, gravity {:.4} J, total {:.4} J",
        energy.kinetic,
        energy.elastic,
        energy.gravity,
        energy.total()
    );
    Ok(())
}

/// `cut`'s JSON line or table.
fn print_cut(r: &ExperimentReport, scene: &Scene, json: bool) -> Result<(), Error> {
    if json {
        springcut_cli::outln!("{}", with_meshes(&ExperimentLine::from(r), scene)?);
        return Ok(());
    }
    springcut_cli::outln!(
        "{} blade steps ({:.4} m) cut {} links ({} link tests on {} particles): {} pieces",
        r.blade_steps,
        r.blade_travel,
        r.cut.links_cut,
        r.cut.links_tested,
        r.cut.particles_tested,
        r.cut.pieces
    );
    springcut_cli::outln!("{:>6} {:>10} {:>16} {:>16}", "piece", "particles", "displacement m", "shape error m");
    for (n, p) in r.pieces.iter().enumerate() {
        springcut_cli::outln!("{n:>6} {:>10} {:>16.5} {:>16.5}", p.particles, p.displacement, p.shape_error);
    }
    Ok(())
}
