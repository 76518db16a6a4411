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
use crate::surface::check_closed;
use crate::surface::embed::{Bindings, Grid, bind};
use crate::surface::embedded::Surface;
use crate::surface::export::{PieceMesh, pieces_of, write_pieces};
use crate::surface::plane::Plane;
use crate::surface::slit::{OpenSlit, Side, Slit, SlitOrigin, Window, slit_by_plane_of_checked, slit_open_by_plane};
use crate::surface::split::CAP;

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
    /// After a cut: slits each body's surface along the cut's plane as far as the blade has
    /// swept (this step's rectangle joined to the earlier steps' of the same blade), and binds
    /// each slit face's vertices to the particles of its own side, at their positions now (so
    /// the cut faces lie on the plane). Where the cut went through, the pieces' surfaces are
    /// closed and apart. A surface that is not closed (an open source mesh) has the triangles
    /// the blade crossed split on the plane, each side's bound to its own side, no cut faces.
    /// `behind` is how far behind the blade's plane the cut decided sides.
    pub(super) fn slit_surfaces(&mut self, region: &Region, behind: f32) -> Result<(), Error> {
        let (x, labels) = (self.positions()?, self.piece_labels()?);
        let plane = Plane::through(region.origin, region.normal);
        let window = Window::of_region(region);
        let flags = self.engine.flags().to_vec();
        let active = |j: u32| flags[j as usize] & crate::state::flags::ACTIVE != 0;
        let mut changed = false;
        for n in 0..self.surfaces.len() {
            // The blade's next step continues its slit; any other cut starts one on the surface
            // as it is.
            let grown = self.slits[n].as_ref().and_then(|o| o.window.merged(&window).map(|w| (w, o.closed)));
            let (base, window) = match (&self.slits[n], grown) {
                (Some(open), Some((grown, _))) => (&open.base, grown),
                _ => (&self.surfaces[n], window),
            };
            let mesh = base.mesh(&x);
            let distances = mesh.vertices.iter().map(|&v| plane.signed_distance(v));
            let (lo, hi) = distances.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| (lo.min(d), hi.max(d)));
            if !(lo < 0.0 && hi >= 0.0) {
                continue;
            }
            // Closed surfaces get cut faces, open ones (an open source mesh) only their
            // triangles split; the check is made on a blade's first step.
            let closed = grown.map_or_else(|| check_closed(&mesh, "surface").is_ok(), |(_, closed)| closed);
            let slit = if closed {
                slit_by_plane_of_checked(&mesh, &plane, &window)
            } else {
                slit_open_by_plane(&mesh, &plane, &window)
            };
            let Ok(Some(slit)) = slit else { continue };
            let span = &self.layout.spans()[n];
            let body = &self.scene.bodies[n];
            let grid =
                Grid { lattice: &span.lattice, base: span.base, first: body.lattice_origin(), spacing: body.spacing };
            let sides = Sides { plane, window, behind, x: &x };
            let next = rebind_slit(base, &slit, &sides, &grid, &labels, &active);
            // The base moves into the open slit (bindings and all: 720 k entries on a
            // 100 k-triangle sphere, no copy).
            let base = match self.slits[n].take().filter(|_| grown.is_some()) {
                Some(open) => {
                    self.surfaces[n] = next;
                    open.base
                }
                None => std::mem::replace(&mut self.surfaces[n], next),
            };
            self.slits[n] = Some(OpenSlit { base, window, closed });
            changed = true;
        }
        if changed {
            self.surface_revision = next_revision();
        }
        Ok(())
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

/// Which particles a vertex of a slit surface may ride on: none across the slit from it.
struct Sides<'a> {
    plane: Plane,
    window: Window,
    /// How far behind `plane` the cut decided which side a particle is on.
    behind: f32,
    x: &'a [Vec3],
}

impl Sides<'_> {
    /// Whether particle `j` is across the slit from a vertex at `y` on `side`: on the other
    /// side of the plane (as the cut decided it) with the segment between them through the
    /// slit. A vertex on both sides (the slit's tip, where its edge meets the surface, or off
    /// the slit) has nothing across.
    fn across(&self, y: Vec3, side: Side, j: u32) -> bool {
        let above = match side {
            Side::Both => return false,
            Side::Below => false,
            Side::Above => true,
        };
        let xj = self.x[j as usize];
        let dj = self.plane.signed_distance(xj);
        if (dj + self.behind as f64 >= 0.0) == above {
            return false;
        }
        let dy = self.plane.signed_distance(y);
        let t = if dy == dj { 0.0 } else { (dy / (dy - dj)).clamp(0.0, 1.0) };
        self.window.contains(y.as_dvec3() + (xj - y).as_dvec3() * t)
    }
}

/// The slit surface `slit` of `old` with every vertex bound to particles not across the slit
/// from it (and of the pieces its old particles on its side are in, by `labels`): an unmoved
/// vertex keeps its binding where none of its particles is across, the others are bound anew
/// from the positions now.
fn rebind_slit(
    old: &Surface,
    slit: &Slit,
    sides: &Sides,
    grid: &Grid,
    labels: &[u32],
    active: &impl Fn(u32) -> bool,
) -> Surface {
    let mut next =
        Surface { body: old.body, triangles: slit.mesh.triangles.clone(), cut: Vec::new(), bindings: Bindings::new() };
    next.cut = (slit.cap.iter().zip(&slit.parent))
        .map(|(&cap, &parent)| cap || (parent != CAP && old.cut[parent as usize]))
        .collect();
    let x = sides.x;
    for (&y, (&origin, &side)) in slit.mesh.vertices.iter().zip(slit.origins.iter().zip(&slit.side)) {
        let sources = match origin {
            SlitOrigin::Source(i) => [i, i],
            SlitOrigin::Near(pair) => pair,
        };
        let across = |j: u32| sides.across(y, side, j);
        if let SlitOrigin::Source(i) = origin
            && !old.bindings.of(i as usize).iter().any(|&(j, _)| across(j))
        {
            next.bindings.push_ordered(old.bindings.of(i as usize));
            continue;
        }
        let near: Vec<u32> = sources.iter().flat_map(|&i| old.bindings.of(i as usize).iter().map(|e| e.0)).collect();
        // The pieces its old particles on its side belong to: earlier cuts that went through
        // keep it off the pieces across them.
        let mut pieces: Vec<u32> = near.iter().filter(|&&j| !across(j)).map(|&j| labels[j as usize]).collect();
        pieces.sort_unstable();
        pieces.dedup();
        let accept = |j: u32| active(j) && !across(j) && (pieces.is_empty() || pieces.contains(&labels[j as usize]));
        let entries = bind(y, grid.coord(near[0]), grid, x, accept).unwrap_or_else(|| {
            // No particle on its side within two spacings (a sliver of the source mesh): the
            // nearest of the old binding's on its side, else its heaviest.
            let j = (near.iter().copied().filter(|&j| !across(j)))
                .min_by(|&a, &b| x[a as usize].distance_squared(y).total_cmp(&x[b as usize].distance_squared(y)))
                .unwrap_or(near[0]);
            vec![(j, 1.0)]
        });
        next.bindings.push(&entries);
    }
    next
}
