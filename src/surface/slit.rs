//! A cut as far as the blade went: a closed mesh slit along a plane inside a [`Window`] (the
//! rectangle of the plane the blade has swept), open there and whole elsewhere.
//!
//! **How.** The mesh is split by the whole plane ([`split_by_plane`](super::split_by_plane)),
//! then the two sides are joined again outside the window: each cap face is clipped to the window (Sutherland–Hodgman
//! against its four edge lines), the section's points outside it are welded back to one vertex,
//! and the surface triangles along the section are subdivided where the window's edge crosses
//! the section, so the slit ends on the surface exactly where the blade's edge is. Inside the
//! body the window's edge is the slit's tip: both caps share its vertices, so the slit is a
//! closed pocket open to the outside and every piece stays closed by index. A window that holds
//! the whole section gives the plain split.
//!
//! **Points on the window's edge** count as inside it (the window is closed); a clip through a
//! corner puts its crossing point there as a vertex of its own at the corner's position, as
//! `split_by_plane` does on the plane: zero-area triangles, no gaps. Crossing points are keyed
//! by what they lie on (an input edge and a window line, or two window lines) and computed from
//! that alone, so neighbouring faces make the same vertex.
//!
//! **Open meshes** ([`slit_open_by_plane`]) have no caps: the split's triangles, the plane
//! points welded outside the window, and the section edges the window's edge crosses
//! subdivided at the crossing points, found here from the section's edges.
//!
//! **An edge that enters and leaves the window** between its ends (a blade narrower than a
//! triangle, or a window corner cutting one off) gets a vertex in the middle of its part inside,
//! one copy per side, so the slit's two lips along it are two edges.

use rustc_hash::FxHashMap as HashMap;

use glam::DVec3;

use super::plane::Plane;
use super::split::{CAP, Mode, VertexOrigin, split};
use super::topology::check_closed;
use crate::error::Error;
use crate::mesh::TriMesh;

/// A rectangle of a plane: `origin + u·edge + v·along` with u ∈ [0, length], v ∈ [v.0, v.1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// A corner on the blade's edge line.
    pub origin: DVec3,
    /// Unit vector along the blade's edge.
    pub edge: DVec3,
    /// Unit vector in the plane across the edge.
    pub along: DVec3,
    /// Extent along `edge`.
    pub length: f64,
    /// Extent along `along`: from, to.
    pub v: (f64, f64),
}

impl Window {
    /// The window of a blade's rectangle (a position or a step of it); its directions made
    /// unit in f64 (a blade's f32 ones are unit to a rounding).
    pub fn of_region(region: &crate::blade::Region) -> Window {
        Window {
            origin: region.origin.as_dvec3(),
            edge: region.edge.as_dvec3().normalize(),
            along: region.along.as_dvec3().normalize(),
            length: region.length as f64,
            v: (0.0, region.depth as f64),
        }
    }

    /// The window holding both, when `other` continues this one: the same plane, edge line and
    /// length, and an overlapping or touching extent across (what a blade's successive steps
    /// sweep). `None` when it is another cut.
    pub fn merged(&self, other: &Window) -> Option<Window> {
        let scale = self.origin.abs().max_element().max(self.length).max(self.v.1 - self.v.0).max(1e-30);
        let tolerance = 1e-5 * scale;
        let d = other.origin - self.origin;
        let normal = self.edge.cross(self.along);
        let parallel = self.edge.dot(other.edge) > 1.0 - 1e-9 && self.along.dot(other.along) > 1.0 - 1e-9;
        if !parallel || d.dot(normal).abs() > tolerance || d.dot(self.edge).abs() > tolerance {
            return None;
        }
        if (other.length - self.length).abs() > tolerance {
            return None;
        }
        let shift = d.dot(self.along);
        let v = (other.v.0 + shift, other.v.1 + shift);
        if v.0 > self.v.1 + tolerance || v.1 < self.v.0 - tolerance {
            return None;
        }
        Some(Window { v: (self.v.0.min(v.0), self.v.1.max(v.1)), ..*self })
    }

    /// Per edge line, how far inside `p` is: u, length − u, v − v.0, v.1 − v (all ≥ 0 inside).
    /// Of a point off the plane, those of its projection on it.
    pub(crate) fn lines(&self, p: DVec3) -> [f64; 4] {
        let r = p - self.origin;
        let (u, v) = (r.dot(self.edge), r.dot(self.along));
        [u, self.length - u, v - self.v.0, self.v.1 - v]
    }

    /// The part of segment `a`–`b` (in the plane) inside the window, as parameters `t` of
    /// `a + t·(b − a)` from, to; empty (from > to) where it misses.
    fn span(&self, a: DVec3, b: DVec3) -> (f64, f64) {
        let (sa, sb) = (self.lines(a), self.lines(b));
        (0..4).fold((0.0f64, 1.0f64), |(t0, t1), k| {
            let (p, q) = (sa[k], sb[k]);
            if p >= 0.0 && q >= 0.0 {
                (t0, t1)
            } else if p < 0.0 && q < 0.0 {
                (1.0, 0.0)
            } else {
                let t = p / (p - q);
                if p < 0.0 { (t0.max(t), t1) } else { (t0, t1.min(t)) }
            }
        })
    }

    /// Whether `p` (a point of the plane) is in the window, its edge included.
    pub fn contains(&self, p: DVec3) -> bool {
        self.lines(p).iter().all(|&s| s >= 0.0)
    }

    /// The corner where edge lines `k` (0 or 1) and `m` (2 or 3) meet.
    fn corner(&self, k: u8, m: u8) -> DVec3 {
        let (a, b) = (k.min(m), k.max(m));
        let u = if a == 0 { 0.0 } else { self.length };
        let v = if b == 2 { self.v.0 } else { self.v.1 };
        self.origin + self.edge * u + self.along * v
    }
}

/// A cut that a blade may still continue: the body's surface before it, and the window of the
/// plane the blade has swept so far. Each of the blade's steps slits `base` anew inside the
/// grown window. A snapshot keeps it, so a restored blade continues its slit.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenSlit {
    /// The surface before the blade's first step.
    pub base: super::embedded::Surface,
    /// What the blade has swept so far.
    pub window: Window,
    /// Whether `base` is closed (the slit has cut faces) or open (its triangles are split).
    pub closed: bool,
    /// Where the body's surface's vertices come from, where known (a slit's, from snapshot
    /// format 5 on): its first vertices are `base`'s in their order, then these new points, so
    /// the blade's next step can keep each one's binding from this one.
    pub points: Option<Vec<(SlitOrigin, Side)>>,
}

/// Which particles a slit surface's vertex may ride on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// Those below the plane, near the slit (the vertex is on its lower face or below it).
    Below,
    /// Those above the plane, near the slit.
    Above,
    /// Any not across the slit from it (a vertex off the slit, or on its tip or its ends).
    Both,
}

/// Where a slit surface's vertex comes from in the input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SlitOrigin {
    /// Input vertex `0`, unmoved.
    Source(u32),
    /// A new point (on the plane) near input vertices `0`: the ends of the input edge it lies
    /// on, or of one next to it.
    Near([u32; 2]),
    /// A point the window's edge made on the section, between the plane's crossings of input
    /// edges `0` and `1` (each by its ends).
    OnSection([[u32; 2]; 2]),
    /// A corner of the window inside the section, near input vertices `0` (as `Near`).
    Corner([u32; 2]),
}

impl SlitOrigin {
    /// The same origin with every input vertex `i` renamed `f(i)`.
    fn renamed(self, f: impl Fn(u32) -> u32) -> SlitOrigin {
        match self {
            SlitOrigin::Source(i) => SlitOrigin::Source(f(i)),
            SlitOrigin::Near(pair) => SlitOrigin::Near(pair.map(f)),
            SlitOrigin::OnSection(edges) => SlitOrigin::OnSection(edges.map(|e| e.map(&f))),
            SlitOrigin::Corner(pair) => SlitOrigin::Corner(pair.map(f)),
        }
    }
}

/// A mesh slit inside a window ([`slit_by_plane`]: closed and outward-wound by index, as its
/// input; [`slit_open_by_plane`]: as closed as its input was).
#[derive(Debug, Clone, PartialEq)]
pub struct Slit {
    /// The slit surface.
    pub mesh: TriMesh,
    /// Per vertex: where it comes from.
    pub origins: Vec<SlitOrigin>,
    /// Per vertex: which side's particles it rides on.
    pub side: Vec<Side>,
    /// Per triangle: whether it is a cap face (a face of the slit, in the plane).
    pub cap: Vec<bool>,
    /// Per triangle: the input triangle it is (part of); [`CAP`] for cap faces.
    pub parent: Vec<u32>,
}

/// A point of a cap being clipped: a plane point of the below side, or one the clip made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Point {
    /// Below-side vertex `0`.
    Input(u32),
    /// Where window line `2` crosses the below side's edge `0`–`1` (lower index first).
    OnEdge(u32, u32, u8),
    /// Where window lines `0` and `1` meet (lower first).
    Corner(u8, u8),
    /// The middle of the part of the below side's edge `0`–`1` inside the window, where the
    /// edge enters and leaves it between its ends: each side has its own copy, so the slit's
    /// two lips along the edge are two edges.
    Mid(u32, u32),
}

/// A point on an edge of the below side: where along it (from its lower-numbered end), and its
/// vertex on each side.
type EdgePoint = (f64, [u32; 2]);

/// What a clipped polygon's edge runs along.
#[derive(Debug, Clone, Copy)]
enum Carrier {
    /// The below side's edge between these vertices (lower index first).
    Edge(u32, u32),
    /// A window line.
    Line(u8),
}

/// Slits `mesh` (closed, outward-wound by index, as for
/// [`split_by_plane`](super::split_by_plane)) along `plane` inside `window`; `None` when the
/// plane misses the mesh or the window holds none of its section.
pub fn slit_by_plane(mesh: &TriMesh, plane: &Plane, window: &Window) -> Result<Option<Slit>, Error> {
    slit(mesh, plane, window, Mode::Checked)
}

/// [`slit_by_plane`] of a mesh known to be closed and outward-wound by index (one that passed
/// before: the surface a blade's earlier steps slit), without checking it again: the check
/// sorts every edge, the largest part of a step's surface update on a big mesh.
pub fn slit_by_plane_of_checked(mesh: &TriMesh, plane: &Plane, window: &Window) -> Result<Option<Slit>, Error> {
    slit(mesh, plane, window, Mode::Trusted)
}

/// A mesh that need not be closed (an open source mesh) slit along `plane` inside `window`:
/// the triangles the window's part of the plane crosses are split on it and the two sides'
/// copies of the points on it kept apart, with no cap faces (there is no inside to close);
/// outside the window the sides are joined as in [`slit_by_plane`]. `None` when the plane
/// misses the mesh or the window holds none of its section.
pub fn slit_open_by_plane(mesh: &TriMesh, plane: &Plane, window: &Window) -> Result<Option<Slit>, Error> {
    slit(mesh, plane, window, Mode::Open)
}

/// [`slit_whole`] made local: only the triangles the plane crosses or touches are slit (the
/// rest of the mesh keeps its triangles), and the output numbers the input's vertices as the
/// input does, the new points after them ([`onto_input`]). The touching ones (a corner exactly
/// on the plane) come along so that a component lying in the plane is seen whole and left out
/// as the whole split leaves it. An input that is not finite is slit whole (for its error).
fn slit(mesh: &TriMesh, plane: &Plane, window: &Window, mode: Mode) -> Result<Option<Slit>, Error> {
    let distance: Vec<f64> = mesh.vertices.iter().map(|&v| plane.signed_distance(v)).collect();
    let whole = || -> Result<Option<Slit>, Error> {
        let vertices: Vec<u32> = (0..mesh.vertices.len() as u32).collect();
        let triangles: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
        let slit = slit_whole(mesh, plane, window, mode)?;
        Ok(slit.map(|s| onto_input(s, mesh, &distance, &vertices, &[], &triangles)))
    };
    if plane.check().is_err()
        || mesh.triangles.is_empty()
        || distance.iter().any(|&d| !d.is_finite())
        || mesh.triangles.iter().flatten().any(|&v| v as usize >= mesh.vertices.len())
    {
        return whole(); // its errors
    }
    if mode == Mode::Checked {
        check_closed(mesh, "surface")?;
    }
    let below = |v: u32| distance[v as usize] < 0.0;
    let (crossing, kept): (Vec<u32>, Vec<u32>) = (0..mesh.triangles.len() as u32).partition(|&t| {
        let tri = mesh.triangles[t as usize];
        let n = tri.iter().filter(|&&v| below(v)).count();
        n == 1 || n == 2 || tri.iter().any(|&v| distance[v as usize] == 0.0)
    });
    if crossing.is_empty() {
        return Ok(None); // the plane misses it (or passes between its components)
    }
    // Those triangles on their own, vertices numbered in first use.
    let mut local_of = vec![u32::MAX; mesh.vertices.len()];
    let mut to_input = Vec::new();
    let mut near = TriMesh { vertices: Vec::new(), triangles: Vec::with_capacity(crossing.len()) };
    for &t in &crossing {
        let tri = mesh.triangles[t as usize].map(|v| {
            if local_of[v as usize] == u32::MAX {
                local_of[v as usize] = to_input.len() as u32;
                to_input.push(v);
                near.vertices.push(mesh.vertices[v as usize]);
            }
            local_of[v as usize]
        });
        near.triangles.push(tri);
    }
    // The crossed triangles close the same section loops the whole mesh has; a component in the
    // plane has all its triangles here.
    let mode = if mode == Mode::Open { Mode::Open } else { Mode::Trusted };
    let slit = slit_whole(&near, plane, window, mode)?;
    Ok(slit.map(|s| onto_input(s, mesh, &distance, &to_input, &kept, &crossing)))
}

/// The slit `local` of some of `mesh`'s triangles (their vertices `to_input`, the triangles
/// `parents`) with `mesh`'s triangles `kept` added unchanged: `mesh`'s vertices numbered as in
/// `mesh` (one left unused keeps its place), the new points after them in `local`'s order. A
/// vertex `local` does not have rides on the particles of its side of the plane (`distance`).
fn onto_input(local: Slit, mesh: &TriMesh, distance: &[f64], to_input: &[u32], kept: &[u32], parents: &[u32]) -> Slit {
    let n = mesh.vertices.len();
    let mut out = Slit {
        mesh: TriMesh { vertices: mesh.vertices.clone(), triangles: Vec::with_capacity(kept.len() + local.cap.len()) },
        origins: (0..n as u32).map(SlitOrigin::Source).collect(),
        side: distance.iter().map(|&d| if d < 0.0 { Side::Below } else { Side::Above }).collect(),
        cap: Vec::with_capacity(kept.len() + local.cap.len()),
        parent: Vec::with_capacity(kept.len() + local.cap.len()),
    };
    let index: Vec<u32> = (local.mesh.vertices.iter().zip(&local.origins).zip(&local.side))
        .map(|((&p, &origin), &side)| match origin {
            SlitOrigin::Source(i) => {
                let v = to_input[i as usize];
                out.side[v as usize] = side;
                v
            }
            new => {
                out.mesh.vertices.push(p);
                out.origins.push(new.renamed(|i| to_input[i as usize]));
                out.side.push(side);
                out.mesh.vertices.len() as u32 - 1
            }
        })
        .collect();
    for &t in kept {
        out.mesh.triangles.push(mesh.triangles[t as usize]);
        out.cap.push(false);
        out.parent.push(t);
    }
    for ((t, cap), parent) in local.mesh.triangles.iter().zip(local.cap).zip(local.parent) {
        out.mesh.triangles.push(t.map(|v| index[v as usize]));
        out.cap.push(cap);
        out.parent.push(if parent == CAP { CAP } else { parents[parent as usize] });
    }
    out
}

/// The slit of the whole mesh, every triangle split and every vertex renumbered.
fn slit_whole(mesh: &TriMesh, plane: &Plane, window: &Window, mode: Mode) -> Result<Option<Slit>, Error> {
    let split = split(mesh, plane, mode)?;
    let (below, above) = (&split.below, &split.above);
    if below.is_empty() || above.is_empty() {
        return Ok(None);
    }
    let key = |o: &VertexOrigin| match *o {
        VertexOrigin::Edge { a, b, .. } => Some((a, b)),
        VertexOrigin::Source(_) => None,
    };
    let position = |v: u32| below.mesh.vertices[v as usize].as_dvec3();
    let inside: Vec<bool> = (0..below.mesh.vertices.len() as u32)
        .map(|v| key(&below.origins[v as usize]).is_some() && window.contains(position(v)))
        .collect();
    let above_of: HashMap<(u32, u32), u32> =
        (0u32..).zip(&above.origins).filter_map(|(v, o)| key(o).map(|k| (k, v))).collect();
    let below_of: HashMap<(u32, u32), u32> =
        (0u32..).zip(&below.origins).filter_map(|(v, o)| key(o).map(|k| (k, v))).collect();
    let point_position = |p: Point| -> DVec3 {
        match p {
            Point::Input(v) => position(v),
            Point::OnEdge(lo, hi, k) => {
                let (a, b) = (position(lo), position(hi));
                let (sa, sb) = (window.lines(a)[k as usize], window.lines(b)[k as usize]);
                let t = if sa == sb { 0.5 } else { (sa / (sa - sb)).clamp(0.0, 1.0) };
                a + (b - a) * t
            }
            Point::Corner(k, m) => window.corner(k, m),
            Point::Mid(lo, hi) => {
                let (a, b) = (position(lo), position(hi));
                let (t0, t1) = window.span(a, b);
                a + (b - a) * ((t0 + t1) / 2.0)
            }
        }
    };
    // The caps' faces clipped to the window (polygons of at least three points).
    let caps: Vec<[u32; 3]> =
        (below.mesh.triangles.iter().zip(&below.cap)).filter(|(_, c)| **c).map(|(t, _)| *t).collect();
    let polygons: Vec<(u32, Vec<Point>)> = (caps.iter())
        .map(|tri| (tri[0], clip(tri, window, &point_position)))
        .filter(|(_, polygon)| polygon.len() >= 3)
        .collect();
    let open = mode == Mode::Open;
    if !open && polygons.is_empty() {
        return Ok(None);
    }
    let near = |o: &VertexOrigin| match *o {
        VertexOrigin::Source(i) => SlitOrigin::Source(i),
        VertexOrigin::Edge { a, b, .. } => SlitOrigin::Near([a, b]),
    };
    // A point on the below side's section edge lo–hi.
    let on_section = |lo: u32, hi: u32| match (key(&below.origins[lo as usize]), key(&below.origins[hi as usize])) {
        (Some((a, b)), Some((c, d))) => SlitOrigin::OnSection([[a, b], [c, d]]),
        _ => near(&below.origins[lo as usize]),
    };

    let mut out = Slit { mesh: TriMesh { vertices: Vec::new(), triangles: Vec::new() }, ..empty_slit() };
    let push = |out: &mut Slit, p: glam::Vec3, origin: SlitOrigin, side: Side| {
        out.mesh.vertices.push(p);
        out.origins.push(origin);
        out.side.push(side);
        out.mesh.vertices.len() as u32 - 1
    };
    // Below's vertices, then above's except the plane points outside the window (welded to
    // below's copy).
    let below_out: Vec<u32> = (0..below.mesh.vertices.len())
        .map(|v| {
            let origin = &below.origins[v];
            let side = if key(origin).is_some() && !inside[v] { Side::Both } else { Side::Below };
            push(&mut out, below.mesh.vertices[v], near(origin), side)
        })
        .collect();
    let above_out: Vec<u32> = (0..above.mesh.vertices.len())
        .map(|v| {
            let origin = &above.origins[v];
            match key(origin).and_then(|k| below_of.get(&k)) {
                Some(&b) if !inside[b as usize] => below_out[b as usize],
                _ => push(&mut out, above.mesh.vertices[v], near(origin), Side::Above),
            }
        })
        .collect();
    for (side, index) in [(below, &below_out), (above, &above_out)] {
        for ((t, &cap), &parent) in side.mesh.triangles.iter().zip(&side.cap).zip(&side.parent) {
            if !cap {
                out.mesh.triangles.push(t.map(|v| index[v as usize]));
                out.cap.push(false);
                out.parent.push(parent);
            }
        }
    }

    // The caps: below's as it faces, above's reversed on its own copies of the plane points
    // inside the window; the points the clip made are shared.
    let cap_edges: rustc_hash::FxHashSet<(u32, u32)> =
        caps.iter().flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3]))).collect();
    let up = |v: u32| {
        key(&below.origins[v as usize])
            .and_then(|k| above_of.get(&k))
            .map_or(below_out[v as usize], |&a| above_out[a as usize])
    };
    // Per point the clip made, its vertex on each side (one shared but for a `Mid`); per edge
    // of the below side, the points on it with where along it.
    let mut made: HashMap<Point, [u32; 2]> = HashMap::default();
    let mut on_edge: HashMap<(u32, u32), Vec<EdgePoint>> = HashMap::default();
    for (first, polygon) in &polygons {
        let mut ids: Vec<[u32; 2]> = polygon
            .iter()
            .map(|&p| match p {
                Point::Input(v) => [below_out[v as usize], up(v)],
                _ => *made.entry(p).or_insert_with(|| {
                    let x = point_position(p);
                    let origin = match p {
                        Point::OnEdge(lo, hi, _) | Point::Mid(lo, hi) => on_section(lo, hi),
                        _ => match near(&below.origins[*first as usize]) {
                            SlitOrigin::Near(pair) => SlitOrigin::Corner(pair),
                            other => other,
                        },
                    };
                    let ids = match p {
                        Point::Mid(..) => {
                            [Side::Below, Side::Above].map(|side| push(&mut out, x.as_vec3(), origin, side))
                        }
                        _ => [push(&mut out, x.as_vec3(), origin, Side::Both); 2],
                    };
                    if let Point::OnEdge(lo, hi, _) | Point::Mid(lo, hi) = p {
                        let (a, b) = (position(lo), position(hi));
                        on_edge.entry((lo, hi)).or_default().push(((x - a).dot(b - a), ids));
                    }
                    ids
                }),
            })
            .collect();
        // A fan from a point with a copy per side where there is one: a diagonal between two
        // shared points (on the slit's tip) would be an edge of both faces of the slit.
        let apex = ids.iter().position(|id| id[0] != id[1]).unwrap_or(0);
        ids.rotate_left(apex);
        for k in 1..ids.len() - 1 {
            out.mesh.triangles.push([ids[0][0], ids[k][0], ids[k + 1][0]]);
            out.mesh.triangles.push([ids[0][1], ids[k + 1][1], ids[k][1]]);
            out.cap.extend([true, true]);
            out.parent.extend([CAP, CAP]);
        }
    }

    if open {
        // No caps to clip: the points where the window's edge crosses the section's edges
        // (below's edges between two plane points) are made here.
        let scale = 1e-9 * (window.length + (window.v.1 - window.v.0));
        let mut edges: Vec<(u32, u32)> = (below.mesh.triangles.iter())
            .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
            .filter(|&(a, b)| key(&below.origins[a as usize]).is_some() && key(&below.origins[b as usize]).is_some())
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        edges.sort_unstable();
        edges.dedup();
        for (lo, hi) in edges {
            let (a, b) = (position(lo), position(hi));
            let origin = on_section(lo, hi);
            let mut crossings = 0;
            for k in 0..4u8 {
                let (sa, sb) = (window.lines(a)[k as usize], window.lines(b)[k as usize]);
                if (sa < 0.0) == (sb < 0.0) {
                    continue;
                }
                let x = point_position(Point::OnEdge(lo, hi, k));
                let lines = window.lines(x);
                if (0..4).any(|m| m != k as usize && lines[m] < -scale) {
                    continue; // crosses the line outside the window
                }
                let id = push(&mut out, x.as_vec3(), origin, Side::Both);
                on_edge.entry((lo, hi)).or_default().push(((x - a).dot(b - a), [id; 2]));
                crossings += 1;
            }
            if crossings == 2 {
                // In and out between its ends: the part inside gets a vertex per side.
                let x = point_position(Point::Mid(lo, hi));
                let ids = [Side::Below, Side::Above].map(|side| push(&mut out, x.as_vec3(), origin, side));
                on_edge.entry((lo, hi)).or_default().push(((x - a).dot(b - a), ids));
            }
        }
        if !inside.contains(&true) && on_edge.is_empty() {
            return Ok(None);
        }
    }
    // The section's edges the window's edge crosses: the surface faces on them take the
    // crossing points, below's face and above's each in its own direction.
    // Only faces with two corners on the plane can hold a section edge.
    let on_plane: Vec<bool> = (out.origins.iter()).map(|o| !matches!(o, SlitOrigin::Source(_))).collect();
    let mut faces: HashMap<(u32, u32), usize> = HashMap::default();
    // An open mesh's by undirected edge and side (below's triangles come first): it need not
    // be consistently wound, so both sides' faces on an edge outside the window may run it the
    // same way.
    let mut sided: HashMap<((u32, u32), bool), usize> = HashMap::default();
    let below_faces = below.mesh.triangles.len();
    for (t, tri) in out.mesh.triangles.iter().enumerate() {
        if !out.cap[t] && tri.iter().filter(|&&v| on_plane[v as usize]).count() >= 2 {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                if open {
                    sided.insert(((a.min(b), a.max(b)), t < below_faces), t);
                } else {
                    faces.insert((a, b), t);
                }
            }
        }
    }
    // In edge order, so the output does not depend on hashing (a snapshot holds it).
    let mut on_edge: Vec<_> = on_edge.into_iter().collect();
    on_edge.sort_unstable_by_key(|(edge, _)| *edge);
    for ((lo, hi), mut points) in on_edge {
        if open {
            // Each side's face on the edge, whichever way it runs it (an open mesh need not
            // be consistently wound).
            points.sort_by(|a, b| a.0.total_cmp(&b.0)); // from lo to hi
            let [below_ids, above_ids] = [0, 1].map(|side| points.iter().map(|p| p.1[side]).collect::<Vec<u32>>());
            subdivide_sided(&mut out, &mut sided, true, below_out[lo as usize], below_out[hi as usize], &below_ids);
            subdivide_sided(&mut out, &mut sided, false, up(lo), up(hi), &above_ids);
            continue;
        }
        // The cap runs each section edge opposite to the surface face on it.
        let (i, j) = if cap_edges.contains(&(lo, hi)) && !cap_edges.contains(&(hi, lo)) {
            (lo, hi)
        } else if cap_edges.contains(&(hi, lo)) && !cap_edges.contains(&(lo, hi)) {
            (hi, lo)
        } else {
            continue; // an edge inside the cap, not on the section's boundary
        };
        points.sort_by(|a, b| a.0.total_cmp(&b.0)); // from lo to hi
        if i != lo {
            points.reverse(); // now from i to j
        }
        // Below's face runs j → i, above's i → j.
        let reversed: Vec<u32> = points.iter().rev().map(|p| p.1[0]).collect();
        let ids: Vec<u32> = points.iter().map(|p| p.1[1]).collect();
        subdivide(&mut out, &mut faces, below_out[j as usize], below_out[i as usize], &reversed);
        subdivide(&mut out, &mut faces, up(i), up(j), &ids);
    }
    Ok(Some(compacted(out)))
}

fn empty_slit() -> Slit {
    Slit {
        mesh: TriMesh { vertices: Vec::new(), triangles: Vec::new() },
        origins: Vec::new(),
        side: Vec::new(),
        cap: Vec::new(),
        parent: Vec::new(),
    }
}

/// The polygon of cap triangle `tri` inside the window, as points.
fn clip(tri: &[u32; 3], window: &Window, position: &impl Fn(Point) -> DVec3) -> Vec<Point> {
    // Most of a section lies outside a blade's window: a triangle with every corner outside
    // one edge line has nothing inside.
    let corners = tri.map(|v| window.lines(position(Point::Input(v))));
    if (0..4).any(|k| corners.iter().all(|l| l[k] < 0.0)) {
        return Vec::new();
    }
    let sorted = |a: u32, b: u32| Carrier::Edge(a.min(b), a.max(b));
    let mut polygon: Vec<(Point, Carrier)> =
        (0..3).map(|k| (Point::Input(tri[k]), sorted(tri[k], tri[(k + 1) % 3]))).collect();
    for line in 0..4u8 {
        if polygon.is_empty() {
            break;
        }
        let s: Vec<f64> = polygon.iter().map(|&(p, _)| window.lines(position(p))[line as usize]).collect();
        let crossing = |c: Carrier| match c {
            Carrier::Edge(lo, hi) => Point::OnEdge(lo, hi, line),
            Carrier::Line(m) => Point::Corner(m.min(line), m.max(line)),
        };
        let mut next = Vec::with_capacity(polygon.len() + 1);
        for e in 0..polygon.len() {
            let (p, carrier) = polygon[e];
            let (sp, sq) = (s[e], s[(e + 1) % polygon.len()]);
            if sp >= 0.0 {
                next.push((p, carrier));
                if sq < 0.0 {
                    next.push((crossing(carrier), Carrier::Line(line)));
                }
            } else if sq >= 0.0 {
                next.push((crossing(carrier), carrier));
            }
        }
        polygon = next;
    }
    let mut points: Vec<Point> = polygon.into_iter().map(|(p, _)| p).collect();
    points.dedup();
    while points.len() > 1 && points.first() == points.last() {
        points.pop();
    }
    // Between the two points where an edge enters and leaves the window, its middle.
    let n = points.len();
    let mut out = Vec::with_capacity(n + 1);
    for k in 0..n {
        out.push(points[k]);
        if let (Point::OnEdge(lo, hi, _), Point::OnEdge(lo2, hi2, _)) = (points[k], points[(k + 1) % n])
            && (lo, hi) == (lo2, hi2)
        {
            out.push(Point::Mid(lo, hi));
        }
    }
    out
}

/// Replaces the face with directed edge `a` → `b` by a fan from its third corner through
/// `points` (ordered from `a` to `b`).
fn subdivide(out: &mut Slit, faces: &mut HashMap<(u32, u32), usize>, a: u32, b: u32, points: &[u32]) {
    let Some(&t) = faces.get(&(a, b)) else { return };
    faces.remove(&(a, b));
    for (index, face) in fan(out, t, a, b, points) {
        for e in 0..3 {
            faces.insert((face[e], face[(e + 1) % 3]), index);
        }
    }
}

/// [`subdivide`] of the face on edge `a`–`b` (either way round) of the side `below` says, in a
/// map by undirected edge and side.
fn subdivide_sided(
    out: &mut Slit,
    faces: &mut HashMap<((u32, u32), bool), usize>,
    below: bool,
    a: u32,
    b: u32,
    points: &[u32],
) {
    let undirected = |a: u32, b: u32| (a.min(b), a.max(b));
    let Some(&t) = faces.get(&(undirected(a, b), below)) else { return };
    faces.remove(&(undirected(a, b), below));
    let tri = out.mesh.triangles[t];
    let reversed: Vec<u32> = points.iter().rev().copied().collect();
    let forward = (0..3).any(|r| tri[r] == a && tri[(r + 1) % 3] == b);
    let (a, b, points) = if forward { (a, b, points) } else { (b, a, &reversed[..]) };
    for (index, face) in fan(out, t, a, b, points) {
        for e in 0..3 {
            faces.insert((undirected(face[e], face[(e + 1) % 3]), below), index);
        }
    }
}

/// Face `t` (with directed edge `a` → `b`) replaced by a fan from its third corner through
/// `points` (from `a` to `b`): the faces made, the first in `t`'s place.
fn fan(out: &mut Slit, t: usize, a: u32, b: u32, points: &[u32]) -> Vec<(usize, [u32; 3])> {
    let tri = out.mesh.triangles[t];
    let r = (0..3).find(|&r| tri[r] == a && tri[(r + 1) % 3] == b).expect("the face has the edge");
    let w = tri[(r + 2) % 3];
    let chain: Vec<u32> = std::iter::once(a).chain(points.iter().copied()).chain(std::iter::once(b)).collect();
    let parent = out.parent[t];
    let mut made = Vec::new();
    for (k, pair) in chain.windows(2).enumerate() {
        let face = [pair[0], pair[1], w];
        let index = if k == 0 {
            out.mesh.triangles[t] = face;
            t
        } else {
            out.mesh.triangles.push(face);
            out.cap.push(false);
            out.parent.push(parent);
            out.mesh.triangles.len() - 1
        };
        made.push((index, face));
    }
    made
}

/// `slit` with only the vertices its triangles use, in their order.
fn compacted(slit: Slit) -> Slit {
    let mut index = vec![u32::MAX; slit.mesh.vertices.len()];
    let mut out = empty_slit();
    for t in &slit.mesh.triangles {
        let tri = t.map(|v| {
            if index[v as usize] == u32::MAX {
                index[v as usize] = out.mesh.vertices.len() as u32;
                out.mesh.vertices.push(slit.mesh.vertices[v as usize]);
                out.origins.push(slit.origins[v as usize]);
                out.side.push(slit.side[v as usize]);
            }
            index[v as usize]
        });
        out.mesh.triangles.push(tri);
    }
    out.cap = slit.cap;
    out.parent = slit.parent;
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// A triangle by its corners (position bits, side, origin), whether a cap, and its parent.
    type Described = (Vec<([u32; 3], Side, SlitOrigin)>, bool, u32);

    /// Every triangle of `slit` by what its corners are (position, side, origin) and whether it
    /// is a cap face from which input triangle, starting at its least corner; sorted. Two slits
    /// with equal lists are the same surface whatever the numbering of their new points.
    fn described(slit: &Slit) -> Vec<Described> {
        let corner = |v: u32| {
            let v = v as usize;
            (slit.mesh.vertices[v].to_array().map(f32::to_bits), slit.side[v], slit.origins[v])
        };
        let key = |c: &([u32; 3], Side, SlitOrigin)| (c.0, format!("{:?}{:?}", c.1, c.2));
        let mut out: Vec<_> = (slit.mesh.triangles.iter().zip(&slit.cap).zip(&slit.parent))
            .map(|((t, &cap), &parent)| {
                let mut corners: Vec<_> = t.iter().map(|&v| corner(v)).collect();
                let least = (0..3).min_by_key(|&k| key(&corners[k])).unwrap();
                corners.rotate_left(least);
                (corners, cap, parent)
            })
            .collect();
        out.sort_by(|a, b| format!("{a:?}").cmp(&format!("{b:?}")));
        out
    }

    #[test]
    fn slitting_only_the_crossed_triangles_gives_the_whole_meshs_slit() {
        let sphere = TriMesh::uv_sphere(1.0, 24, 48);
        let torus = TriMesh::torus(1.0, 0.4, 32, 16);
        let cube = TriMesh::unit_cube();
        // A plane through no vertex, and one through the sphere's seam and the torus's outer
        // and inner rings (vertices exactly on it).
        let planes = [
            Plane::through(Vec3::new(0.013, 0.0, 0.021), Vec3::new(0.1, 0.2, 1.0).normalize()),
            Plane::through(Vec3::ZERO, Vec3::Z),
        ];
        for (mesh, plane) in [&sphere, &torus].into_iter().flat_map(|m| planes.iter().map(move |p| (m, p))) {
            let normal = plane.normal.as_dvec3();
            let edge = normal.any_orthonormal_vector();
            let along = normal.cross(edge);
            let origin = plane.normal.as_dvec3() * plane.offset as f64 - edge * 0.3 - along * 2.0;
            // A narrow blade part way in, and one through everything.
            for (length, reach) in [(0.6, 1.7), (4.0, 4.0)] {
                let window =
                    Window { origin: origin - edge * (length / 2.0 - 0.3), edge, along, length, v: (0.0, reach) };
                for mode in [Mode::Trusted, Mode::Open] {
                    let local = slit(mesh, plane, &window, mode).unwrap().expect("the window meets the mesh");
                    let whole = slit_whole(mesh, plane, &window, mode).unwrap().unwrap();
                    // The whole slit numbered as the input: the same triangles, corners and sides.
                    let distance: Vec<f64> = mesh.vertices.iter().map(|&v| plane.signed_distance(v)).collect();
                    let vertices: Vec<u32> = (0..mesh.vertices.len() as u32).collect();
                    let triangles: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
                    let whole = onto_input(whole, mesh, &distance, &vertices, &[], &triangles);
                    assert_eq!(local.mesh.vertices.len(), whole.mesh.vertices.len());
                    assert_eq!(described(&local), described(&whole), "{mode:?}, window {length} × {reach}");
                    // The input's vertices keep their numbers.
                    assert_eq!(local.mesh.vertices[..mesh.vertices.len()], mesh.vertices[..]);
                    if mode == Mode::Trusted {
                        check_closed(&local.mesh, "slit").unwrap();
                    }
                }
            }
        }
        // A plane along a face of the cube touches it: no slit either way.
        let top = Plane::through(Vec3::new(0.0, 0.0, 1.0), Vec3::Z);
        let window =
            Window { origin: DVec3::new(-1.0, -1.0, 1.0), edge: DVec3::X, along: DVec3::Y, length: 2.0, v: (0.0, 2.0) };
        assert!(slit_whole(&cube, &top, &window, Mode::Trusted).unwrap().is_none());
        assert!(slit(&cube, &top, &window, Mode::Trusted).unwrap().is_none());
    }
}
