//! The desktop app (feature `app`): a winit window sharing one wgpu device between the
//! simulation and the renderer, egui panels, camera controls and the tools (select, drag,
//! blade, cut). Everything it does to the simulation goes through the library's interaction
//! API, so the window adds no physics of its own.
//!
//! Commands as values: the mouse and the keys (`input.rs`), the panels (`panels.rs`) and a
//! replayed script (`script.rs`) all make [`Action`]s, and one `apply` (`actions/apply.rs`)
//! changes the state and hands each action it took to the recorder (`record.rs`). The rest by
//! job: the window and its GPU surface (`window.rs`), one frame's stepping and drawing
//! (`frame.rs`), what the app holds (`state.rs`), autosave and divergence recovery
//! (`recovery.rs`), the `--report` JSON (`report.rs`).

mod actions;
mod frame;
mod input;
mod panels;
mod record;
mod recovery;
mod report;
pub mod script;
mod state;
mod window;

use std::path::PathBuf;
use std::time::Instant;

use winit::event_loop::EventLoop;

pub use actions::{Action, ELASTIC_PARTS, Key, MAX_STEPS_PER_FRAME, Part, Rule, Setting, Spec, Tool};
use record::Recorder;
use script::Script;
use state::App;

use springcut::Error;
use springcut::Scene;

/// How to run the app.
#[derive(Debug, Clone, Default)]
pub struct AppOptions {
    /// Scene file.
    pub scene: PathBuf,
    /// Quit after this many frames (window tests).
    pub frames: Option<u64>,
    /// Save the last frame here.
    pub screenshot: Option<PathBuf>,
    /// Scripted input.
    pub script: Option<Script>,
    /// Replaces the body by an N×N×N cube (as `springcut run --size`).
    pub size: Option<u32>,
    /// Write what the run ended with here (JSON: frames, time, selection, centroid at start and end, blade, every error shown, camera, a hash of the state), for window tests.
    pub report: Option<PathBuf>,
    /// Record the input (mouse, keys, panels, camera, window size) here as a script stamped with
    /// simulation steps; `script` replays it.
    pub record: Option<PathBuf>,
}

/// Opens the window and runs until it is closed (or the scripted frames are done). Fails with
/// [`Error::NoDisplay`] where no display is available.
pub fn run(options: AppOptions) -> Result<(), Error> {
    let event_loop = EventLoop::new().map_err(|e| Error::no_display("opening the event loop", e))?;
    let mut scene = Scene::from_file(&options.scene)?;
    if let Some(n) = options.size {
        scene = scene.with_cube_of(n)?;
    }
    let recorder = options.record.as_deref().map(Recorder::create).transpose()?;
    let mut app = App::new(scene, options);
    app.recorder = recorder;
    let start = Instant::now();
    event_loop.run_app(&mut app).map_err(|e| Error::no_display("running the event loop", e))?;
    app.close();
    if let (Some(path), Some(report)) = (&app.options.report, app.report()) {
        std::fs::write(path, report.to_string())
            .map_err(|source| Error::io(springcut::IoOperation::WriteReport, path, source))?;
    }
    if let Some(sim) = &app.sim {
        let seconds = start.elapsed().as_secs_f64();
        crate::stdout::write(format_args!(
            "{} frames in {seconds:.2} s ({:.1} FPS incl. start-up; last {:.1} FPS), {} particles, {:.3} s simulated\n",
            app.frame,
            app.frame as f64 / seconds,
            app.ui.stats.fps,
            sim.particle_count(),
            sim.time()
        ));
    }
    match app.failure.take() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    /// Defect 13: the UI's text came from a system font (DejaVu) and showed as boxes on a
    /// machine without one. egui's own fonts are compiled in (`default_fonts`), and no source
    /// file looks for a font on the system any more.
    #[test]
    fn the_ui_text_needs_no_system_font() {
        let fonts = egui::FontDefinitions::default();
        for name in ["Ubuntu-Light", "Hack"] {
            assert!(fonts.font_data.contains_key(name), "egui's {name} is not compiled in");
        }
        let first = |family| fonts.families.get(&family).and_then(|f| f.first()).cloned();
        assert_eq!(first(egui::FontFamily::Proportional).as_deref(), Some("Ubuntu-Light"));
        assert_eq!(first(egui::FontFamily::Monospace).as_deref(), Some("Hack"));
        let mut dirs = vec![std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/src"))];
        while let Some(dir) = dirs.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    dirs.push(path);
                } else if path.extension().is_some_and(|e| e == "rs") {
                    let text = std::fs::read_to_string(&path).unwrap();
                    // Split so that this file does not name them itself.
                    for system in [["/usr/share/", "fonts"], ["Library/", "Fonts"], ["Windows", "\\Fonts"]] {
                        let system = system.concat();
                        assert!(!text.contains(&system), "{} looks for system fonts ({system})", path.display());
                    }
                }
            }
        }
    }
}
