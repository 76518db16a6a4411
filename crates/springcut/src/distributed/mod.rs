//! One body across many processes: the scene's particles split into slabs along its longest
//! extent, one per rank, each rank stepping its slab and a halo of its neighbours' planes on its
//! own CPU engine and exchanging the halo every `m` steps (docs/distributed.md).
//!
//! A [`Communicator`] is how ranks talk: MPI's world under `mpirun` (`MpiWorld`, feature
//! `mpi`), or threads of one process ([`ThreadGroup`]). Hand one to
//! [`crate::SimulationBuilder::communicator`]; every rank builds the same scene and calls the
//! same methods of its [`crate::Simulation`], which then answers for the whole scene on every
//! rank ([`crate::Simulation::distribution`] says how it is split). A program whose calls only
//! rank 0 makes (the app) leads instead: [`crate::SimulationBuilder::leader`] on rank 0,
//! [`serve`] on the others until rank 0 calls [`release`].

mod comm;
mod decompose;
mod engine;
mod leader;
#[cfg(feature = "mpi")]
mod mpi;

pub use comm::{Communicator, ThreadGroup};
pub(crate) use engine::DistributedEngine;
pub(crate) use leader::LeaderEngine;
pub use leader::{release, serve};
#[cfg(feature = "mpi")]
pub use mpi::MpiWorld;
