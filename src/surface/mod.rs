//! Surfaces embedded in the lattice: each body's surface bound to its particles (`embed`,
//! `embedded`), and pieces as meshes and files (`export`).

pub mod embed;
pub mod embedded;
pub mod export;
