//! Bodies' surfaces: each body's surface bound to its particles so it follows the lattice
//! (`embed`, `embedded`), its geometry under cutting — a closed mesh split by a plane into two
//! closed, outward-wound sides, each capped on the plane, every output vertex carrying where it
//! came from ([`split_by_plane`]) — and pieces as meshes and files (`export`).
//!
//! Layer 1, beside `mesh`: geometry on [`crate::mesh::TriMesh`] and the lattice; the simulation
//! builds, cuts and exports the surfaces with it.

mod cap;
pub mod embed;
pub mod embedded;
pub mod export;
pub mod plane;
pub mod shading;
pub mod slit;
pub mod split;
mod topology;

pub use plane::Plane;
pub use split::{SidedMesh, Split, SplitMode, VertexOrigin, split_by_plane};
pub use topology::{check_closed, components};
