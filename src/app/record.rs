//! `springcut app --record FILE`: the app's input written as a script (see [`super::script`]) as
//! it happens, one line per event stamped with the frame it runs at and the simulation step it
//! came before. Each line is written to the file at once (no buffer of ours), so a crash keeps
//! everything up to the last event.
//!
//! What is recorded is what the app's handlers received, whatever sent it: the mouse and the
//! keyboard, a replayed script, and the panels (compared before and after each frame's panel
//! pass and written as `set`, `tool`, `engine`, `integrator`, `mode` and `key` lines).

use std::io::Write;
use std::path::{Path, PathBuf};

use super::script::Action;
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
