//! [`Backend`]: which engine a caller asks for. A preference only; the choice and its reason
//! are made when a simulation is built (`src/simulation/builder.rs`).

use serde::Deserialize;

use crate::error::ParseNameError;

/// Which engine to run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Backend {
    /// The wgpu engine on any adapter, software ones included.
    Gpu,
    /// The CPU engine (rayon).
    Cpu,
    /// A hardware GPU when there is one, otherwise the CPU engine (which outruns software
    /// adapters such as lavapipe: see `docs/performance.md`).
    #[default]
    Auto,
}

impl Backend {
    /// The names [`Backend::from_str`](std::str::FromStr) accepts.
    pub const NAMES: &'static [&'static str] = &["gpu", "cpu", "auto"];
}

impl std::str::FromStr for Backend {
    type Err = ParseNameError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        match name {
            "gpu" => Ok(Backend::Gpu),
            "cpu" => Ok(Backend::Cpu),
            "auto" => Ok(Backend::Auto),
            _ => Err(ParseNameError::new("backend", name, Self::NAMES)),
        }
    }
}
