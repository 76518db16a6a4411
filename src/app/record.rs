//! `springcut app --record FILE`: the app's input written as a script (see [`super::script`]) as
//! it happens, one line per event stamped with the frame it runs at and the simulation step it
//! came before. Each line is written to the file at once (no buffer of ours), so a crash keeps
//! everything up to the last event.
//!
//! What is recorded is every action `App::apply` takes, whatever made it: the mouse and the
//! keyboard, a replayed script and the panels; a refused one is not. The camera is written as a
//! `camera` line whenever it has moved (orbit, pan, zoom, F, a script's `camera`), before the
//! next line or at the start of the next frame, and the window's size as a `window` line when
//! it changes.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::App;
use super::actions::Action;
use springcut::Error;

/// The open recording.
pub(crate) struct Recorder {
    file: std::fs::File,
    path: PathBuf,
}

impl Recorder {
    /// Creates (or truncates) `path` and writes the header comment.
    pub(crate) fn create(path: &Path) -> Result<Self, Error> {
        let file = std::fs::File::create(path).map_err(|e| {
            Error::field(
                "--record",
                format!("cannot create `{}`: {e}; name a file in an existing, writable directory", path.display()),
            )
        })?;
        let mut recorder = Self { file, path: path.to_path_buf() };
        recorder.write_raw(
            "# springcut app recording: FRAME @STEP ACTION ARGS; replay with `springcut app --script FILE`\n",
        )?;
        Ok(recorder)
    }

    /// Writes one event.
    pub(crate) fn write(&mut self, frame: u64, step: u64, action: &Action) -> Result<(), Error> {
        self.write_raw(&format!("{frame} @{step} {action}\n"))
    }

    fn write_raw(&mut self, line: &str) -> Result<(), Error> {
        self.file.write_all(line.as_bytes()).map_err(|e| {
            Error::field("--record", format!("cannot write `{}`: {e}; the recording stops here", self.path.display()))
        })
    }
}

impl App {
    /// The step the simulation is at (what a recorded line is stamped with).
    pub(crate) fn step_stamp(&self) -> u64 {
        self.sim.as_ref().map_or(0, springcut::Simulation::steps_taken)
    }

    /// Writes `action`, which runs at the start of frame `self.frame`, into the recording, after
    /// the camera where it moved.
    pub(crate) fn record(&mut self, action: &Action) {
        if self.recorder.is_none() {
            return;
        }
        self.note_camera();
        self.write(action);
    }

    /// Records the camera where it changed since the last camera line.
    pub(crate) fn note_camera(&mut self) {
        if self.recorder.is_none() || self.recorded_camera == Some(self.camera) {
            return;
        }
        self.recorded_camera = Some(self.camera);
        let c = self.camera;
        self.write(&Action::Camera([c.target.x, c.target.y, c.target.z, c.yaw, c.pitch, c.distance]));
    }

    fn write(&mut self, action: &Action) {
        let (frame, step) = (self.frame, self.step_stamp());
        if let Some(Err(e)) = self.recorder.as_mut().map(|r| r.write(frame, step, action)) {
            self.ui.error = Some(e.with_causes());
            self.recorder = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::actions::{Key, Setting, Tool};
    use crate::app::{App, AppOptions};

    /// One path: the actions `apply` takes are the recording's lines, stamped with the frame they
    /// count for; a value the scene refuses changes nothing and is not recorded.
    #[test]
    fn the_recorder_writes_what_apply_takes_and_not_what_it_refuses() {
        let dir = std::env::temp_dir().join(format!("springcut-record-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("recording.txt");
        let scene = springcut::Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cut-demo.toml")).unwrap();
        let mut app = App::new(scene, AppOptions::default());
        app.recorder = Some(Recorder::create(&path).unwrap());
        app.recorded_camera = Some(app.camera);
        app.apply(Action::Key(Key::Space));
        app.apply(Action::Tool(Tool::Cut));
        app.apply(Action::Set(Setting::BladeStep, vec![0.45]));
        // cut-demo's block weighs its density × its volume: no mass per particle to set.
        app.apply(Action::Set(Setting::Mass, vec![2.0]));
        app.frame = 3;
        app.apply(Action::Key(Key::C));
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(lines, ["0 @0 key space", "0 @0 tool cut", "0 @0 set blade_step 0.45", "3 @0 key c"], "{text}");
        assert!(!app.ui.playing && app.ui.tool == Tool::Cut && app.ui.blade_step == 0.45 && app.ui.advance == 1);
        let error = app.ui.error.clone().unwrap_or_default();
        assert!(error.contains("set mass") && error.contains("density"), "{error}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
