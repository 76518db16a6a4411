//! `render` and `app`: a picture of a scene, and the desktop app (its demo run headless where
//! no window opens).

use std::path::PathBuf;
use std::process::ExitCode;

use springcut::{Backend, Error, Scene};
use springcut_cli::demo::HeadlessDemo;

use crate::args::{AppArgs, names};

#[derive(clap::Args)]
pub(crate) struct RenderArgs {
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
    #[arg(long, default_value = "gpu", value_parser = names::<Backend>())]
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
}

/// `render`: the scene simulated (and cut) as asked, drawn to `--out`.
#[cfg(feature = "gpu")]
pub(crate) fn render(args: RenderArgs) -> Result<ExitCode, Error> {
    use springcut::{CutMode, IoOperation, Simulation};
    use springcut_cli::demo::{Picture, explode_pieces};
    if !(args.explode.is_finite() && args.explode >= 0.0) {
        return Err(crate::invalid("--explode", format!("must be a distance ≥ 0 in metres, got {}", args.explode)));
    }
    IoOperation::WriteImage.check_destination(&args.out)?;
    let scene = Scene::from_file(&args.scene)?;
    let mut sim = Simulation::new(&scene, args.backend)?;
    let mut blade = None;
    if args.cut {
        let first = scene.blades.first().copied();
        let mut b = first.ok_or_else(|| crate::invalid("blade", "--cut needs a [[blade]] in the scene"))?;
        let (report, _) = springcut::experiment::sweep_blade(&mut sim, &mut b, CutMode::Swept, None)?;
        springcut_cli::outln!("cut {} links: {} pieces", report.links_cut, report.pieces);
        blade = Some(b);
    }
    sim.step(args.steps)?;
    if args.explode > 0.0 {
        explode_pieces(&mut sim, args.explode)?;
    }
    let size = [args.width, args.height];
    let renderer = Picture { size, blade, particles: args.particles, smooth: args.smooth }.save(&sim, &args.out)?;
    let engine = match sim.gpu_context() {
        Some(ctx) => format!("the GPU engine on {}", ctx.info.name),
        None => "the CPU engine".to_string(),
    };
    springcut_cli::outln!(
        "wrote {} ({}×{}): {} particles, {} pieces, {:.3} s simulated on {engine}, drawn on {}",
        args.out.display(),
        size[0],
        size[1],
        sim.particle_count(),
        sim.pieces()?.len(),
        sim.time(),
        renderer.context().info.name
    );
    Ok(ExitCode::SUCCESS)
}

/// `app`: the window, or where none opens (or this build has no app) the demo headless.
pub(crate) fn app(args: AppArgs) -> Result<ExitCode, Error> {
    let scene = args.check()?;
    #[cfg(feature = "app")]
    {
        let script = match &args.script {
            Some(path) => Some(springcut_cli::app::script::Script::parse(
                &std::fs::read_to_string(path)
                    .map_err(|source| Error::io(springcut::IoOperation::ReadScript, path, source))?,
            )?),
            None => None,
        };
        let options = springcut_cli::app::AppOptions {
            scene: args.scene.clone(),
            frames: args.frames,
            screenshot: args.screenshot.clone(),
            script,
            size: args.size,
            report: args.report.clone(),
            record: args.record.clone(),
        };
        match springcut_cli::app::run(options) {
            Ok(()) => return Ok(ExitCode::SUCCESS),
            Err(Error::NoDisplay { reason, source }) if args.script.is_some() || args.record.is_some() => {
                let flag = if args.script.is_some() { "--script drives" } else { "--record records" };
                let reason = format!("{reason}; {flag} the window and cannot run headless");
                return Err(Error::NoDisplay { reason, source });
            }
            Err(e @ Error::NoDisplay { .. }) => {
                let why = crate::without_source_locations(&e.with_causes());
                springcut_cli::outln!("{why}: running the demo headless instead");
            }
            Err(e) => return Err(e),
        }
    }
    #[cfg(not(feature = "app"))]
    {
        for (given, flag) in [(args.script.is_some(), "--script"), (args.record.is_some(), "--record")] {
            if given {
                return Err(crate::invalid(
                    flag,
                    "needs the app's window, and this springcut was built without the `app` feature",
                ));
            }
        }
        springcut_cli::outln!("built without the `app` feature: running the demo headless");
    }
    headless_demo(&args, &scene)
}

/// The demo without a window ([`HeadlessDemo`]) on `scene` (`--size` applied), and what it did.
fn headless_demo(args: &AppArgs, scene: &Scene) -> Result<ExitCode, Error> {
    let demo = HeadlessDemo { frames: args.frames, screenshot: args.screenshot.clone(), report: args.report.clone() };
    let run = demo.run(scene)?;
    if let (Some(cut), Some(steps)) = (&run.cut, run.report.blade_steps) {
        springcut_cli::outln!("cut: {steps} blade steps broke {} links into {} pieces", cut.links_cut, cut.pieces);
    }
    match &args.screenshot {
        Some(out) => springcut_cli::outln!("wrote {}", out.display()),
        None => springcut_cli::outln!("no picture written (--screenshot FILE saves one)"),
    }
    if let Some(path) = &args.report {
        springcut_cli::outln!("wrote {}", path.display());
    }
    for (n, p) in run.pieces.iter().enumerate() {
        let c = p.centroid;
        springcut_cli::outln!(
            "piece {n}: {} particles, centroid [{:.3}, {:.3}, {:.3}]",
            p.particles.len(),
            c.x,
            c.y,
            c.z
        );
    }
    Ok(ExitCode::SUCCESS)
}
