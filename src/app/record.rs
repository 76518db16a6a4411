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
use crate::error::Error;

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
        self.sim.as_ref().map_or(0, crate::simulation::Simulation::steps_taken)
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
