//! Every body's embedded surface ([`Surface`]): made with the simulation from the rest
//! positions, read as each piece's mesh in its current shape ([`Simulation::piece_meshes`]) and
//! written as files ([`Simulation::export_pieces`]).

use rustc_hash::FxHashMap as HashMap;
use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};

use super::Simulation;
use crate::blade::Region;
use crate::error::Error;
use crate::lattice::Layout;
use crate::mesh::TriMesh;
use crate::scene::Scene;
use crate::surface::check_closed;
use crate::surface::embed::{Bindings, Grid, bind};
use crate::surface::embedded::Surface;
use crate::surface::export::{PieceMesh, pieces_of, write_pieces};
use crate::surface::plane::Plane;
use crate::surface::slit::{OpenSlit, Side, Slit, SlitOrigin, Window, slit_by_plane};
use crate::surface::split::{CAP, SplitMode};

/// Whether `surface` is closed by index (every edge in two triangles, run both ways).
pub(super) fn is_closed(surface: &Surface) -> bool {
    let mesh = TriMesh { vertices: vec![Vec3::ZERO; surface.vertex_count()], triangles: surface.triangles.clone() };
    check_closed(&mesh, "surface").is_ok()
}

/// A surface revision no simulation has had yet.
pub(super) fn next_revision() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// Every body's surface and what a cut in progress keeps beside it: the facade's one field for
/// them ([`Simulation::surfaces`] reads them, a cut slits them).
pub(super) struct Surfaces {
    /// Each body's embedded surface (drawn, cut and exported).
    pub(super) per_body: Vec<Surface>,
    /// Per body, the cut a blade may still continue (see [`OpenSlit`]).
    pub(super) slits: Vec<Option<OpenSlit>>,
    /// Per body, whether its surface is closed (a cut keeps it so, or open): found once, as
    /// the check sorts every edge.
    pub(super) closed: Vec<bool>,
    /// Changes whenever `per_body` does; unique across simulations (what tells a renderer its
    /// uploaded copy is stale).
    pub(super) revision: u64,
    /// How long the last cut's surface update took (a measurement, not state).
    pub(super) last_update: std::time::Duration,
}

impl Surfaces {
    /// `per_body` as made, no slit open.
    pub(super) fn new(per_body: Vec<Surface>) -> Self {
        Self {
            slits: per_body.iter().map(|_| None).collect(),
            closed: per_body.iter().map(is_closed).collect(),
            per_body,
            revision: next_revision(),
            last_update: std::time::Duration::ZERO,
        }
    }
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
        'bodies: for n in 0..self.surfaces.per_body.len() {
            // The blade's next step continues its slit; any other cut starts one on the surface
            // as it is.
            let grown = self.surfaces.slits[n].as_ref().and_then(|o| o.window.merged(&window).map(|w| (w, o.closed)));
            // The blade's last step's surface, where it numbers the base's vertices as the base.
            let (base, window, previous, decided) = match (&self.surfaces.slits[n], grown) {
                (Some(open), Some((grown, _))) => {
                    let last = open
                        .points
                        .as_deref()
                        .map(|points| Previous::new(&self.surfaces.per_body[n], &open.base, points));
                    (&open.base, grown, last, open.decided.as_deref())
                }
                _ => (&self.surfaces.per_body[n], window, None, None),
            };
            // The slit is made on the base where its vertices were decided (where the blade
            // reached them), then put where they are now.
            let mut mesh = base.mesh(&x);
            let current = match decided {
                Some(decided) => {
                    let then = (mesh.vertices.iter().zip(decided)).map(|(&now, &then)| then.unwrap_or(now));
                    let then = then.collect();
                    Some(std::mem::replace(&mut mesh.vertices, then))
                }
                None => None,
            };
            let distances = mesh.vertices.iter().map(|&v| plane.signed_distance(v));
            let (lo, hi) = distances.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| (lo.min(d), hi.max(d)));
            if !(lo < 0.0 && hi >= 0.0) {
                continue;
            }
            // Closed surfaces get cut faces, open ones (an open source mesh) only their
            // triangles split.
            let closed = grown.map_or(self.surfaces.closed[n], |(_, closed)| closed);
            let mode = if closed { SplitMode::KnownClosed } else { SplitMode::Open };
            let span = &self.layout.spans()[n];
            let body = &self.scene.bodies[n];
            let grid =
                Grid { lattice: &span.lattice, base: span.base, first: body.lattice_origin(), spacing: body.spacing };
            // Where the lattice came apart before the surface's slit did (the blade past the last
            // particles, not yet past the surface beyond them), the slit goes on through: no
            // triangle may join two pieces.
            let (mut window, mut through) = (window, false);
            let (slit, cut, bindings) = loop {
                let Ok(Some(mut slit)) = slit_by_plane(&mesh, &plane, &window, mode) else { continue 'bodies };
                if let Some(current) = &current {
                    now(&mut slit, &mesh, current, &plane, base.vertex_count());
                }
                let sides = Sides::new(plane, window, behind, &x);
                let (cut, bindings) = rebind_slit(base, previous.as_ref(), &slit, &sides, &grid, &labels, &active);
                let piece = |v: u32| labels[bindings.of(v as usize)[0].0 as usize];
                // Only a triangle with a new point (on the section) can join two pieces.
                let new = base.vertex_count() as u32;
                let joins = |t: &&[u32; 3]| piece(t[0]) != piece(t[1]) || piece(t[1]) != piece(t[2]);
                let joins = |t: &[u32; 3]| t.iter().any(|&v| v >= new) && joins(&t);
                if through || !slit.mesh.triangles.iter().any(joins) {
                    break (slit, cut, bindings);
                }
                // Ahead of the blade (its edge is at v.0, it moves towards −along).
                (window.v.0, through) = (window.v.0 - mesh_size(&mesh), true);
            };
            let points =
                (slit.origins.iter().zip(&slit.side)).skip(base.vertex_count()).map(|(&o, &s)| (o, s)).collect();
            let decided = Some(reached(decided, &mesh, &plane, &window));
            let next = Surface { body: base.body, triangles: slit.mesh.triangles, cut, bindings };
            // The base moves into the open slit (bindings and all: 720 k entries on a
            // 100 k-triangle sphere, no copy).
            let base = match self.surfaces.slits[n].take().filter(|_| grown.is_some()) {
                Some(open) => {
                    self.surfaces.per_body[n] = next;
                    open.base
                }
                None => std::mem::replace(&mut self.surfaces.per_body[n], next),
            };
            self.surfaces.slits[n] = Some(OpenSlit { base, window, closed, points: Some(points), decided });
            changed = true;
        }
        if changed {
            self.surfaces.revision = next_revision();
        }
        Ok(())
    }

    /// Each body's surface: triangles and how each vertex rides on the particles.
    pub fn surfaces(&self) -> &[Surface] {
        &self.surfaces.per_body
    }

    /// Whether every body's surface is closed by index: each is as made (a cuboid's faces, a
    /// closed source mesh) and cuts keep it so.
    #[cfg_attr(not(feature = "gpu"), allow(dead_code))]
    pub(crate) fn surfaces_closed(&self) -> bool {
        self.surfaces.closed.iter().all(|&c| c)
    }

    /// Changes whenever [`Simulation::surfaces`] do (a cut, a restore); no two simulations
    /// share one.
    pub fn surface_revision(&self) -> u64 {
        self.surfaces.revision
    }

    /// Every piece's surface in its current shape with normals, pieces of removed particles
    /// left out; ordered by body, then by piece label.
    pub fn piece_meshes(&self) -> Result<Vec<PieceMesh>, Error> {
        let (x, labels) = (self.positions()?, self.piece_labels()?);
        let active = |i: u32| self.active(i as usize);
        Ok(self.surfaces.per_body.iter().flat_map(|s| pieces_of(s, &x, &labels, active)).collect())
    }

    /// Writes each piece's surface as `dir/piece-<n>.obj` and `dir/piece-<n>.glb` (glTF 2.0
    /// binary), with normals, in the current shape; `dir` is made if missing. Returns the files.
    pub fn export_pieces(&self, dir: &Path) -> Result<Vec<PathBuf>, Error> {
        let pieces = self.piece_meshes()?;
        let comment = format!("springcut {}: step {}, t = {} s", env!("CARGO_PKG_VERSION"), self.steps, self.time());
        write_pieces(dir, &pieces, &comment)
    }
}

/// `slit` (of the base where its vertices were `decided`) with its vertices where they are now
/// (the base `current`): an input vertex where it is; a point on an input edge at the same share
/// of it; a point between two section points at the same share between them; any other (a
/// window corner) moved as its vertices moved on average.
fn now(slit: &mut Slit, decided: &TriMesh, current: &[Vec3], plane: &Plane, base: usize) {
    let then = |i: u32| decided.vertices[i as usize].as_dvec3();
    let now = |i: u32| current[i as usize].as_dvec3();
    // The base's vertices keep their numbers: where they are now.
    slit.mesh.vertices[..base].copy_from_slice(&current[..base]);
    // The share of segment p–q (then) nearest y.
    let share = |p: DVec3, q: DVec3, y: DVec3| {
        let pq = q - p;
        if pq.length_squared() > 0.0 { ((y - p).dot(pq) / pq.length_squared()).clamp(0.0, 1.0) } else { 0.0 }
    };
    // Where the plane crossed edge a–b then, as (then, now).
    let crossing = |[a, b]: [u32; 2]| {
        let (da, db) = (plane.signed_distance(then(a).as_vec3()), plane.signed_distance(then(b).as_vec3()));
        let t = if da == db { 0.0 } else { (da / (da - db)).clamp(0.0, 1.0) };
        (then(a).lerp(then(b), t), now(a).lerp(now(b), t))
    };
    for (v, origin) in slit.origins.iter().enumerate().skip(base) {
        let y = slit.mesh.vertices[v].as_dvec3();
        let moved = match *origin {
            SlitOrigin::Source(i) => now(i),
            SlitOrigin::Near([a, b]) => {
                let t = share(then(a), then(b), y);
                now(a).lerp(now(b), t) + (y - then(a).lerp(then(b), t))
            }
            SlitOrigin::OnSection([e, f]) => {
                let ((p, p_now), (q, q_now)) = (crossing(e), crossing(f));
                let t = share(p, q, y);
                p_now.lerp(q_now, t) + (y - p.lerp(q, t))
            }
            SlitOrigin::Corner([a, b]) => y + (now(a) - then(a) + now(b) - then(b)) / 2.0,
        };
        slit.mesh.vertices[v] = moved.as_vec3();
    }
}

/// The positions the slit decided the base's vertices at (`decided`, `None` where not yet), with
/// those of every triangle the plane crosses or touches inside `window` now decided at `mesh`'s
/// (the positions this step decided them at).
fn reached(decided: Option<&[Option<Vec3>]>, mesh: &TriMesh, plane: &Plane, window: &Window) -> Vec<Option<Vec3>> {
    let mut out = decided.map_or_else(|| vec![None; mesh.vertices.len()], <[Option<Vec3>]>::to_vec);
    let d: Vec<f64> = mesh.vertices.iter().map(|&v| plane.signed_distance(v)).collect();
    let n = plane.normal.as_dvec3();
    let on_plane = |p: DVec3, dp: f64| p - n * dp;
    for t in &mesh.triangles {
        let reached = (0..3).any(|k| {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            let (pa, pb) = (mesh.vertices[a].as_dvec3(), mesh.vertices[b].as_dvec3());
            if d[a] == 0.0 {
                window.contains(pa)
            } else if (d[a] < 0.0) != (d[b] < 0.0) {
                let x = pa.lerp(pb, d[a] / (d[a] - d[b]));
                window.contains(on_plane(x, plane.normal.as_dvec3().dot(x) - plane.offset as f64))
            } else {
                false
            }
        });
        if reached {
            for &v in t {
                out[v as usize].get_or_insert(mesh.vertices[v as usize]);
            }
        }
    }
    out
}

/// The length of `mesh`'s bounding box's diagonal.
fn mesh_size(mesh: &crate::mesh::TriMesh) -> f64 {
    let (lo, hi) = mesh.bounds();
    (hi - lo).as_dvec3().length()
}

/// Which particles a vertex of a slit surface may ride on: none across the slit from it.
struct Sides<'a> {
    plane: Plane,
    window: Window,
    x: &'a [Vec3],
    /// Per particle: its distance from the plane, and its [`Sides::code`].
    distance: Vec<f64>,
    code: Vec<u8>,
}

/// The bit of [`Sides::code`] saying that the cut (deciding sides a little behind the plane)
/// put the particle above.
const ABOVE: u8 = 1 << 4;

impl<'a> Sides<'a> {
    /// The sides of `plane` inside `window` for particles at `x`, where the cut decided sides
    /// `behind` the plane.
    fn new(plane: Plane, window: Window, behind: f32, x: &'a [Vec3]) -> Self {
        let distance: Vec<f64> = x.iter().map(|&p| plane.signed_distance(p)).collect();
        let mut sides = Sides { plane, window, x, distance, code: Vec::new() };
        sides.code = (x.iter().zip(&sides.distance))
            .map(|(&p, &d)| sides.outside(p) | if d + behind as f64 >= 0.0 { ABOVE } else { 0 })
            .collect();
        sides
    }

    /// Which of the window's four edge lines `p` (projected on the plane) is outside, a bit
    /// each: a segment with both ends outside the same line crosses the plane outside the
    /// window (the lines' distances are affine along it).
    fn outside(&self, p: Vec3) -> u8 {
        let lines = self.window.lines(p.as_dvec3());
        (0..4).filter(|&k| lines[k] < 0.0).fold(0, |code, k| code | 1 << k)
    }

    /// Whether particle `j` is across the slit from a vertex at `y` on `side`: on the other
    /// side of the plane (as the cut decided it) with the segment between them through the
    /// slit. A vertex on both sides (the slit's tip, where its edge meets the surface, or off
    /// the slit) has nothing across.
    fn across(&self, y: Vec3, side: Side, j: u32) -> bool {
        self.any_across(y, side, &[(j, 1.0)])
    }

    /// Whether any particle of `binding` is [across](Sides::across) from `y` on `side`: the
    /// test every vertex of a slit surface makes, the sides compared first and segments
    /// plainly outside the window passed over.
    #[inline]
    fn any_across(&self, y: Vec3, side: Side, binding: &[(u32, f32)]) -> bool {
        let opposite = match side {
            Side::Both => return false,
            Side::Below => ABOVE,
            Side::Above => 0,
        };
        let mut out_y = None;
        binding.iter().any(|&(j, _)| {
            let code = self.code[j as usize];
            code & ABOVE == opposite && code & *out_y.get_or_insert_with(|| self.outside(y)) == 0 && self.through(y, j)
        })
    }

    /// Whether the segment from `y` to particle `j` passes through the window.
    fn through(&self, y: Vec3, j: u32) -> bool {
        let (xj, dj) = (self.x[j as usize], self.distance[j as usize]);
        let dy = self.plane.signed_distance(y);
        let t = if dy == dj { 0.0 } else { (dy / (dy - dj)).clamp(0.0, 1.0) };
        self.window.contains(y.as_dvec3() + (xj - y).as_dvec3() * t)
    }
}

/// The surface a blade's last step left: its vertices after the base's found by where they
/// come from and their side.
struct Previous<'a> {
    surface: &'a Surface,
    /// The vertex of each new point, by origin and side (`None` where two share them: a window
    /// corner may have the origin of a point on the section).
    points: HashMap<(SlitOrigin, Side), Option<u32>>,
}

impl<'a> Previous<'a> {
    /// `surface`, whose vertices are `base`'s and then `points`.
    fn new(surface: &'a Surface, base: &Surface, points: &[(SlitOrigin, Side)]) -> Self {
        let mut by_origin = HashMap::with_capacity_and_hasher(points.len(), Default::default());
        for (v, &point) in (base.vertex_count() as u32..).zip(points) {
            by_origin.entry(point).and_modify(|shared| *shared = None).or_insert(Some(v));
        }
        Previous { surface, points: by_origin }
    }

    /// The binding the vertex from `origin` on `side` had.
    fn binding(&self, origin: SlitOrigin, side: Side) -> Option<&'a [(u32, f32)]> {
        let v = match origin {
            SlitOrigin::Source(i) => Some(i),
            _ => self.points.get(&(origin, side)).copied().flatten(),
        };
        v.map(|v| self.surface.bindings.of(v as usize))
    }
}

/// The slit surface `slit` of `old` with every vertex bound to particles not across the slit
/// from it (and of the pieces its old particles on its side are in, by `labels`): a vertex
/// keeps its binding from `previous` (the blade's last step's surface) or, unmoved, from `old`,
/// where none of its particles is across; a point with nothing across is blended from the
/// vertices it lies between; the others are bound anew from the positions now. In parallel.
/// Returns the slit surface's cut flags and bindings.
fn rebind_slit(
    old: &Surface,
    previous: Option<&Previous>,
    slit: &Slit,
    sides: &Sides,
    grid: &Grid,
    labels: &[u32],
    active: &(impl Fn(u32) -> bool + Sync),
) -> (Vec<bool>, Bindings) {
    use rayon::prelude::*;
    let cut = (slit.cap.iter().zip(&slit.parent))
        .map(|(&cap, &parent)| cap || (parent != CAP && old.cut[parent as usize]))
        .collect();
    let rebind = Rebind { old, previous, slit, sides, grid, labels, active };
    let rows: Vec<Row> =
        (0..slit.mesh.vertices.len()).into_par_iter().with_min_len(1024).map(|v| rebind.vertex(v)).collect();
    let mut bindings = Bindings::new();
    bindings.offsets.reserve(rows.len());
    bindings.entries.reserve(old.bindings.entries.len() + 16 * (rows.len() - old.bindings.len()));
    for row in &rows {
        match row {
            Row::Kept(entries) => bindings.push_ordered(entries),
            Row::New(entries) => bindings.push(entries),
        }
    }
    (cut, bindings)
}

/// A slit surface vertex's binding: one it had, or a new one.
enum Row<'a> {
    Kept(&'a [(u32, f32)]),
    New(Vec<(u32, f32)>),
}

/// What [`rebind_slit`] binds each vertex from.
struct Rebind<'a, A> {
    old: &'a Surface,
    previous: Option<&'a Previous<'a>>,
    slit: &'a Slit,
    sides: &'a Sides<'a>,
    grid: &'a Grid<'a>,
    labels: &'a [u32],
    active: &'a A,
}

impl<'a, A: Fn(u32) -> bool> Rebind<'a, A> {
    /// Vertex `v`'s binding.
    fn vertex(&self, v: usize) -> Row<'a> {
        let Rebind { old, previous, slit, sides, grid, labels, active } = *self;
        let (y, origin, side) = (slit.mesh.vertices[v], slit.origins[v], slit.side[v]);
        let sources = match origin {
            SlitOrigin::Source(i) => [i, i],
            SlitOrigin::Near(pair) | SlitOrigin::OnSection([pair, _]) | SlitOrigin::Corner(pair) => pair,
        };
        let across = |j: u32| sides.across(y, side, j);
        // A vertex or a point where an input edge crosses the plane stays where it is; a point
        // the window made (on its edge, at its corner) keeps its last binding only where that
        // still puts it here, as one on the window's advancing edge moves with it.
        let tolerance = 1e-4 * grid.spacing as f64;
        let here = |b: &&[(u32, f32)]| {
            let at = || b.iter().map(|&(j, w)| sides.x[j as usize].as_dvec3() * w as f64).sum::<DVec3>();
            matches!(origin, SlitOrigin::Source(_) | SlitOrigin::Near(_)) || at().distance(y.as_dvec3()) <= tolerance
        };
        let last = previous.and_then(|p| p.binding(origin, side)).filter(here);
        let unmoved = match origin {
            SlitOrigin::Source(i) => Some(old.bindings.of(i as usize)),
            _ => None,
        };
        let mut kept = [last, unmoved].into_iter().flatten();
        if let Some(kept) = kept.find(|&b| !sides.any_across(y, side, b)) {
            return Row::Kept(kept);
        }
        // A point of the section with nothing across (ahead of the blade, or on the slit's tip)
        // rides on the vertices it lies between as it lies between them: exact, and no search.
        if side == Side::Both {
            let vertex = |v: u32| Blend::vertex(v, slit.mesh.vertices[v as usize]);
            let crossing = |[a, b]: [u32; 2]| Blend::crossing(vertex(a), vertex(b), &sides.plane);
            let ends = match origin {
                SlitOrigin::Source(_) | SlitOrigin::Corner(_) => None,
                SlitOrigin::Near([a, b]) => Some([Some(vertex(a)), Some(vertex(b))]),
                SlitOrigin::OnSection(edges) => Some(edges.map(crossing)),
            };
            let blend = ends.and_then(|[p, q]| Blend::through(&p, &q, y, tolerance));
            if let Some(entries) = blend.map(|b| b.weights(&old.bindings)).filter(|e| e.iter().all(|&(j, _)| active(j)))
            {
                return Row::New(entries);
            }
        }
        let x = sides.x;
        let near: Vec<u32> = sources.iter().flat_map(|&i| old.bindings.of(i as usize).iter().map(|e| e.0)).collect();
        // The pieces its old particles on its side belong to: earlier cuts that went through keep
        // it off the pieces across them.
        let mut pieces: Vec<u32> = near.iter().filter(|&&j| !across(j)).map(|&j| labels[j as usize]).collect();
        pieces.sort_unstable();
        pieces.dedup();
        let accept = |j: u32| active(j) && !across(j) && (pieces.is_empty() || pieces.contains(&labels[j as usize]));
        // Bound around where it is: from the nearest of its sources' particles on its side, the
        // walk to the particle nearest it (far from them on a mesh coarser than the lattice).
        let start = (near.iter().copied().filter(|&j| accept(j)))
            .min_by(|&a, &b| x[a as usize].distance_squared(y).total_cmp(&x[b as usize].distance_squared(y)))
            .unwrap_or(near[0]);
        let around = grid.walk(y, grid.coord(start), x, accept);
        Row::New(bind(y, around, grid, x, accept).unwrap_or_else(|| {
            // No particle on its side within two spacings (a sliver of the source mesh): the
            // nearest of the old binding's on its side, else its heaviest.
            let j = (near.iter().copied().filter(|&j| !across(j)))
                .min_by(|&a, &b| x[a as usize].distance_squared(y).total_cmp(&x[b as usize].distance_squared(y)))
                .unwrap_or(near[0]);
            vec![(j, 1.0)]
        }))
    }
}

/// A point of a slit surface as a blend of up to four of its vertices: where it is (by the
/// bindings before the slit) and each vertex's part.
#[derive(Clone, Copy)]
struct Blend {
    at: DVec3,
    parts: [(u32, f64); 4],
    len: usize,
}

impl Blend {
    /// Vertex `v`, at `at`.
    fn vertex(v: u32, at: Vec3) -> Blend {
        Blend { at: at.as_dvec3(), parts: [(v, 1.0); 4], len: 1 }
    }

    /// `a + t (b − a)`: `None` where that takes more than four vertices.
    fn mix(a: &Blend, b: &Blend, t: f64) -> Option<Blend> {
        if a.len + b.len > 4 {
            return None;
        }
        let mut out = Blend { at: a.at + (b.at - a.at) * t, ..*a };
        for k in 0..a.len {
            out.parts[k].1 = a.parts[k].1 * (1.0 - t);
        }
        for k in 0..b.len {
            out.parts[a.len + k] = (b.parts[k].0, b.parts[k].1 * t);
        }
        out.len = a.len + b.len;
        Some(out)
    }

    /// Where `plane` crosses the segment a–b.
    fn crossing(a: Blend, b: Blend, plane: &Plane) -> Option<Blend> {
        let (da, db) = (plane.signed_distance(a.at.as_vec3()), plane.signed_distance(b.at.as_vec3()));
        let t = if da == db { 0.0 } else { (da / (da - db)).clamp(0.0, 1.0) };
        Blend::mix(&a, &b, t)
    }

    /// `y` as the point of segment a–b it lies on; `None` where it is farther than `tolerance`
    /// from it.
    fn through(a: &Option<Blend>, b: &Option<Blend>, y: Vec3, tolerance: f64) -> Option<Blend> {
        let (a, b) = (a.as_ref()?, b.as_ref()?);
        let (ab, y) = (b.at - a.at, y.as_dvec3());
        let t =
            if ab.length_squared() > 0.0 { ((y - a.at).dot(ab) / ab.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
        Blend::mix(a, b, t).filter(|blend| blend.at.distance(y) <= tolerance)
    }

    /// The weights on particles: the vertices' bindings (by `bindings`) blended, each particle
    /// once.
    fn weights(&self, bindings: &Bindings) -> Vec<(u32, f32)> {
        let mut weights: Vec<(u32, f64)> = (self.parts[..self.len].iter())
            .flat_map(|&(v, part)| bindings.of(v as usize).iter().map(move |&(j, w)| (j, w as f64 * part)))
            .collect();
        weights.sort_by_key(|e| e.0);
        weights.dedup_by(|later, first| {
            let same = later.0 == first.0;
            if same {
                first.1 += later.1;
            }
            same
        });
        weights.into_iter().filter(|e| e.1 != 0.0).map(|(j, w)| (j, w as f32)).collect()
    }
}
