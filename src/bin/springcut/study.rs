//! `study`: the integrator, stability, cut and elasticity sweeps with their charts, or the
//! charts redrawn from an earlier study's results.

use std::path::PathBuf;
#[cfg(feature = "study")]
use std::process::ExitCode;

#[cfg(feature = "study")]
use springcut::{Error, IoOperation, Scene};
#[cfg(feature = "study")]
use springcut_cli::study::Sweep;

use crate::args::names;
use springcut::Backend;

#[derive(clap::Args)]
pub(crate) struct StudyArgs {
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
    #[arg(long, value_delimiter = ',', default_value = "cpu", value_parser = names::<Backend>())]
    backends: Vec<Backend>,
    /// Redraws the charts from OUT/study.json instead of measuring.
    #[arg(long)]
    replot: bool,
    /// Runs only these sweeps (comma-separated); without `accuracy`, the other sweeps of an
    /// earlier OUT/study.json are kept.
    #[cfg(feature = "study")]
    #[arg(long, value_delimiter = ',', value_parser = names::<Sweep>())]
    sweep: Vec<Sweep>,
}

/// `study`: the sweeps asked for (all by default) and a line per finding, or `--replot`.
#[cfg(feature = "study")]
pub(crate) fn study(args: StudyArgs) -> Result<ExitCode, Error> {
    let out = args.out.as_path();
    IoOperation::WriteStudy.check_directory(out)?;
    if args.replot {
        return replot(out);
    }
    let scene = Scene::from_file(&args.scene)?;
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let options = springcut_cli::study::StudyOptions { backends: args.backends.clone(), quick: args.quick, progress };
    let sweeps = if args.sweep.is_empty() { Sweep::ALL.to_vec() } else { args.sweep.clone() };
    let study = springcut_cli::study::run_sweeps(&scene, &args.scene.display().to_string(), &options, &sweeps, out)?;
    for p in springcut_cli::study::charts::pareto_front(&study.points) {
        springcut_cli::outln!(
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
        springcut_cli::outln!(
            "stability: {} k = {:.0} N/m, c = {}: measured {:.3e} s, predicted {:.3e} s",
            s.integrator,
            s.stiffness,
            s.damping,
            s.measured_dt,
            s.predicted_dt
        );
    }
    for why in &study.skipped {
        springcut_cli::outln!("skipped: {why}");
    }
    for c in &study.cut_resolution {
        springcut_cli::outln!(
            "cut: p = {} m ({} particles): {} pieces, mass error {:.2e}, centroid error {:.2e} m, surface volume error \
             {:.2e}, {:.3} s",
            c.spacing,
            c.particles,
            c.pieces,
            c.mass_error,
            c.centroid_error,
            c.surface_volume_error,
            c.seconds
        );
    }
    for e in &study.elasticity {
        springcut_cli::outln!(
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
    for (case, quantity, nu, backend, order) in springcut_cli::study::elasticity::orders(&study.elasticity) {
        if let Some(order) = order {
            springcut_cli::outln!("elasticity: {case} {quantity} ν = {nu}: observed order {order:.2} ({backend})");
        }
    }
    let charts = if study.elasticity.is_empty() { "{pareto,stability}" } else { "{pareto,stability,elasticity}" };
    springcut_cli::outln!("wrote {}/{charts}.{{svg,png}}, study.json, study.csv", out.display());
    Ok(ExitCode::SUCCESS)
}

/// `--replot`: the charts of an earlier `study --out` redrawn from its study.json.
#[cfg(feature = "study")]
fn replot(out: &std::path::Path) -> Result<ExitCode, Error> {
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
    let study = springcut_cli::study::Study::read(out)?;
    springcut_cli::study::charts::write_all(&study, out)?;
    springcut_cli::outln!("redrew {}/{{pareto,stability}}.{{svg,png}} from study.json", out.display());
    Ok(ExitCode::SUCCESS)
}
