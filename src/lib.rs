//! The springcut program: the desktop app (`app`), the command line's benchmark harness and soak
//! (`bench`) and the integrator study with its charts (`study`), each a user of the library
//! [`springcut`] (the physics and its I/O). Not a library for others: its API serves the
//! `springcut` binary, the benches and the integration tests.

#[cfg(feature = "app")]
pub mod app;
pub mod bench;
pub mod cluster;
pub mod demo;
pub mod stdout;
#[cfg(feature = "study")]
pub mod study;
