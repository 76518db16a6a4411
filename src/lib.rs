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
//! let e = sim.energy();
//! println!("{} particles, {} springs, kinetic {:.2} J", sim.particle_count(), sim.spring_count(), e.kinetic);
//! # Ok::<(), springcut::Error>(())
//! ```
//!
//! Feature `gpu` (default) adds the wgpu engine; without default features the crate is the
//! headless CPU engine alone.

/// The README's examples run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

#[cfg(feature = "app")]
pub mod app;
pub mod blade;
pub mod body;
mod cpu;
mod error;
pub mod experiment;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod interaction;
pub mod lattice;
pub mod params;
mod passes;
pub mod reference;
#[cfg(feature = "gpu")]
pub mod render;
pub mod scene;
#[cfg(feature = "gpu")]
mod shaders;
pub mod shape;
mod simulation;
pub mod stability;
mod state;
#[cfg(feature = "study")]
pub mod study;
#[cfg(any(feature = "app", feature = "study"))]
mod system_font;
mod uniforms;

pub use blade::{Blade, CutMode, Region};
pub use body::{BodyDesc, Face, Mass, Material, Pin, Resolution, Stiffness};
pub use error::{Error, ParseNameError};
pub use lattice::Lattice;
pub use params::{Integrator, SimParams};
pub use scene::{Collision, Forces, Room, Scene};
pub use simulation::{
    AdapterInfo, Backend, ContactReport, CutReport, Energy, Engine, EngineChoice, Hit, Piece, Simulation,
    SimulationBuilder, SolverReport,
};
pub use stability::Stability;
