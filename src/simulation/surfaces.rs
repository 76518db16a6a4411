//! Every body's embedded surface ([`Surface`]): made with the simulation from the rest
//! positions, read as each piece's mesh in its current shape ([`Simulation::piece_meshes`]) and
//! written as files ([`Simulation::export_pieces`]).

use std::path::{Path, PathBuf};

use glam::Vec3;

use super::Simulation;
use crate::error::Error;
use crate::lattice::Layout;
use crate::scene::Scene;
use crate::surface::embed::Grid;
use crate::surface::embedded::Surface;
use crate::surface::export::{PieceMesh, pieces_of, write_pieces};

/// A surface revision no simulation has had yet.
pub(super) fn next_revision() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// The surface of every body of `scene` laid out as `layout`, its particles resting at `x`.
pub(super) fn surfaces_of(scene: &Scene, layout: &Layout, x: &[Vec3]) -> Result<Vec<Surface>, Error> {
    (scene.bodies.iter().zip(layout.spans()).enumerate())
        .map(|(n, (body, span))| {
            let grid =
                Grid { lattice: &span.lattice, base: span.base, first: body.lattice_origin(), spacing: body.spacing };
            Surface::of_body(n, body, &grid, x)
        })
        .collect()
}

impl Simulation {
    /// Each body's surface: triangles and how each vertex rides on the particles.
    pub fn surfaces(&self) -> &[Surface] {
        &self.surfaces
    }

    /// Changes whenever [`Simulation::surfaces`] do (a cut, a restore); no two simulations
    /// share one.
    pub fn surface_revision(&self) -> u64 {
        self.surface_revision
    }

    /// Every piece's surface in its current shape with normals, pieces of removed particles
    /// left out; ordered by body, then by piece label.
    pub fn piece_meshes(&self) -> Result<Vec<PieceMesh>, Error> {
        let (x, labels) = (self.positions()?, self.piece_labels()?);
        let flags = self.particle_flags();
        let active = |i: u32| flags[i as usize] & crate::state::flags::ACTIVE != 0;
        Ok(self.surfaces.iter().flat_map(|s| pieces_of(s, &x, &labels, active)).collect())
    }

    /// Writes each piece's surface as `dir/piece-<n>.obj` and `dir/piece-<n>.glb` (glTF 2.0
    /// binary), with normals, in the current shape; `dir` is made if missing. Returns the files.
    pub fn export_pieces(&self, dir: &Path) -> Result<Vec<PathBuf>, Error> {
        let pieces = self.piece_meshes()?;
        let comment = format!("springcut {}: step {}, t = {} s", env!("CARGO_PKG_VERSION"), self.steps, self.time());
        write_pieces(dir, &pieces, &comment)
    }
}
