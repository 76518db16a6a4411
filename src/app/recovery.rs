//! The recovery file: the app autosaves a snapshot to
//! `$XDG_STATE_HOME/springcut/recovery.snapshot` (else `~/.local/state/springcut/`) at an
//! interval and when it closes, and keeps a marker `running` beside it (with its process id)
//! while it runs. A marker left behind by a process that is gone means the last session ended
//! without closing — a crash — and the next start offers its autosaved state.

use std::path::{Path, PathBuf};

use crate::error::Error;
use crate::snapshot::Snapshot;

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
