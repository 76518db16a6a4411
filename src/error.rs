//! Errors are values: every way a scene, a parameter or the device can be wrong has a variant
//! whose message names the field and the fix.

/// Everything that can go wrong when building or stepping a simulation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scene file could not be read from disk.
    #[error("cannot read scene file `{path}`: {source}")]
    Io {
        /// The path that was asked for.
        path: String,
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
    pub(crate) fn new(kind: &'static str, got: &str, expected: &'static [&'static str]) -> Self {
        Self { kind, got: got.to_string(), expected }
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

    /// [`Error::Gpu`] with nothing underneath.
    #[cfg(feature = "gpu")]
    pub(crate) fn gpu(during: impl Into<String>) -> Self {
        Error::Gpu { during: during.into(), source: None }
    }

    /// [`Error::Gpu`] caused by `source`.
    #[cfg(feature = "gpu")]
    pub(crate) fn gpu_because(during: impl Into<String>, source: impl Into<Source>) -> Self {
        Error::Gpu { during: during.into(), source: Some(source.into()) }
    }

    /// [`Error::NoAdapter`] with nothing underneath.
    pub(crate) fn no_adapter(reason: impl Into<String>) -> Self {
        Error::NoAdapter { reason: reason.into(), source: None }
    }

    /// [`Error::NoDisplay`] caused by `source`.
    #[cfg(feature = "app")]
    pub(crate) fn no_display(reason: impl Into<String>, source: impl Into<Source>) -> Self {
        Error::NoDisplay { reason: reason.into(), source: Some(source.into()) }
    }

    /// Shorthand for [`Error::InvalidField`].
    pub(crate) fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidField { field: field.into(), message: message.into() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn causes_follow_the_message_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = Error::Io { path: "a.toml".into(), source: io };
        assert_eq!(e.with_causes(), "cannot read scene file `a.toml`: no such file");
        let wrapped =
            Error::NoAdapter { reason: "llvmpipe refused a device".into(), source: Some("out of memory".into()) };
        assert_eq!(wrapped.with_causes(), "no GPU adapter: llvmpipe refused a device: out of memory");
    }
}
