//! Every body's embedded surface ([`Surface`]): made with the simulation from the rest
//! positions, read as each piece's mesh in its current shape ([`Simulation::piece_meshes`]) and
//! written as files ([`Simulation::export_pieces`]).

use std::path::{Path, PathBuf};

use glam::Vec3;

use super::Simulation;
use crate::blade::Region;
use crate::error::Error;
use crate::lattice::Layout;
use crate::scene::Scene;
use crate::surface::embed::{Bindings, Grid, bind};
use crate::surface::embedded::Surface;
use crate::surface::export::{PieceMesh, pieces_of, write_pieces};
use crate::surface::plane::Plane;
use crate::surface::split::{SidedMesh, VertexOrigin, split_by_plane};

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

/// Within this share of the spacing of the plane, a particle counts as on it: it tells neither
/// side's piece.
const ON_PLANE: f32 = 0.1;

impl Simulation {
    /// After a cut that made new pieces: splits the surface of every body that gained a piece
    /// on the cut's plane, caps both sides, and binds each side's vertices to the particles of
    /// its own piece, at their positions now (so the cut faces lie on the plane exactly). A
    /// surface that is not closed (an open source mesh) is left as it was.
    pub(super) fn split_surfaces(&mut self, region: &Region, pieces_before: &[usize]) -> Result<(), Error> {
        let (x, labels) = (self.positions()?, self.piece_labels()?);
        let plane = Plane::through(region.origin, region.normal);
        let after = self.pieces_per_body(&labels);
        let mut changed = false;
        for n in 0..self.surfaces.len() {
            if after[n] <= pieces_before[n] {
                continue;
            }
            let span = &self.layout.spans()[n];
            let body = &self.scene.bodies[n];
            let grid =
                Grid { lattice: &span.lattice, base: span.base, first: body.lattice_origin(), spacing: body.spacing };
            let surface = &self.surfaces[n];
            let Ok(split) = split_by_plane(&surface.mesh(&x), &plane) else { continue };
            let flags = self.engine.flags();
            let active = |j: u32| flags[j as usize] & crate::state::flags::ACTIVE != 0;
            let mut next = Surface { body: n, triangles: Vec::new(), cut: Vec::new(), bindings: Bindings::new() };
            for (side, sided) in [(-1.0f32, &split.below), (1.0, &split.above)] {
                rebind_side(surface, sided, side, &plane, &grid, &x, &labels, &active, &mut next);
            }
            self.surfaces[n] = next;
            changed = true;
        }
        if changed {
            self.surface_revision = next_revision();
        }
        Ok(())
    }

    /// How many pieces each body's particles make up, from `labels`.
    pub(super) fn pieces_per_body(&self, labels: &[u32]) -> Vec<usize> {
        (self.layout.spans().iter())
            .map(|span| {
                let set: std::collections::BTreeSet<u32> =
                    span.range().filter(|&i| self.active(i)).map(|i| labels[i]).collect();
                set.len()
            })
            .collect()
    }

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
        let active = |i: u32| self.active(i as usize);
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

/// Appends one side of a split surface to `next`: its triangles (cut when they are cap faces
/// or pieces of faces that already were), and per vertex a binding to the particles of the
/// piece on its side: kept where the old binding already was, made anew from the positions now
/// where it reached across the plane and for the new vertices on it.
#[allow(clippy::too_many_arguments)]
fn rebind_side(
    old: &Surface,
    sided: &SidedMesh,
    side: f32,
    plane: &Plane,
    grid: &Grid,
    x: &[Vec3],
    labels: &[u32],
    active: &impl Fn(u32) -> bool,
    next: &mut Surface,
) {
    let offset = next.bindings.len() as u32;
    let p = grid.spacing;
    let on_side = |j: u32| side * plane.signed_distance(x[j as usize]) as f32 > ON_PLANE * p;
    // Which old triangle each side triangle comes from: the one on the same input vertices.
    let by_corners: std::collections::HashMap<[u32; 3], bool> = (old.triangles.iter().zip(&old.cut))
        .map(|(t, &cut)| {
            let mut k = *t;
            k.sort_unstable();
            (k, cut)
        })
        .collect();
    let inputs = |v: u32| match sided.origins[v as usize] {
        VertexOrigin::Source(i) => [i, i],
        VertexOrigin::Edge { a, b, .. } => [a, b],
    };
    for (t, &cap) in sided.mesh.triangles.iter().zip(&sided.cap) {
        let mut corners: Vec<u32> = t.iter().flat_map(|&v| inputs(v)).collect();
        corners.sort_unstable();
        corners.dedup();
        let was_cut = <[u32; 3]>::try_from(corners).ok().and_then(|k| by_corners.get(&k).copied()).unwrap_or(false);
        next.triangles.push(t.map(|v| v + offset));
        next.cut.push(cap || was_cut);
    }
    for (v, origin) in sided.origins.iter().enumerate() {
        let position = sided.mesh.vertices[v];
        // The old vertices this one comes from, and their particles.
        let sources = match *origin {
            VertexOrigin::Source(i) => vec![i],
            VertexOrigin::Edge { a, b, .. } => vec![a, b],
        };
        let near: Vec<u32> = sources.iter().flat_map(|&i| old.bindings.of(i as usize).iter().map(|e| e.0)).collect();
        // The piece on this side: that of the nearest particle clearly on it, among those or,
        // where none is (a vertex at a particle on the plane, which went to either piece), in
        // the block of two spacings around them.
        let nearest_on_side = |candidates: &mut dyn Iterator<Item = u32>| {
            candidates
                .filter(|&j| on_side(j) && active(j))
                .min_by(|&i, &j| {
                    x[i as usize].distance_squared(position).total_cmp(&x[j as usize].distance_squared(position))
                })
                .map(|j| labels[j as usize])
        };
        let target = nearest_on_side(&mut near.iter().copied()).or_else(|| {
            let c = grid.coord(near[0]);
            let block =
                (-2..=2).flat_map(|z| (-2..=2).flat_map(move |y| (-2..=2).map(move |x| glam::IVec3::new(x, y, z))));
            nearest_on_side(&mut block.filter_map(|d| grid.particle(c + d)))
        });
        let keep = match (*origin, target) {
            (VertexOrigin::Source(i), Some(label)) => {
                old.bindings.of(i as usize).iter().all(|&(j, _)| labels[j as usize] == label)
            }
            _ => false,
        };
        if keep {
            let VertexOrigin::Source(i) = *origin else { unreachable!() };
            next.bindings.push(old.bindings.of(i as usize));
            continue;
        }
        let around = grid.coord(near[0]);
        let accept = |j: u32| {
            active(j)
                && target.map_or(side * plane.signed_distance(x[j as usize]) as f32 >= 0.0, |l| labels[j as usize] == l)
        };
        let entries = bind(position, around, grid, x, accept).unwrap_or_else(|| {
            // No particle of its piece within two spacings (a sliver of the source mesh): the old
            // binding's heaviest particle on this side, else its heaviest.
            let j = near.iter().copied().find(|&j| on_side(j)).unwrap_or(near[0]);
            vec![(j, 1.0)]
        });
        next.bindings.push(&entries);
    }
}
