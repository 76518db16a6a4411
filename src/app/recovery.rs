//! The recovery file: the app autosaves a snapshot to
//! `$XDG_STATE_HOME/springcut/recovery.snapshot` (else `~/.local/state/springcut/`) at an
//! interval and when it closes, and keeps a marker `running` beside it (with its process id)
//! while it runs. A marker left behind by a process that is gone means the last session ended
//! without closing — a crash — and the next start offers its autosaved state.
//!
//! Divergence recovery lives here too: the app keeps the last state that stepped without
//! diverging in memory and goes back to it, with the settings it ran with, when a step diverges.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::App;
use springcut::Error;
use springcut::Snapshot;

/// Frames between the in-memory snapshots a divergence goes back to.
pub(crate) const LAST_GOOD_EVERY: u64 = 30;

/// Seconds between autosaves (`SPRINGCUT_AUTOSAVE_SECONDS` overrides; tests set a small one).
pub(crate) fn autosave_interval() -> Duration {
    let seconds = std::env::var("SPRINGCUT_AUTOSAVE_SECONDS")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v >= 0.0)
        .unwrap_or(30.0);
    Duration::from_secs_f64(seconds)
}

/// Where the recovery file and the marker live.
pub(crate) struct Recovery {
    dir: PathBuf,
}

impl Recovery {
    /// The state directory, or `None` where neither `XDG_STATE_HOME` nor `HOME` is set.
    pub(crate) fn locate() -> Option<Self> {
        let base = match std::env::var_os("XDG_STATE_HOME").filter(|v| !v.is_empty()) {
            Some(dir) => PathBuf::from(dir),
            None => PathBuf::from(std::env::var_os("HOME").filter(|v| !v.is_empty())?).join(".local/state"),
        };
        Some(Self { dir: base.join("springcut") })
    }

    /// The autosaved snapshot.
    pub(crate) fn file(&self) -> PathBuf {
        self.dir.join("recovery.snapshot")
    }

    fn marker(&self) -> PathBuf {
        self.dir.join("running")
    }

    /// The recovery file when the last session did not close cleanly: its marker is still
    /// there and the process it names is not running (on Linux, where that can be checked;
    /// elsewhere a marker left behind counts as a crash).
    pub(crate) fn after_crash(&self) -> Option<PathBuf> {
        let pid = std::fs::read_to_string(self.marker()).ok()?;
        let pid = pid.trim();
        let alive = cfg!(target_os = "linux") && !pid.is_empty() && Path::new("/proc").join(pid).exists();
        let file = self.file();
        (!alive && pid != std::process::id().to_string() && file.exists()).then_some(file)
    }

    /// Writes the marker: this session runs.
    pub(crate) fn start(&self) -> Result<(), Error> {
        std::fs::create_dir_all(&self.dir)
            .and_then(|()| std::fs::write(self.marker(), std::process::id().to_string()))
            .map_err(|e| {
                Error::field(
                    "recovery",
                    format!(
                        "cannot write the session marker in `{}`: {e}; set XDG_STATE_HOME to a writable directory",
                        self.dir.display()
                    ),
                )
            })
    }

    /// Autosaves `snapshot` (atomically: a crash while saving keeps the previous one).
    pub(crate) fn save(&self, snapshot: &Snapshot) -> Result<(), Error> {
        snapshot.write_to(self.file())
    }

    /// A clean exit: the marker goes, the recovery file stays (the state the session closed with).
    pub(crate) fn finish(&self) {
        let _ = std::fs::remove_file(self.marker());
    }
}

impl App {
    /// At start: offers the crashed session's autosave (the prompt) and marks this session as
    /// running. Without a state directory there is no autosave.
    pub(crate) fn start_recovery(&mut self) {
        if let Some(recovery) = Recovery::locate() {
            if let Some(file) = recovery.after_crash() {
                self.ui.recovery_prompt = Some(format!(
                    "The last session ended without closing (a crash?). Recover the state it autosaved \
                     to {}?",
                    file.display()
                ));
                self.recovery_offer = Some(file);
            }
            match recovery.start() {
                Ok(()) => self.recovery = Some(recovery),
                Err(e) => self.ui.error = Some(e.with_causes()),
            }
        }
        self.last_autosave = Instant::now();
    }

    /// Answers the recovery prompt: `true` continues from the autosaved state.
    pub(crate) fn answer_recovery(&mut self, recover: bool) {
        self.ui.recovery_prompt = None;
        let Some(file) = self.recovery_offer.take() else { return };
        if recover {
            // Reading refuses a non-finite state; a diverged one would only stop again.
            let read = Snapshot::read_from(&file).and_then(|s| {
                if s.diverged() {
                    return Err(Error::snapshot(
                        file.display().to_string(),
                        springcut::SnapshotFault::Inconsistent,
                        "holds a diverged state, nothing to continue from; start again from the scene",
                    ));
                }
                Ok(s)
            });
            match read.and_then(|s| self.continue_from(&s).map(|()| s)) {
                Ok(s) => {
                    self.ui.notice = Some(format!(
                        "recovered step {} (t = {:.3} s) from {}",
                        s.steps_taken(),
                        s.time(),
                        file.display()
                    ))
                }
                Err(e) => self.ui.error = Some(e.with_causes()),
            }
        }
        self.last_autosave = Instant::now();
    }

    /// Autosaves to the recovery file (not while the recovery prompt waits for its answer).
    pub(crate) fn autosave(&mut self) {
        if self.recovery_offer.is_some() {
            return;
        }
        let Some(recovery) = &self.recovery else { return };
        // A diverged or non-finite state is nothing to recover: the file keeps the last good one.
        let saved =
            self.snapshot().and_then(|s| if s.diverged() || !s.is_finite() { Ok(()) } else { recovery.save(&s) });
        if let Err(e) = saved {
            self.ui.error = Some(format!("autosave: {}", e.with_causes()));
        }
        self.last_autosave = Instant::now();
    }

    /// A clean exit: the last autosave, and the marker goes. With the recovery prompt still
    /// unanswered neither happens, so the next start offers the crashed session's state again.
    pub(crate) fn close(&mut self) {
        if self.recovery_offer.is_some() {
            return;
        }
        self.autosave();
        if let Some(recovery) = &self.recovery {
            recovery.finish();
        }
    }

    /// Keeps the current state as the one a divergence goes back to.
    pub(crate) fn keep_last_good(&mut self) {
        let Some(scene) = self.running_scene.clone() else { return };
        if let Ok(snapshot) = self.snapshot()
            && !snapshot.diverged()
            && snapshot.is_finite()
        {
            self.last_good = Some((snapshot, scene));
        }
    }

    /// The step diverged (`error`): back to the last good state with the settings it ran with,
    /// still playing, the error shown. A second divergence from the same state pauses.
    pub(crate) fn recover_from_divergence(&mut self, error: Error) {
        let Some((snapshot, scene)) = self.last_good.clone() else {
            self.ui.error = Some(error.with_causes());
            self.ui.playing = false;
            return;
        };
        let again = self.restored_at == Some(snapshot.steps_taken());
        match self.continue_from(&snapshot) {
            Ok(()) => {
                self.ui.scene = scene.clone();
                self.running_scene = Some(scene.clone());
                self.last_good = Some((snapshot.clone(), scene));
                self.restored_at = Some(snapshot.steps_taken());
                let what = format!(
                    "{}; went back to the last good state (step {}, t = {:.3} s) with the settings it ran with",
                    error.with_causes(),
                    snapshot.steps_taken(),
                    snapshot.time()
                );
                self.ui.error = Some(if again {
                    self.ui.playing = false;
                    format!("{what}, and paused: it diverged again from there (lower dt or the drag strength)")
                } else {
                    what
                });
            }
            Err(e) => {
                self.ui.error = Some(format!(
                    "{}; going back to the last good state failed: {}",
                    error.with_causes(),
                    e.with_causes()
                ));
                self.ui.playing = false;
            }
        }
    }
}
