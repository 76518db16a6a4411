//! `bench` and `soak`: the measurements of `springcut_cli::bench`, one JSON line each.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Arg, ArgAction, ArgMatches};
use springcut::{Backend, Error, Integrator, Scene};
use springcut_cli::bench::{BenchLine, BenchOptions, Collisions, Measure};

use crate::args::names;
use crate::headless::{Out, print_meshes};

#[derive(clap::Args)]
pub(crate) struct BenchArgs {
    /// The scene to scale (default: scenes/cube-drop.toml).
    #[arg(long, default_value = "scenes/cube-drop.toml")]
    scene: PathBuf,
    /// Particles per side of each cube.
    #[arg(long, value_delimiter = ',', default_values_t = BenchOptions::default().sizes)]
    sizes: Vec<u32>,
    /// Engines to measure.
    #[arg(long, value_delimiter = ',', default_values = ["cpu", "gpu"], value_parser = names::<Backend>())]
    backends: Vec<Backend>,
    /// Integrators to measure (default: the scene's).
    #[arg(long, alias = "integrator", value_delimiter = ',', value_parser = names::<Integrator>())]
    integrators: Vec<Integrator>,
    /// Measures every integrator.
    #[arg(long)]
    all_integrators: bool,
    /// Wall-clock seconds to measure each case for (0.001 to 3600).
    #[arg(long, allow_negative_numbers = true, default_value_t = BenchOptions::default().seconds)]
    seconds: f64,
    /// Only the JSON lines (and warnings): the mesh bodies' report, written to stderr
    /// otherwise, is left out. Every measurement is a JSON line on stdout either way.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    measure: MeasureArg,
    /// Particle contacts: as the scene says (default), on, off, or both (each case twice,
    /// then a `{"case": "contacts", "ratio_to_without": ...}` line).
    #[arg(long, value_parser = names::<Collisions>())]
    collisions: Option<Collisions>,
}

/// What `bench` measures: `--measure M`, or one of the flags that each name a measure
/// ([`MEASURE_FLAGS`], `--cut` for `--measure cut`); `--measure` with one of them is a clap
/// conflict, two of them the error that names them.
pub(crate) struct MeasureArg(Result<Measure, Vec<String>>);

/// The flags that each select a [`Measure`], with their help.
const MEASURE_FLAGS: [(&str, Measure, &str); 5] = [
    (
        "cut",
        Measure::Cut,
        "Measures one blade step instead (culled and brute force) on each size and engine (`--measure cut`). \
         `--cut`, `--pick`, `--profile`, `--shapes` and `--frame` exclude each other",
    ),
    ("pick", Measure::Pick, "Measures one pick (a ray through the body's centre) instead (`--measure pick`)"),
    (
        "profile",
        Measure::Profile,
        "Times each kernel (GPU) or pass (CPU) of a step on its own instead: where a step's time goes \
         (`--measure profile`)",
    ),
    (
        "shapes",
        Measure::Shapes,
        "Measures mesh bodies instead: a sphere and a torus of each size's spacings across against cubes of as \
         many particles (time per particle-step, bytes per particle; `--measure shapes`)",
    ),
    (
        "frame",
        Measure::Frame,
        "Measures the app's frame instead (its substeps, then the picture, 1280×800, GPU engine): with a mesh \
         sphere of each size's spacings across drawn as a surface of 100 k triangles, with no body drawn, and \
         with particles as spheres (`--measure frame`)",
    ),
];

impl clap::Args for MeasureArg {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        let flags =
            MEASURE_FLAGS.map(|(flag, _, help)| Arg::new(flag).long(flag).action(ArgAction::SetTrue).help(help));
        cmd.arg(
            Arg::new("measure")
                .long("measure")
                .value_name("MEASURE")
                .value_parser(names::<Measure>())
                .conflicts_with_all(MEASURE_FLAGS.map(|(flag, ..)| flag))
                .help("What each case measures (default: whole steps)"),
        )
        .args(flags)
    }

    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

impl clap::FromArgMatches for MeasureArg {
    fn from_arg_matches(matches: &ArgMatches) -> Result<Self, clap::Error> {
        let given: Vec<_> = MEASURE_FLAGS.iter().filter(|(flag, ..)| matches.get_flag(flag)).collect();
        Ok(Self(match given[..] {
            [] => Ok(matches.get_one::<Measure>("measure").copied().unwrap_or_default()),
            [&(_, measure, _)] => Ok(measure),
            _ => Err(given.iter().map(|(flag, ..)| format!("--{flag}")).collect()),
        }))
    }

    fn update_from_arg_matches(&mut self, matches: &ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(matches)?;
        Ok(())
    }
}

impl MeasureArg {
    /// The measure, or where several flags named one each, the error that lists them.
    fn measure(&self) -> Result<Measure, Error> {
        self.0.clone().map_err(|flags| {
            crate::invalid(flags.join(" "), "each measure one thing instead of whole steps; give one of them per run")
        })
    }
}

/// `bench`: every option checked, then each line as it is measured.
pub(crate) fn bench(args: BenchArgs) -> Result<ExitCode, Error> {
    let measure = args.measure.measure()?;
    let base = Scene::from_file(&args.scene)?;
    // stdout carries the measurements.
    print_meshes(&base, if args.json { Out::Quiet } else { Out::Stderr })?;
    let integrators = if args.all_integrators { Integrator::ALL.to_vec() } else { args.integrators };
    let mut backends = args.backends;
    if springcut_cli::cluster::world().is_some() && backends.contains(&Backend::Gpu) {
        backends.retain(|&b| b != Backend::Gpu);
        if springcut_cli::cluster::is_root() {
            eprintln!(
                "springcut: bench under mpirun measures the CPU engine: the GPU engine does not run distributed yet"
            );
        }
        if backends.is_empty() {
            return Err(crate::invalid("--backends", "under mpirun only `cpu` runs distributed; pass --backends cpu"));
        }
    }
    let options = BenchOptions {
        sizes: args.sizes,
        backends,
        integrators,
        seconds: args.seconds,
        measure,
        collisions: args.collisions,
    };
    // Every option is checked before the first measurement (`bench::run` does it too).
    options.validate(&base)?;
    springcut_cli::bench::run(&base, &options, &mut |line| {
        springcut_cli::outln!("{}", serde_json::to_string(&line).expect("a bench line serialises"));
    })?;
    Ok(ExitCode::SUCCESS)
}

#[derive(clap::Args)]
pub(crate) struct SoakArgs {
    /// Folder holding cube-drop.toml, two-bodies.toml and cut-demo.toml.
    #[arg(long, default_value = "scenes")]
    scenes: PathBuf,
    /// Engines to soak.
    #[arg(long, value_delimiter = ',', default_values = ["cpu", "gpu"], value_parser = names::<Backend>())]
    backends: Vec<Backend>,
    /// Multiplies every soak's steps (1: the full soak).
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Steps between two checks.
    #[arg(long, default_value_t = 100)]
    sample_every: u64,
}

/// `soak`: each soak's JSON line as it ends, then the table; exit status 1 where one failed.
pub(crate) fn soak(args: SoakArgs) -> Result<ExitCode, Error> {
    use springcut_cli::bench::{soak_case, soak_table, standard_runs};
    let runs = standard_runs(args.scale, |file| Scene::from_file(args.scenes.join(file)))?;
    let mut cases = Vec::new();
    for run in &runs {
        for &backend in &args.backends {
            let case = soak_case(run, backend, args.sample_every)?;
            springcut_cli::outln!(
                "{}",
                serde_json::to_string(&BenchLine::Soak(case.clone())).expect("a soak line serialises")
            );
            cases.push(case);
        }
    }
    springcut_cli::stdout::write(format_args!("{}", soak_table(&cases)));
    Ok(if cases.iter().all(|c| c.passed) { ExitCode::SUCCESS } else { ExitCode::from(1) })
}
