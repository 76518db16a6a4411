//! springcut: deformable bodies as mass-spring lattices, stepped by WGSL compute kernels on
//! any wgpu adapter or by a CPU twin that does the same maths kernel for kernel.
//!
//! Data flows one way: [`Scene`] (TOML or code) → [`BodyDesc`] → lattice (24 link slots,
//! one alive mask per particle) → engine buffers → kernels → readback when asked.
//!
//! ```
//! use springcut::{Backend, BodyDesc, Material, Scene, Simulation};
//! use glam::Vec3;
//!
//! let body = BodyDesc::cuboid([0.3, 0.3, 0.3], 0.1)?
//!     .with_material(Material::rigid())
//!     .with_origin(Vec3::new(1.85, 1.0, 1.85));
//! let mut sim = Simulation::new(&Scene::new(body), Backend::Cpu)?;
//! sim.step(400)?; // 0.2 s
//! let e = sim.energy()?;
//! println!("{} particles, {} springs, kinetic {:.2} J", sim.particle_count(), sim.spring_count(), e.kinetic);
//! # Ok::<(), springcut::Error>(())
//! ```
//!
//! Features: `gpu` (default) adds the wgpu engine and the offscreen renderer, `cli` derives
//! `clap::ValueEnum` on the named enums. Without default features the crate is the headless CPU
//! engine alone. The desktop app, the benchmark harness and the study's charts are the program
//! `springcut-cli` built on this crate (the repository's root). ARCHITECTURE.md draws the
//! layers; `docs/` holds the physics, cutting, the study and the performance figures.

/// The README's examples run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeDoctests;

mod backend;
mod blade;
mod body;
mod cpu;
pub mod distributed;
mod energy;
mod engine;
mod error;
pub mod experiment;
mod geometry;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod interaction;
pub mod lattice;
mod material;
mod memory;
pub mod mesh;
mod params;
mod passes;
pub mod reference;
#[cfg(feature = "gpu")]
pub mod render;
mod report;
mod scene;
#[cfg(feature = "gpu")]
mod shaders;
pub mod shape;
mod simulation;
mod snapshot;
mod stability;
mod state;
pub mod surface;
mod uniforms;

pub use backend::Backend;
pub use blade::{Blade, CutMode, Region};
pub use body::{BodyDesc, Face, Mass, MeshReport, MeshShape, Pin, Resolution};
pub use error::{Argument, Error, IoOperation, ParseNameError, SnapshotFault, Source};
pub use geometry::Ray;
pub use lattice::{Lattice, Layout, Span};
pub use material::{Elastic, LatticeConstants, LatticeForm, Material, Stiffness};
pub use params::{Integrator, MAX_BODIES, SimParams};
pub use report::{
    AdapterInfo, ContactReport, CutReport, DistributionReport, Energy, EngineChoice, EngineKind, Hit, Piece,
    SolverReport,
};
pub use scene::{Candidate, Collision, Forces, IntegratorChoice, Room, Scene};
pub use simulation::{Simulation, SimulationBuilder};
pub use snapshot::Snapshot;
pub use stability::Stability;
