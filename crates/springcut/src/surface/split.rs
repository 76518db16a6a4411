//! Cutting a closed, outward-wound triangle mesh by a plane into two closed sides, each capped
//! by the plane's section of the solid.
//!
//! **Which side a vertex is on.** Below, on or above the plane: a vertex within the split's
//! tolerance of it (`tolerance`: 1e-5 of the mesh's size) is on it. An off-plane vertex
//! has one copy, on its side; a vertex on the plane is a point of the section with a copy on each
//! side that uses it, as is each point where an edge crosses the plane (strictly between its
//! ends). So the plane passing through vertices, along edges or containing faces makes no
//! sliver: a triangle with no corner above is below (and the other way); a triangle with every
//! corner on the plane goes to the side it bounds (below when it faces along the normal); a
//! triangle with one corner on the plane and its other two across is cut in two at the opposite
//! edge's crossing, one with a corner alone on its side in three. Every edge of the input is
//! then in two triangles of one side, or its two halves' copies run it once on each side, where
//! both its ends are section points: each side is closed but for those edges, which the cap
//! closes (below's cap runs them the other way; above's is its mirror). A component of a side
//! with every vertex on the plane (the plane touching the mesh at a vertex, along an edge, or a
//! face lying in it) encloses nothing and is left out.
//!
//! **Provenance.** Every output vertex says where it came from in *this split's* input:
//! [`VertexOrigin::Source`] an input vertex off the plane, [`VertexOrigin::OnPlane`] one on it,
//! [`VertexOrigin::Edge`] the point on an input edge where the plane crosses it. Splitting an
//! output again (a second, crossing cut, or a cut of one piece) gives provenance in terms of that
//! output's vertices; compose the two to reach the first input.

use super::cap;
use super::plane::Plane;
use super::topology::{check_closed, components};
use crate::error::Error;
use crate::mesh::TriMesh;
use glam::DVec3;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

/// Where a vertex of a split's output comes from, in the split's input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VertexOrigin {
    /// Input vertex `0`, off the plane, unmoved.
    Source(u32),
    /// Input vertex `0`, on the plane (within the split's tolerance), unmoved: a point of the
    /// section, with a copy on each side that uses it.
    OnPlane(u32),
    /// The point `a + t·(b − a)` on input edge a → b where the plane crosses it: `a` is the
    /// edge's below end, `b` its above end, `t` in (0, 1). Each side has its own copy.
    Edge {
        /// The edge's end below the plane.
        a: u32,
        /// The edge's end above the plane (or on it).
        b: u32,
        /// Where along a → b the plane crosses.
        t: f32,
    },
}

/// One side of a split: a closed, consistently outward-wound mesh (by vertex index; see
/// [`check_closed`]), possibly empty, possibly several components, with each vertex's origin and
/// which triangles are cap faces.
#[derive(Debug, Clone, PartialEq)]
pub struct SidedMesh {
    /// The side's surface: the input's triangles on this side (those crossing the plane cut to
    /// it), then the cap.
    pub mesh: TriMesh,
    /// Per vertex of `mesh`, where it comes from in the split's input.
    pub origins: Vec<VertexOrigin>,
    /// Per triangle of `mesh`, whether it is a cap face (in the plane, facing out of the side).
    pub cap: Vec<bool>,
    /// Per triangle of `mesh`, the input triangle it is (a part of); [`CAP`] for cap faces.
    pub parent: Vec<u32>,
}

/// The [`SidedMesh::parent`] of a cap face: no input triangle.
pub const CAP: u32 = u32::MAX;

/// A mesh cut by a plane ([`split_by_plane`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// Where `normal · x < offset`; its cap faces along the plane's normal.
    pub below: SidedMesh,
    /// Where `normal · x > offset`; its cap faces against the plane's normal.
    pub above: SidedMesh,
}

impl SidedMesh {
    /// A side with nothing on it.
    pub fn empty() -> SidedMesh {
        SidedMesh {
            mesh: TriMesh { vertices: Vec::new(), triangles: Vec::new() },
            origins: Vec::new(),
            cap: Vec::new(),
            parent: Vec::new(),
        }
    }

    /// Whether the side has no triangles.
    pub fn is_empty(&self) -> bool {
        self.mesh.triangles.is_empty()
    }

    /// The side's connected components (triangles sharing a vertex index), each a side of its
    /// own with only the vertices it uses, renumbered in their order here, origins and cap flags
    /// kept. Each component of a closed side is closed.
    pub fn components(&self) -> Vec<SidedMesh> {
        components(&self.mesh).iter().map(|triangles| self.subset(triangles)).collect()
    }

    /// The triangles `triangles` with the vertices they use.
    fn subset(&self, triangles: &[usize]) -> SidedMesh {
        let mut index = vec![u32::MAX; self.mesh.vertices.len()];
        let mut out = SidedMesh::empty();
        for &t in triangles {
            let tri = self.mesh.triangles[t].map(|i| {
                if index[i as usize] == u32::MAX {
                    index[i as usize] = out.mesh.vertices.len() as u32;
                    out.mesh.vertices.push(self.mesh.vertices[i as usize]);
                    out.origins.push(self.origins[i as usize]);
                }
                index[i as usize]
            });
            out.mesh.triangles.push(tri);
            out.cap.push(self.cap[t]);
            out.parent.push(self.parent[t]);
        }
        out
    }

    /// The side itself, every vertex its own origin (the form of an input that was not cut).
    fn whole(mesh: &TriMesh) -> SidedMesh {
        SidedMesh {
            mesh: mesh.clone(),
            origins: (0..mesh.vertices.len() as u32).map(VertexOrigin::Source).collect(),
            cap: vec![false; mesh.triangles.len()],
            parent: (0..mesh.triangles.len() as u32).collect(),
        }
    }
}

/// What a split or a slit ([`super::slit::slit_by_plane`]) may assume of its input mesh, and so
/// what it makes of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SplitMode {
    /// Closed, manifold and consistently wound *by vertex index* (every edge in exactly two
    /// triangles, run once each way; weld a file's mesh with [`TriMesh::welded`] first) and wound
    /// outward, checked here: the sides are capped on the plane.
    #[default]
    Closed,
    /// As `Closed`, known to be so and not checked again (a mesh that passed before: the
    /// surface a blade's earlier steps slit); the check sorts every edge, the largest part of a
    /// step's surface update on a big mesh.
    KnownClosed,
    /// Anything (an open source mesh: a sheet, a scan with holes): the triangles on each side,
    /// those crossing the plane cut to it, and no cap faces.
    Open,
}

/// How far from a plane a vertex of `mesh` may be and count as on it: 1e-5 of the mesh's size
/// (so a vertex of a cut face is at most that far off the plane), plus a few f32 steps of its
/// largest coordinate (a vertex meant to be on the plane, as a symmetric mesh's are on its
/// symmetry planes, is off it by its rounding). A vertex beyond it is at least that far from
/// the points where its edges cross the plane, so no triangle the split makes is a sliver
/// thinner than it.
pub(crate) fn tolerance(mesh: &TriMesh) -> f64 {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for v in mesh.vertices.iter().filter(|v| v.is_finite()) {
        lo = lo.min(v.as_dvec3());
        hi = hi.max(v.as_dvec3());
    }
    if lo.x > hi.x {
        return 0.0;
    }
    1e-5 * (hi - lo).max_element() + 4.0 * f64::from(f32::EPSILON) * lo.abs().max(hi.abs()).max_element()
}

/// Which side of the plane a vertex is on, with the split's tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Class {
    Below,
    On,
    Above,
}

impl Class {
    /// The class of a vertex at signed distance `d`.
    pub(crate) fn of(d: f64, tolerance: f64) -> Class {
        if d < -tolerance {
            Class::Below
        } else if d > tolerance {
            Class::Above
        } else {
            Class::On
        }
    }
}

/// Cuts `mesh` by `plane` into its part below and its part above; for a closed `mode`, each
/// closed with cap faces on the plane.
///
/// A split's output is closed and outward-wound where its input is, so it can be split again.
/// A plane that misses the mesh (or only touches it) gives one side the mesh unchanged and the
/// other side empty.
///
/// Errors: an invalid plane ([`Error::InvalidField`]); a mesh with no triangles, a non-finite
/// vertex or, for [`SplitMode::Closed`], one that is not closed, manifold and consistently wound
/// ([`Error::Mesh`], naming the first offending triangle or edge).
pub fn split_by_plane(mesh: &TriMesh, plane: &Plane, mode: SplitMode) -> Result<Split, Error> {
    split_within(mesh, plane, mode, tolerance(mesh))
}

/// [`split_by_plane`] with the vertices within `tolerance` of the plane on it (a slit of some
/// of a mesh's triangles uses the whole mesh's).
pub(crate) fn split_within(mesh: &TriMesh, plane: &Plane, mode: SplitMode, tolerance: f64) -> Result<Split, Error> {
    const WHAT: &str = "surface";
    plane.check()?;
    if mesh.triangles.is_empty() {
        return Err(Error::Mesh { mesh: WHAT.into(), message: "has no triangles; there is nothing to split".into() });
    }
    if mode == SplitMode::Closed {
        check_closed(mesh, WHAT)?;
    }
    let used = {
        let mut used = vec![false; mesh.vertices.len()];
        mesh.triangles.iter().flatten().for_each(|&i| used[i as usize] = true);
        used
    };
    if let Some(v) = (0..mesh.vertices.len()).find(|&v| used[v] && !mesh.vertices[v].is_finite()) {
        return Err(Error::Mesh {
            mesh: WHAT.into(),
            message: format!("vertex {v} is not finite ({}); fix or remove it", mesh.vertices[v]),
        });
    }
    let distance: Vec<f64> = mesh.vertices.iter().map(|&v| plane.signed_distance(v)).collect();
    let class: Vec<Class> = distance.iter().map(|&d| Class::of(d, tolerance)).collect();
    let any = |c: Class| (0..class.len()).any(|v| used[v] && class[v] == c);
    if !any(Class::Below) {
        return Ok(Split { below: SidedMesh::empty(), above: SidedMesh::whole(mesh) });
    }
    if !any(Class::Above) {
        return Ok(Split { below: SidedMesh::whole(mesh), above: SidedMesh::empty() });
    }

    let mut sides = [SidedMesh::empty(), SidedMesh::empty()]; // [below, above]
    let side_of = |v: u32| usize::from(class[v as usize] == Class::Above);
    // Each vertex off the plane has one copy, on its side, these first in input order.
    let mut source = vec![u32::MAX; mesh.vertices.len()];
    for v in 0..mesh.vertices.len() {
        if used[v] && class[v] != Class::On {
            let side = &mut sides[side_of(v as u32)];
            source[v] = side.mesh.vertices.len() as u32;
            side.mesh.vertices.push(mesh.vertices[v]);
            side.origins.push(VertexOrigin::Source(v as u32));
        }
    }
    let mut points = Points::default();
    // Every triangle to its side: whole where no edge crosses the plane (one lying in it by its
    // normal), else cut at the crossing points.
    let mut pending: Vec<(usize, u32, [Corner; 3])> = Vec::with_capacity(mesh.triangles.len() + 64);
    for (parent, tri) in (0u32..).zip(&mesh.triangles) {
        let c = tri.map(|v| class[v as usize]);
        let count = |k: Class| c.iter().filter(|&&x| x == k).count();
        let (below, above) = (count(Class::Below), count(Class::Above));
        let corner = |points: &mut Points, v: u32| match class[v as usize] {
            Class::On => Corner::Point(points.on(mesh, v)),
            _ => Corner::Source(v),
        };
        if below == 0 || above == 0 {
            let side = if below > 0 {
                0
            } else if above > 0 {
                1
            } else {
                // In the plane: on the side it bounds (below it when it faces the normal).
                let [a, b, c] = tri.map(|v| mesh.vertices[v as usize].as_dvec3());
                usize::from((b - a).cross(c - a).dot(plane.normal.as_dvec3()) <= 0.0)
            };
            let corners = tri.map(|v| corner(&mut points, v));
            pending.push((side, parent, corners));
        } else if below + above == 2 {
            // One corner on the plane, o, and the edge x–y across it: two triangles.
            let k = (0..3).find(|&k| c[k] == Class::On).unwrap();
            let (o, x, y) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
            let (o, p) = (corner(&mut points, o), Corner::Point(points.crossing(mesh, &distance, &class, x, y)));
            pending.push((side_of(x), parent, [o, Corner::Source(x), p]));
            pending.push((side_of(y), parent, [o, p, Corner::Source(y)]));
        } else {
            // The corner alone on its side first (keeps the winding), then v, w.
            let k = (0..3).find(|&k| c[k] != c[(k + 1) % 3] && c[k] != c[(k + 2) % 3]).unwrap();
            let (lone, v, w) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
            let p_lv = Corner::Point(points.crossing(mesh, &distance, &class, lone, v));
            let p_wl = Corner::Point(points.crossing(mesh, &distance, &class, w, lone));
            let (lone_side, other) = (side_of(lone), 1 - side_of(lone));
            pending.push((lone_side, parent, [Corner::Source(lone), p_lv, p_wl]));
            pending.push((other, parent, [p_lv, Corner::Source(v), Corner::Source(w)]));
            pending.push((other, parent, [p_lv, Corner::Source(w), p_wl]));
        }
    }
    // Section points crowding round a vertex just beyond the tolerance: merged.
    merge_crowded(&mut pending, mesh, &points, 8.0 * tolerance);
    // The cap closes the below side's edges on the plane that no below triangle runs back: it
    // runs each of them the other way (the above side's triangles run them so).
    let mut plane_edges: HashSet<(u32, u32)> = HashSet::default();
    for (side, parent, corners) in &pending {
        let tri = corners.map(|c| match c {
            Corner::Source(i) => source[i as usize],
            Corner::Point(p) => points.copy(&mut sides[*side], p, *side),
        });
        if *side == 0 {
            for k in 0..3 {
                if let (Corner::Point(p), Corner::Point(q)) = (corners[k], corners[(k + 1) % 3]) {
                    plane_edges.insert((p, q));
                }
            }
        }
        sides[*side].mesh.triangles.push(tri);
        sides[*side].cap.push(false);
        sides[*side].parent.push(*parent);
    }

    if mode != SplitMode::Open {
        let mut cap_edges: Vec<(u32, u32)> =
            plane_edges.iter().filter(|&&(p, q)| !plane_edges.contains(&(q, p))).map(|&(p, q)| (q, p)).collect();
        cap_edges.sort_unstable();
        for tri in cap::triangulate(&cap_edges, &points.positions, plane.normal.as_dvec3())? {
            for (side, tri) in [(0, tri), (1, [tri[0], tri[2], tri[1]])] {
                let tri = tri.map(|p| points.copy(&mut sides[side], p, side));
                sides[side].mesh.triangles.push(tri);
                sides[side].cap.push(true);
                sides[side].parent.push(CAP);
            }
        }
    }

    let [mut below_side, mut above_side] = sides;
    if mode != SplitMode::Open {
        for side in [&mut below_side, &mut above_side] {
            unpinch(side, plane.normal.as_dvec3());
        }
    }
    let flat = |side: &SidedMesh, triangles: &[usize]| {
        triangles.iter().all(|&t| {
            side.mesh.triangles[t].iter().all(|&i| !matches!(side.origins[i as usize], VertexOrigin::Source(_)))
        })
    };
    Ok(Split { below: without_flat(below_side, flat), above: without_flat(above_side, flat) })
}

/// `side` with each edge on the plane that four of its triangles share made two: where the plane
/// lies along a mesh edge whose two faces dip to the same side (a valley it touches), the solid
/// on that side is two wedges meeting along the edge, each a surface face and a cap face. Each
/// surface face is paired with the cap face on its side of the edge (by which side of the edge,
/// in the plane, their third corners lie), and every vertex whose triangles then make more than
/// one fan gets a copy (same position and origin) for each fan after the first, so the side is
/// 2-manifold by index: two closed wedges touching along a line.
fn unpinch(side: &mut SidedMesh, normal: DVec3) {
    let mut by_edge: HashMap<(u32, u32), Vec<usize>> = HashMap::default();
    for (n, t) in side.mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            by_edge.entry((t[k], t[(k + 1) % 3])).or_default().push(n);
        }
    }
    let at = |v: u32| side.mesh.vertices[v as usize].as_dvec3();
    let third = |t: usize, p: u32, q: u32| *side.mesh.triangles[t].iter().find(|&&v| v != p && v != q).unwrap();
    // Per pinched edge (lower end first) and triangle on it, the triangle across it in its fan.
    let mut partner: HashMap<(usize, (u32, u32)), usize> = HashMap::default();
    let mut pinched_vertices: Vec<u32> = Vec::new();
    for (&(p, q), forward) in &by_edge {
        let Some(backward) = by_edge.get(&(q, p)) else { continue };
        if p > q || forward.len() != 2 || backward.len() != 2 {
            continue;
        }
        let across = normal.cross(at(q) - at(p));
        let sign = |t: usize| (at(third(t, p, q)) - at(p)).dot(across) > 0.0;
        let (f, b) = ([sign(forward[0]), sign(forward[1])], [sign(backward[0]), sign(backward[1])]);
        if f[0] == f[1] || b[0] == b[1] {
            continue; // not two wedges on either side of the edge
        }
        for (k, &t) in forward.iter().enumerate() {
            let other = if b[0] == f[k] { backward[0] } else { backward[1] };
            partner.insert((t, (p, q)), other);
            partner.insert((other, (p, q)), t);
        }
        pinched_vertices.extend([p, q]);
    }
    if partner.is_empty() {
        return;
    }
    pinched_vertices.sort_unstable();
    pinched_vertices.dedup();
    let mut around: HashMap<u32, Vec<usize>> = HashMap::default();
    for (n, t) in side.mesh.triangles.iter().enumerate() {
        for &v in t {
            if pinched_vertices.binary_search(&v).is_ok() {
                around.entry(v).or_default().push(n);
            }
        }
    }
    // Each pinched vertex's fans, found on the triangles as they are, then the copies made.
    let mut moves: Vec<(u32, Vec<usize>)> = Vec::new();
    for v in pinched_vertices {
        let fan = &around[&v];
        // Union–find over v's triangles, joined across each edge at v.
        let mut parent: Vec<usize> = (0..fan.len()).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        let local = |t: usize| fan.iter().position(|&u| u == t);
        for (i, &t) in fan.iter().enumerate() {
            let tri = side.mesh.triangles[t];
            for w in tri.iter().copied().filter(|&w| w != v) {
                let key = (v.min(w), v.max(w));
                let next = match partner.get(&(t, key)) {
                    Some(&other) => Some(other),
                    None => {
                        // The one triangle running the edge the other way.
                        let runs = |a: u32, b: u32| (0..3).any(|k| tri[k] == a && tri[(k + 1) % 3] == b);
                        let reverse = if runs(v, w) { (w, v) } else { (v, w) };
                        by_edge.get(&reverse).filter(|ts| ts.len() == 1).map(|ts| ts[0])
                    }
                };
                if let Some(j) = next.and_then(local) {
                    let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
        let roots: Vec<usize> = (0..fan.len()).map(|i| root(&mut parent, i)).collect();
        let mut groups: Vec<usize> = roots.clone();
        groups.sort_unstable();
        groups.dedup();
        for &g in &groups[1..] {
            moves.push((v, (0..fan.len()).filter(|&i| roots[i] == g).map(|i| fan[i]).collect()));
        }
    }
    for (v, triangles) in moves {
        side.mesh.vertices.push(side.mesh.vertices[v as usize]);
        side.origins.push(side.origins[v as usize]);
        let copy = side.mesh.vertices.len() as u32 - 1;
        for t in triangles {
            for c in side.mesh.triangles[t].iter_mut().filter(|c| **c == v) {
                *c = copy;
            }
        }
    }
}

/// The points of a split on the plane: its input vertices on the plane and the points where its
/// edges cross it, each with a copy on each side it is used on, made on first use.
#[derive(Default)]
struct Points {
    /// By what each lies on: an input vertex `(v, v)`, or an input edge by its below end and
    /// its above end.
    by_key: HashMap<(u32, u32), u32>,
    origins: Vec<VertexOrigin>,
    /// Where each is, as stored (f32), for the cap's triangulation.
    positions: Vec<DVec3>,
    /// Each one's vertex on each side, `u32::MAX` until used there.
    copies: Vec<[u32; 2]>,
}

impl Points {
    fn add(&mut self, key: (u32, u32), origin: VertexOrigin, at: impl FnOnce() -> glam::Vec3) -> u32 {
        *self.by_key.entry(key).or_insert_with(|| {
            self.origins.push(origin);
            self.positions.push(at().as_dvec3());
            self.copies.push([u32::MAX; 2]);
            self.origins.len() as u32 - 1
        })
    }

    /// Input vertex `v`, which is on the plane.
    fn on(&mut self, mesh: &TriMesh, v: u32) -> u32 {
        self.add((v, v), VertexOrigin::OnPlane(v), || mesh.vertices[v as usize])
    }

    /// Where the plane crosses input edge x–y, whose ends are on opposite sides.
    fn crossing(&mut self, mesh: &TriMesh, distance: &[f64], class: &[Class], x: u32, y: u32) -> u32 {
        let (a, b) = if class[x as usize] == Class::Below { (x, y) } else { (y, x) };
        let (da, db) = (distance[a as usize], distance[b as usize]);
        let t = da / (da - db); // da < 0 < db, so t in (0, 1)
        self.add((a, b), VertexOrigin::Edge { a, b, t: t as f32 }, || {
            let (pa, pb) = (mesh.vertices[a as usize].as_dvec3(), mesh.vertices[b as usize].as_dvec3());
            (pa + (pb - pa) * t).as_vec3()
        })
    }

    /// Point `p`'s vertex on `side` (0 below, 1 above), made there if it is not yet.
    fn copy(&mut self, mesh: &mut SidedMesh, p: u32, side: usize) -> u32 {
        let copy = &mut self.copies[p as usize][side];
        if *copy == u32::MAX {
            *copy = mesh.mesh.vertices.len() as u32;
            mesh.mesh.vertices.push(self.positions[p as usize].as_vec3());
            mesh.origins.push(self.origins[p as usize]);
        }
        *copy
    }
}

/// A triangle before the sides' numbering: its side (0 below, 1 above), its input triangle, its
/// corners.
type Pending = (usize, u32, [Corner; 3]);

/// `pending` with each section edge shorter than `within` collapsed (shortest first), where
/// that keeps both sides 2-manifold: the plane passing just beyond a vertex's tolerance crosses
/// its edges in a crowd of points round it, whose cap and surface triangles would be flat
/// within f32's rounding (their normals noise). A crossing point goes into its neighbour (an
/// input vertex on the plane is kept; of two crossings, the one whose position sorts first),
/// so every point stays where it was, on the plane, and the surface moves by less than
/// `within` near it; a collapse that would turn a triangle over or flatten it is not made. The order and the choices depend on positions only, so a slit of some of a
/// mesh's triangles merges as the whole mesh's split does.
fn merge_crowded(pending: &mut Vec<Pending>, mesh: &TriMesh, points: &Points, within: f64) {
    let mut below_edges: HashSet<(u32, u32)> = HashSet::default();
    for (_, _, c) in pending.iter().filter(|t| t.0 == 0) {
        for k in 0..3 {
            if let (Corner::Point(p), Corner::Point(q)) = (c[k], c[(k + 1) % 3]) {
                below_edges.insert((p, q));
            }
        }
    }
    let at = |p: u32| points.positions[p as usize];
    let bits = |p: u32| at(p).to_array().map(f64::to_bits);
    let mut short: Vec<(f64, [[u64; 3]; 2], u32, u32)> = (below_edges.iter())
        .filter(|&&(p, q)| !below_edges.contains(&(q, p)))
        .filter_map(|&(p, q)| {
            let length = at(p).distance(at(q));
            let key = if bits(p) <= bits(q) { [bits(p), bits(q)] } else { [bits(q), bits(p)] };
            (length < within).then_some((length, key, p, q))
        })
        .collect();
    if short.is_empty() {
        return;
    }
    short.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    // The triangles at each point, and what each point went into.
    let mut at_point: HashMap<u32, Vec<usize>> = HashMap::default();
    for (n, (_, _, c)) in pending.iter().enumerate() {
        for corner in c {
            if let Corner::Point(p) = *corner {
                at_point.entry(p).or_default().push(n);
            }
        }
    }
    let position = |c: Corner| match c {
        Corner::Point(p) => at(p),
        Corner::Source(i) => mesh.vertices[i as usize].as_dvec3(),
    };
    let normal = |t: &[Corner; 3]| {
        let [a, b, c] = t.map(position);
        (b - a).cross(c - a)
    };
    // Twice the area over the longest edge.
    let height = |t: &[Corner; 3]| {
        let [a, b, c] = t.map(position);
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        (b - a).cross(c - a).length() / longest
    };
    let mut into: HashMap<u32, u32> = HashMap::default();
    let find = |into: &HashMap<u32, u32>, mut p: u32| {
        while let Some(&q) = into.get(&p) {
            p = q;
        }
        p
    };
    let map = |into: &HashMap<u32, u32>, c: Corner| match c {
        Corner::Point(p) => Corner::Point(find(into, p)),
        source => source,
    };
    for (_, _, p, q) in short {
        let (p, q) = (find(&into, p), find(&into, q));
        if p == q {
            continue;
        }
        let on = |p: u32| matches!(points.origins[p as usize], VertexOrigin::OnPlane(_));
        let (keep, gone) = match (on(p), on(q)) {
            (true, true) => continue,
            (true, false) => (p, q),
            (false, true) => (q, p),
            (false, false) if bits(p) <= bits(q) => (p, q),
            (false, false) => (q, p),
        };
        // Each side: the triangles on both points must be the one the section edge is in, and
        // the points' only other common neighbour its third corner.
        let manifold = (0..2).all(|side| {
            let live = |n: &usize| {
                let (s, _, c) = pending[*n];
                let c = c.map(|c| map(&into, c));
                (s == side && c[0] != c[1] && c[1] != c[2] && c[2] != c[0]).then_some(c)
            };
            let around = |p: u32| -> Vec<[Corner; 3]> { at_point[&p].iter().filter_map(live).collect() };
            let (a, b) = (around(keep), around(gone));
            let neighbours = |ts: &[[Corner; 3]], p: u32| -> HashSet<Corner> {
                ts.iter().flatten().copied().filter(|&c| c != Corner::Point(p)).collect()
            };
            let shared: Vec<&[Corner; 3]> = a.iter().filter(|t| t.contains(&Corner::Point(gone))).collect();
            let [t] = shared.as_slice() else { return false };
            let third = *t.iter().find(|&&c| c != Corner::Point(keep) && c != Corner::Point(gone)).unwrap();
            let (na, nb) = (neighbours(&a, keep), neighbours(&b, gone));
            na.intersection(&nb).all(|&c| c == third)
                && b.iter().all(|t| {
                    t.contains(&Corner::Point(keep)) || {
                        let moved = t.map(|c| if c == Corner::Point(gone) { Corner::Point(keep) } else { c });
                        let (before, after) = (normal(t), normal(&moved));
                        before.dot(after) > 0.0 && height(&moved) > 1e-2 * within
                    }
                })
        });
        if !manifold {
            continue;
        }
        into.insert(gone, keep);
        let moved = at_point.remove(&gone).unwrap_or_default();
        at_point.entry(keep).or_default().extend(moved);
    }
    if into.is_empty() {
        return;
    }
    pending.retain_mut(|(_, _, c)| {
        *c = c.map(|c| map(&into, c));
        c[0] != c[1] && c[1] != c[2] && c[2] != c[0]
    });
}

/// A triangle corner before the sides' numbering: an input vertex or a plane point.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum Corner {
    Source(u32),
    Point(u32),
}

/// `side` without its components that `flat` says lie in the plane (they enclose nothing).
fn without_flat(side: SidedMesh, flat: impl Fn(&SidedMesh, &[usize]) -> bool) -> SidedMesh {
    let parts = components(&side.mesh);
    if !parts.iter().any(|p| flat(&side, p)) {
        return side;
    }
    let mut kept: Vec<usize> = parts.into_iter().filter(|p| !flat(&side, p)).flatten().collect();
    kept.sort_unstable();
    side.subset(&kept)
}
