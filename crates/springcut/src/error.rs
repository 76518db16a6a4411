//! Errors are values: every way a scene, a parameter or the device can be wrong has a variant
//! whose message names the field and the fix.

/// Everything that can go wrong when building or stepping a simulation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written: which file, what was being done with it, what the
    /// operating system said and what to do about it.
    #[error("cannot {operation} `{path}`: {source}; {fix}")]
    Io {
        /// What was being done: reading a scene, writing an image, ...
        operation: IoOperation,
        /// The path that was asked for.
        path: String,
        /// How to get past it (e.g. create the missing directory first).
        fix: String,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The TOML did not parse, or a field is unknown or has the wrong type. The message carries
    /// the line, column and field from the parser.
    #[error("scene file is not valid: {0}")]
    Toml(#[from] toml::de::Error),
    /// A value is outside what it may be; `field` is its path in the scene, e.g. `body[0].spacing`.
    #[error("`{field}` {message}")]
    InvalidField {
        /// Dotted path of the offending field.
        field: String,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// The lattice does not fit the engine or the device.
    #[error("lattice of {} particles is too large: {message}", particle_count_text(*.particles))]
    TooLarge {
        /// Particles the scene asked for.
        particles: u64,
        /// Which limit it hits and how to get under it.
        message: String,
    },
    /// The state became non-finite or exploded; the time step is too large for the stiffness.
    #[error("simulation diverged at step {step} (dt = {dt:e} s): {reason}{}", retry_advice(*.suggested_dt))]
    Diverged {
        /// The step (counted from the start of the simulation, 1-based) that first went wrong.
        step: u64,
        /// The time step in use.
        dt: f32,
        /// A time step that the stability estimate says is safe; 0 when none an f32 holds is.
        suggested_dt: f32,
        /// What was seen: non-finite value or a speed above the limit.
        reason: String,
    },
    /// A triangle mesh (a file or one given in code) cannot become a body: `mesh` names it.
    #[error("mesh `{mesh}` {message}")]
    Mesh {
        /// The file, or what the caller called it.
        mesh: String,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// `Backend::Gpu` was asked for but no adapter could be opened.
    #[error("no GPU adapter: {reason}")]
    NoAdapter {
        /// What was tried and what to do.
        reason: String,
        /// What wgpu said, where it said something.
        #[source]
        source: Option<Source>,
    },
    /// No window can be opened (no display, or the windowing system refused).
    #[error("no display: {reason}")]
    NoDisplay {
        /// What was tried.
        reason: String,
        /// What the windowing system said.
        #[source]
        source: Option<Source>,
    },
    /// The GPU device reported an error (out of memory, lost device, validation).
    #[error("GPU error: {during}")]
    Gpu {
        /// What the device was doing.
        during: String,
        /// What wgpu said, where it said something.
        #[source]
        source: Option<Source>,
    },
    /// A name that is not one of the accepted ones (backend, integrator, cut mode, face, preset).
    #[error(transparent)]
    UnknownName(#[from] ParseNameError),
    /// A particle index outside the lattice was passed to an API call.
    #[error("particle {index} does not exist (the simulation has {count} particles)")]
    NoSuchParticle {
        /// The index passed.
        index: u32,
        /// How many particles exist.
        count: u32,
    },
    /// A snapshot file could not be written, or what was read is not a snapshot this build
    /// can continue from (missing, empty, foreign, truncated, corrupted, another format
    /// version, inconsistent).
    #[error("snapshot `{path}`: {message}")]
    Snapshot {
        /// The file (or `<bytes>` for [`crate::Snapshot::from_bytes`]).
        path: String,
        /// Which way it is wrong.
        fault: SnapshotFault,
        /// What is wrong and how to fix it.
        message: String,
        /// What the operating system said, where it said something.
        #[source]
        source: Option<Source>,
    },

    /// One body across processes (`crate::distributed`) cannot go on: a rank failed, left, or
    /// disagrees with the others, or the scene cannot be split as asked.
    #[error("distributed run, rank {rank}: {message}")]
    Distributed {
        /// The rank the failure is about (the reporting rank where no other is to blame).
        rank: usize,
        /// What went wrong and what to do about it.
        message: String,
    },
}

/// Which way a snapshot file is wrong ([`Error::Snapshot`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SnapshotFault {
    /// The file could not be opened or read.
    Unreadable,
    /// The file (or its temporary sibling) could not be written or renamed into place.
    Unwritable,
    /// The file holds no bytes.
    Empty,
    /// The file does not start with the snapshot magic bytes: another kind of file.
    Foreign,
    /// The file ends before its header or body does.
    Truncated,
    /// The body's checksum does not match: the bytes changed after writing.
    Corrupted,
    /// A format version this build does not read.
    Version,
    /// The body decodes but does not describe a simulation (lengths, indices, scene).
    Inconsistent,
}

/// A name (of an engine, integrator, cut mode, face or material preset) that is not one of the
/// accepted ones; what [`std::str::FromStr`] gives for the crate's named enums.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind} `{got}`; expected one of: {}", .expected.join(", "))]
pub struct ParseNameError {
    /// What was being named, e.g. `integrator`.
    pub kind: &'static str,
    /// The name given.
    pub got: String,
    /// The accepted names.
    pub expected: &'static [&'static str],
}

/// The end of [`Error::Diverged`]'s message: the step to try, or none where no step is stable
/// (the reason then says what to change instead).
fn retry_advice(suggested_dt: f32) -> String {
    if suggested_dt > 0.0 { format!("; try dt <= {suggested_dt:e} s") } else { String::new() }
}

/// A particle count for a message: the number, or where it does not fit in 64 bits, the
/// bound it is over (never a saturated 18446744073709551615).
fn particle_count_text(particles: u64) -> String {
    if particles == u64::MAX { "more than 1.8e19".to_string() } else { particles.to_string() }
}

impl ParseNameError {
    /// `got` is not one of the `expected` names of a `kind` (an integrator, a backend, ...).
    pub fn new(kind: &'static str, got: &str, expected: &'static [&'static str]) -> Self {
        Self { kind, got: got.to_string(), expected }
    }
}

/// What was being done with a file when an [`Error::Io`] happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum IoOperation {
    /// Reading a scene file (TOML).
    ReadScene,
    /// Reading a mesh file (OBJ, STL, PLY, glTF).
    ReadMesh,
    /// Reading an app script.
    ReadScript,
    /// Reading a study's `study.json`.
    ReadStudy,
    /// Writing a PNG image (render, screenshot).
    WriteImage,
    /// Writing a JSON report.
    WriteReport,
    /// Writing the study's outputs (JSON, CSV, charts) or creating their directory.
    WriteStudy,
    /// Writing exported pieces (OBJ, GLB) or creating their directory.
    WriteExport,
}

impl IoOperation {
    /// Whether the operation writes (so a missing directory is the file's parent, not the file).
    pub fn writes(self) -> bool {
        matches!(
            self,
            IoOperation::WriteImage | IoOperation::WriteReport | IoOperation::WriteStudy | IoOperation::WriteExport
        )
    }
}

impl std::fmt::Display for IoOperation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            IoOperation::ReadScene => "read scene file",
            IoOperation::ReadMesh => "read mesh file",
            IoOperation::ReadScript => "read script",
            IoOperation::ReadStudy => "read study results",
            IoOperation::WriteImage => "write image",
            IoOperation::WriteReport => "write report",
            IoOperation::WriteStudy => "write study output",
            IoOperation::WriteExport => "write exported pieces",
        })
    }
}

impl IoOperation {
    /// Refuses, before any work, a file this operation could not write at `path`: its directory
    /// must exist and be writable, `path` must not be a directory, and an existing file there
    /// must be writable. Nothing is left behind (the directory is tried with a file made and
    /// removed at once: permission bits alone do not say, under root or a read-only mount).
    pub fn check_destination(self, path: &std::path::Path) -> Result<(), Error> {
        match unwritable(path, false) {
            Some(source) => Err(Error::io(self, path, source)),
            None => Ok(()),
        }
    }

    /// Refuses, before any work, a directory to write into where a file is in the way, or
    /// that cannot be written (a missing directory is made when the files are written: the
    /// nearest existing one above it must then be writable).
    pub fn check_directory(self, dir: &std::path::Path) -> Result<(), Error> {
        let existing = dir.ancestors().find(|a| a.as_os_str().is_empty() || std::fs::metadata(a).is_ok());
        let existing = match existing {
            Some(a) if a.as_os_str().is_empty() => std::path::Path::new("."),
            Some(a) => a,
            None => return Ok(()),
        };
        if !existing.is_dir() {
            return Err(Error::io(self, dir, std::io::ErrorKind::NotADirectory.into()));
        }
        match try_creating_in(existing) {
            Some(source) => Err(Error::io(self, dir, source)),
            None => Ok(()),
        }
    }
}

/// Why a file could not be written at `path` (it is a directory, its directory is missing, is
/// a file or may not be written, or the file exists and may not be written), or `None` where
/// it could: the check behind [`IoOperation::check_destination`] and
/// [`crate::Snapshot::check_destination`]. `renamed`: the file is written beside and renamed
/// into place (a snapshot), so only its directory must be writable.
pub(crate) fn unwritable(path: &std::path::Path, renamed: bool) -> Option<std::io::Error> {
    use std::io::ErrorKind;
    if path.is_dir() {
        return Some(ErrorKind::IsADirectory.into());
    }
    let dir = directory_of(path);
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Some(ErrorKind::NotADirectory.into()),
        Err(source) => return Some(source),
    }
    if !renamed && path.is_file() {
        // Opened for writing without truncating: the file keeps what it holds.
        return std::fs::OpenOptions::new().write(true).open(path).err();
    }
    try_creating_in(dir)
}

/// The directory a file at `path` is written into (`.` for a bare name).
pub(crate) fn directory_of(path: &std::path::Path) -> &std::path::Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => std::path::Path::new("."),
    }
}

/// Whether a file can be made in the existing directory `dir`: one is made and removed at once.
fn try_creating_in(dir: &std::path::Path) -> Option<std::io::Error> {
    let probe = dir.join(format!(".springcut-write-check-{}", std::process::id()));
    match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            None
        }
        // Left by an earlier check of this process id: the directory took a file then.
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => None,
        Err(e) => Some(e),
    }
}

/// The first of `path` and the directories above it that is a file (not a directory): what
/// stands in the way of a path meant to go through it.
pub(crate) fn file_in_the_way(path: &std::path::Path) -> Option<&std::path::Path> {
    path.ancestors().find(|a| std::fs::metadata(a).is_ok_and(|m| !m.is_dir()))
}

/// An argument of a library function (not a scene field) that an [`Error::InvalidField`] can
/// name: typed, so that a caller with its own names for them (the command line's flags) maps
/// them with a `match` ([`Error::argument`]). [`Argument::field`] is the `field` the error holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Argument {
    /// [`crate::Scene::with_cube_of`]'s particles per side.
    CubeSize,
    /// The cut experiment's seconds before the cut.
    ExperimentSettle,
    /// The cut experiment's seconds after the cut.
    ExperimentAfter,
    /// The cut experiment's sweep distance.
    ExperimentSweep,
    /// A picture's size in pixels.
    ViewSize,
    /// The bench's cube sizes.
    BenchSizes,
    /// The bench's seconds per case.
    BenchSeconds,
    /// The bench's engines.
    BenchBackends,
    /// The bench's particle contacts.
    BenchCollisions,
    /// What the bench measures.
    BenchMeasure,
    /// The headless demo's picture.
    DemoScreenshot,
}

impl Argument {
    /// Every argument.
    pub const ALL: [Argument; 11] = [
        Argument::CubeSize,
        Argument::ExperimentSettle,
        Argument::ExperimentAfter,
        Argument::ExperimentSweep,
        Argument::ViewSize,
        Argument::BenchSizes,
        Argument::BenchSeconds,
        Argument::BenchBackends,
        Argument::BenchCollisions,
        Argument::BenchMeasure,
        Argument::DemoScreenshot,
    ];

    /// The `field` of the [`Error::InvalidField`] that names it.
    pub fn field(self) -> &'static str {
        match self {
            Argument::CubeSize => "size",
            Argument::ExperimentSettle => "experiment.settle",
            Argument::ExperimentAfter => "experiment.after",
            Argument::ExperimentSweep => "experiment.sweep",
            Argument::ViewSize => "view.size",
            Argument::BenchSizes => "bench.sizes",
            Argument::BenchSeconds => "bench.seconds",
            Argument::BenchBackends => "bench.backends",
            Argument::BenchCollisions => "bench.collisions",
            Argument::BenchMeasure => "bench.measure",
            Argument::DemoScreenshot => "demo.screenshot",
        }
    }
}

/// The error of a dependency (wgpu, winit) that an [`Error`] wraps.
pub type Source = Box<dyn std::error::Error + Send + Sync + 'static>;

impl Error {
    /// The message followed by its causes, `: `-separated (what the command line and the app
    /// show); a cause whose words the message already holds (a scene file's I/O or TOML error)
    /// is not repeated.
    pub fn with_causes(&self) -> String {
        let mut text = self.to_string();
        let mut cause = std::error::Error::source(self);
        while let Some(c) = cause {
            let words = c.to_string();
            if !text.contains(&words) {
                text.push_str(": ");
                text.push_str(&words);
            }
            cause = c.source();
        }
        text
    }

    /// [`Error::Io`] for `operation` on `path`, with the fix that the operating system's answer
    /// calls for (a missing directory, a directory where a file was meant, no permission).
    pub fn io(operation: IoOperation, path: &std::path::Path, source: std::io::Error) -> Self {
        use std::io::ErrorKind;
        let shown = path.display();
        let parent = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.display().to_string(),
            _ => ".".to_string(),
        };
        let fix = match (source.kind(), operation.writes()) {
            (ErrorKind::NotFound, true) => {
                format!("create the directory `{parent}` first, or name a file in a directory that exists")
            }
            (ErrorKind::NotFound, false) => {
                "check the path (a relative path starts at the current directory)".to_string()
            }
            (ErrorKind::IsADirectory, true) => "name a file inside it".into(),
            (ErrorKind::IsADirectory, false) => "name the file itself".into(),
            (ErrorKind::NotADirectory | ErrorKind::AlreadyExists, _) => match file_in_the_way(path) {
                Some(file) => format!(
                    "`{}` is a file, not a directory: name a directory (or a path through directories), or move the file",
                    file.display()
                ),
                None => "a file is in the way: name a directory, or move the file".into(),
            },
            (ErrorKind::PermissionDenied | ErrorKind::ReadOnlyFilesystem, true) => {
                "it may not be written there (read-only); name a path you may write to, or change its permissions"
                    .into()
            }
            (ErrorKind::PermissionDenied, false) => "change the file's permissions".into(),
            _ => "check the path".into(),
        };
        Error::Io { operation, path: shown.to_string(), fix, source }
    }

    /// The argument an [`Error::InvalidField`] names, where it names one ([`Argument`]) rather
    /// than a field of a scene.
    pub fn argument(&self) -> Option<Argument> {
        match self {
            Error::InvalidField { field, .. } => Argument::ALL.into_iter().find(|a| a.field() == field),
            _ => None,
        }
    }

    /// [`Error::InvalidField`] on `argument`.
    pub fn on(argument: Argument, message: impl Into<String>) -> Self {
        Error::field(argument.field(), message)
    }

    /// [`Error::Gpu`] with nothing underneath.
    #[cfg(feature = "gpu")]
    pub fn gpu(during: impl Into<String>) -> Self {
        Error::Gpu { during: during.into(), source: None }
    }

    /// [`Error::Gpu`] caused by `source`.
    #[cfg(feature = "gpu")]
    pub fn gpu_because(during: impl Into<String>, source: impl Into<Source>) -> Self {
        Error::Gpu { during: during.into(), source: Some(source.into()) }
    }

    /// [`Error::NoAdapter`] with nothing underneath.
    pub fn no_adapter(reason: impl Into<String>) -> Self {
        Error::NoAdapter { reason: reason.into(), source: None }
    }

    /// [`Error::NoDisplay`] caused by `source`.
    pub fn no_display(reason: impl Into<String>, source: impl Into<Source>) -> Self {
        Error::NoDisplay { reason: reason.into(), source: Some(source.into()) }
    }

    /// [`Error::Snapshot`] without an underlying cause.
    pub fn snapshot(path: impl Into<String>, fault: SnapshotFault, message: impl Into<String>) -> Self {
        Error::Snapshot { path: path.into(), fault, message: message.into(), source: None }
    }

    /// Shorthand for [`Error::InvalidField`].
    pub fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidField { field: field.into(), message: message.into() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn causes_follow_the_message_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = Error::io(IoOperation::ReadScene, std::path::Path::new("a.toml"), io);
        assert_eq!(
            e.with_causes(),
            "cannot read scene file `a.toml`: no such file; check the path (a relative path starts at the \
             current directory)"
        );
        let wrapped =
            Error::NoAdapter { reason: "llvmpipe refused a device".into(), source: Some("out of memory".into()) };
        assert_eq!(wrapped.with_causes(), "no GPU adapter: llvmpipe refused a device: out of memory");
    }
}

#[cfg(test)]
mod io_tests {
    use super::*;
    use std::io::ErrorKind;
    use std::path::Path;

    /// Every output error used to say "cannot read scene file": the operation and the fix now
    /// follow what was done and what the system said.
    #[test]
    fn io_errors_name_the_operation_and_the_fix() {
        let e = Error::io(IoOperation::WriteImage, Path::new("no/dir/x.png"), ErrorKind::NotFound.into());
        let text = e.to_string();
        assert!(text.starts_with("cannot write image `no/dir/x.png`"), "{text}");
        assert!(text.contains("create the directory `no/dir` first"), "{text}");
        let e = Error::io(IoOperation::WriteReport, Path::new("out"), ErrorKind::IsADirectory.into());
        assert!(e.to_string().contains("write report `out`") && e.to_string().contains("is a directory"), "{e}");
        let e = Error::io(IoOperation::ReadScript, Path::new("s.txt"), ErrorKind::NotFound.into());
        assert!(e.to_string().starts_with("cannot read script `s.txt`") && e.to_string().contains("check the path"));
    }
}
