//! Arguments shared between commands (the app's, a scene's, the outputs of `run` and `cut`),
//! and the value parsers of the library's names.

use std::path::{Path, PathBuf};

use clap::ValueEnum;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use springcut::{Backend, Error, Integrator, IoOperation, Material, Scene};

use crate::invalid;

/// A library enum (`springcut`'s `cli` feature derives [`ValueEnum`]) as a flag's value: `--help`
/// lists its names alone, `[possible values: …]`, not the variants' doc comments.
pub(crate) fn names<T: ValueEnum + Clone + Send + Sync + 'static>() -> impl TypedValueParser<Value = T> {
    let values = T::value_variants().iter().filter_map(ValueEnum::to_possible_value).map(|v| v.help(None::<&str>));
    PossibleValuesParser::new(values).try_map(|name| T::from_str(&name, false))
}

/// A material preset by its scene-file name (any of [`Material::PRESETS`]).
pub(crate) fn preset() -> impl TypedValueParser<Value = Material> {
    PossibleValuesParser::new(Material::PRESETS).try_map(|name| name.parse::<Material>())
}

/// What `app` is asked for; the headless demo honours all of it but the script.
#[derive(clap::Parser)]
pub(crate) struct AppArgs {
    /// Scene file.
    #[arg(long, default_value = "scenes/cut-demo.toml")]
    pub(crate) scene: PathBuf,
    /// Quit after this many frames (at least 1). Headless: simulate what that many frames
    /// would (each the scene's substeps) instead of 2 s.
    #[arg(long)]
    pub(crate) frames: Option<u64>,
    /// Save the last frame as a PNG (with --frames). Headless: the only picture written.
    #[arg(long)]
    pub(crate) screenshot: Option<PathBuf>,
    /// Scripted input (see `springcut_cli::app::script`).
    #[arg(long)]
    pub(crate) script: Option<PathBuf>,
    /// Replaces the body by an N×N×N-particle cube.
    #[arg(long)]
    pub(crate) size: Option<u32>,
    /// Writes the state the run ended in (JSON: selection, centroid, blade, errors, camera).
    #[arg(long)]
    pub(crate) report: Option<PathBuf>,
    /// Records the input as a script stamped with simulation steps (replay it with --script).
    #[arg(long)]
    pub(crate) record: Option<PathBuf>,
}

impl AppArgs {
    /// Checks every flag and output path before a window opens or a step runs; the scene, with
    /// `--size` applied.
    pub(crate) fn check(&self) -> Result<Scene, Error> {
        if self.frames == Some(0) {
            return Err(invalid(
                "--frames",
                "must be at least 1: the app quits after that many frames; leave it out to run until the window \
                 is closed",
            ));
        }
        if let Some(path) = &self.screenshot {
            IoOperation::WriteImage.check_destination(path)?;
        }
        if let Some(path) = &self.report {
            IoOperation::WriteReport.check_destination(path)?;
        }
        let scene = Scene::from_file(&self.scene)?;
        match self.size {
            Some(n) => one_body(scene, &self.scene)?.with_cube_of(n),
            None => Ok(scene),
        }
    }
}

/// A scene from a file, changed by flags (`run`).
#[derive(clap::Args)]
pub(crate) struct SceneArgs {
    /// Scene file (TOML).
    #[arg(long, required_unless_present = "resume")]
    pub(crate) scene: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) engine: EngineArg,
    /// Integrator (default: the scene's).
    #[arg(long, value_parser = names::<Integrator>())]
    pub(crate) integrator: Option<Integrator>,
    /// Time step in seconds (default: the scene's).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) dt: Option<f64>,
    /// Replaces the body by an N×N×N-particle cube of the same spacing and material (a scene
    /// of one body only).
    #[arg(long)]
    pub(crate) size: Option<u32>,
}

impl SceneArgs {
    /// The scene with the flags applied, and the engine to run it on.
    pub(crate) fn load(&self) -> Result<(Scene, Backend), Error> {
        let path = self.scene.as_ref().ok_or_else(no_scene)?;
        let mut scene = Scene::from_file(path)?;
        if let Some(i) = self.integrator {
            // The flag's integrator, not one `integrator = "auto"` would choose again.
            (scene.sim.integrator, scene.sim.auto_integrator) = (i, false);
        }
        if let Some(dt) = self.dt {
            // Read as f64 and checked: an f32 parse turned 1e-50 into 0 ("got 0").
            scene.sim.dt = springcut::SimParams::dt_from_seconds("--dt", dt)?;
            // A dt by hand ends `dt = "auto"`, and `integrator = "auto"` with it (it chooses
            // dt), which keeps the integrator it chose.
            (scene.sim.auto_accuracy, scene.sim.auto_integrator) = (None, false);
            // The scene's check words a bad value; it came from the flag, not the file.
            scene.validate().map_err(|e| match e {
                Error::InvalidField { field, message } if field == "sim.dt" => invalid("--dt", message),
                e => e,
            })?;
        }
        if let Some(n) = self.size {
            scene = one_body(scene, path)?.with_cube_of(n)?;
        }
        scene.validate()?;
        let backend = self.engine.backend.unwrap_or(scene.backend);
        Ok((scene, backend))
    }
}

/// The engine of `run` and `cut`.
#[derive(clap::Args)]
pub(crate) struct EngineArg {
    /// Engine (default: the scene's `[sim] backend`).
    #[arg(long, value_parser = names::<Backend>())]
    pub(crate) backend: Option<Backend>,
}

/// What `run` and `cut` write besides their summary.
#[derive(clap::Args)]
pub(crate) struct Outputs {
    /// Prints one JSON line instead of the human summary.
    #[arg(long)]
    pub(crate) json: bool,
    /// Writes a snapshot of the end state (with the blade where a cut left it) to this file
    /// (checked before the work starts).
    #[arg(long)]
    pub(crate) save: Option<PathBuf>,
    /// Writes each piece's surface at the end as DIR/piece-<n>.obj and DIR/piece-<n>.glb.
    #[arg(long, value_name = "DIR")]
    pub(crate) export: Option<PathBuf>,
}

impl Outputs {
    /// Refuses, before any work, a snapshot file or an export directory that cannot be written.
    pub(crate) fn check(&self) -> Result<(), Error> {
        if let Some(path) = &self.save {
            springcut::Snapshot::check_destination(path)?;
        }
        if let Some(dir) = &self.export {
            IoOperation::WriteExport.check_directory(dir)?;
        }
        Ok(())
    }
}

/// `--scene` missing (clap already refuses that unless `--resume` is given).
pub(crate) fn no_scene() -> Error {
    invalid("--scene", "is required unless --resume is given")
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
