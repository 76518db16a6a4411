//! A body's surface as a closed triangle mesh, and its geometry under cutting: a mesh split by a
//! plane into two closed, outward-wound sides, each closed by a cap on the plane, every output
//! vertex carrying where it came from in the input ([`split_by_plane`]).
//!
//! Pure geometry on [`crate::mesh::TriMesh`] (layer 1, beside `mesh`); binding the surface to
//! particles, drawing and exporting it build on this.

mod cap;
mod plane;
mod split;
mod topology;

pub use plane::Plane;
pub use split::{SidedMesh, Split, VertexOrigin, split_by_plane};
pub use topology::{check_closed, components};
