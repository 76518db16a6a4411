//! The slit of a whole mesh, in steps: split it by the whole plane, join the two sides again
//! outside the window, make the caps' faces clipped to the window (or, for an open mesh, the
//! points where the window's edge crosses the section), subdivide the surface faces on the
//! section edges the window's edge crosses, and keep only the vertices used.

use glam::DVec3;
use rustc_hash::FxHashMap as HashMap;

use super::clip::{self, Point, clip};
use super::subdivide::{subdivide, subdivide_sided};
use super::{Side, Slit, SlitOrigin, Window, empty_slit};
use crate::error::Error;
use crate::mesh::TriMesh;
use crate::surface::plane::Plane;
use crate::surface::split::{CAP, SidedMesh, SplitMode, VertexOrigin, split_within};

/// A point on an edge of the below side: where along it (from its lower-numbered end), and its
/// vertex on each side.
type EdgePoint = (f64, [u32; 2]);

/// Per edge of the below side (lower index first), the points made on it.
type EdgePoints = HashMap<(u32, u32), Vec<EdgePoint>>;

/// The slit of the whole mesh, every triangle split and every vertex renumbered.
pub(super) fn slit_whole(
    mesh: &TriMesh,
    plane: &Plane,
    window: &Window,
    mode: SplitMode,
    tolerance: f64,
) -> Result<Option<Slit>, Error> {
    let split = split_within(mesh, plane, mode, tolerance)?;
    if split.below.is_empty() || split.above.is_empty() {
        return Ok(None);
    }
    let sides = Sides::new(&split.below, &split.above, window);
    // The caps' faces clipped to the window (polygons of at least three points).
    let caps: Vec<[u32; 3]> =
        (sides.below.mesh.triangles.iter().zip(&sides.below.cap)).filter(|(_, c)| **c).map(|(t, _)| *t).collect();
    let polygons: Vec<(usize, Vec<Point>)> = (caps.iter().enumerate())
        .map(|(k, tri)| (k, clip(tri, window, &|p| sides.point_position(p))))
        .filter(|(_, polygon)| polygon.len() >= 3)
        .collect();
    let open = mode == SplitMode::Open;
    if !open && polygons.is_empty() {
        return Ok(None);
    }
    let mut joined = Joined::outside_window(&sides);
    let mut on_edge = joined.cap_faces(&sides, &caps, &polygons);
    if open {
        joined.section_crossings(&sides, &mut on_edge);
        if !sides.inside.contains(&true) && on_edge.is_empty() {
            return Ok(None);
        }
    }
    joined.subdivide_section(&sides, &caps, on_edge, open);
    Ok(Some(compacted(joined.out)))
}

/// What a split's point on the plane lies on: the input edge it crosses, or `(v, v)` for input
/// vertex v on the plane; `None` for a vertex off the plane.
fn key(o: &VertexOrigin) -> Option<(u32, u32)> {
    match *o {
        VertexOrigin::Edge { a, b, .. } => Some((a, b)),
        VertexOrigin::OnPlane(v) => Some((v, v)),
        VertexOrigin::Source(_) => None,
    }
}

/// A split's vertex origin as a slit's new point's (an input vertex on the plane: a point at
/// it, as the slit's other side's copy of it is).
fn near(o: &VertexOrigin) -> SlitOrigin {
    match *o {
        VertexOrigin::Source(i) => SlitOrigin::Source(i),
        VertexOrigin::OnPlane(v) => SlitOrigin::Near([v, v]),
        VertexOrigin::Edge { a, b, .. } => SlitOrigin::Near([a, b]),
    }
}

/// A split's vertex origin as the slit's vertex that stays the input's: an input vertex on the
/// plane is the input's own (below's copy of it, or above's where below has none).
fn kept(o: &VertexOrigin) -> SlitOrigin {
    match *o {
        VertexOrigin::OnPlane(v) => SlitOrigin::Source(v),
        _ => near(o),
    }
}

/// The split's two sides as the slit sees them: which of below's plane points the window holds,
/// and each side's plane points by the input edge they lie on.
struct Sides<'a> {
    below: &'a SidedMesh,
    above: &'a SidedMesh,
    window: &'a Window,
    /// Per below vertex: whether it is a plane point inside the window.
    inside: Vec<bool>,
    above_of: HashMap<(u32, u32), u32>,
    below_of: HashMap<(u32, u32), u32>,
    /// Per cap face of below, in order: above's mirror of it, its corners in the order of
    /// below's (`None` if the sides' caps are not in lockstep).
    mirrors: Option<Vec<[u32; 3]>>,
}

impl<'a> Sides<'a> {
    fn new(below: &'a SidedMesh, above: &'a SidedMesh, window: &'a Window) -> Self {
        // The first vertex on each key: a side unpinched along an edge has a second copy of
        // the edge's points (`split::unpinch`), after every other vertex.
        let by_edge = |side: &SidedMesh| -> HashMap<(u32, u32), u32> {
            let mut out = HashMap::default();
            for (v, o) in (0u32..).zip(&side.origins) {
                if let Some(k) = key(o) {
                    out.entry(k).or_insert(v);
                }
            }
            out
        };
        let mut sides = Sides {
            below,
            above,
            window,
            inside: Vec::new(),
            above_of: by_edge(above),
            below_of: by_edge(below),
            mirrors: mirrors(below, above),
        };
        // Strictly inside: a plane point on the window's edge (within the clip's rounding) is on
        // the slit's tip or ends, where the slit is closed, so one vertex for both sides.
        let tolerance = clip::tolerance(window);
        sides.inside = (0..below.mesh.vertices.len() as u32)
            .map(|v| {
                key(&below.origins[v as usize]).is_some()
                    && window.lines(sides.position(v)).iter().all(|&s| s > tolerance)
            })
            .collect();
        sides
    }

    /// Below vertex `v`'s position.
    fn position(&self, v: u32) -> DVec3 {
        self.below.mesh.vertices[v as usize].as_dvec3()
    }

    /// Where point `p` of a clipped cap is.
    fn point_position(&self, p: Point) -> DVec3 {
        let window = self.window;
        match p {
            Point::Input(v) => self.position(v),
            Point::OnEdge(lo, hi, k) => {
                let (a, b) = (self.position(lo), self.position(hi));
                let (sa, sb) = (window.lines(a)[k as usize], window.lines(b)[k as usize]);
                let t = if sa == sb { 0.5 } else { (sa / (sa - sb)).clamp(0.0, 1.0) };
                a + (b - a) * t
            }
            Point::Corner(k, m) => window.corner(k, m),
            Point::Mid(lo, hi) => {
                let (a, b) = (self.position(lo), self.position(hi));
                let (t0, t1) = window.span(a, b);
                a + (b - a) * ((t0 + t1) / 2.0)
            }
        }
    }

    /// The origin of a point on the below side's section edge lo–hi.
    fn on_section(&self, lo: u32, hi: u32) -> SlitOrigin {
        match (key(&self.below.origins[lo as usize]), key(&self.below.origins[hi as usize])) {
            (Some((a, b)), Some((c, d))) => SlitOrigin::OnSection([[a, b], [c, d]]),
            _ => near(&self.below.origins[lo as usize]),
        }
    }
}

/// Per cap face of `below`, in order, the corners of `above`'s mirror of it in the order of
/// below's. The split makes the two caps in lockstep, above's the reverse of below's (`split`):
/// where a side is unpinched, its copy of a plane point differs from face to face, so above's
/// corner of a cap face is found from its own face, not from the point (checked here; `None`
/// if the caps do not pair up point by point).
fn mirrors(below: &SidedMesh, above: &SidedMesh) -> Option<Vec<[u32; 3]>> {
    let caps = |side: &'_ SidedMesh| -> Vec<[u32; 3]> {
        (side.mesh.triangles.iter().zip(&side.cap)).filter(|(_, c)| **c).map(|(t, _)| *t).collect()
    };
    let (lower, upper) = (caps(below), caps(above));
    if lower.len() != upper.len() {
        return None;
    }
    (lower.iter().zip(&upper))
        .map(|(b, a)| {
            let mirror = [a[0], a[2], a[1]];
            let same = (0..3).all(|r| {
                let k = key(&below.origins[b[r] as usize]);
                k.is_some() && k == key(&above.origins[mirror[r] as usize])
            });
            same.then_some(mirror)
        })
        .collect()
}

/// The slit being built, with where each side's vertices went in it.
struct Joined {
    out: Slit,
    copies: Copies,
    /// Per vertex of `out` made from the sides: whether it is on the plane (every one made
    /// after them is).
    on_plane: Vec<bool>,
}

/// Where each side's vertices are in the slit being built.
struct Copies {
    below_out: Vec<u32>,
    above_out: Vec<u32>,
}

impl Copies {
    /// Below vertex `v`'s copy on the above side: above's own where it has one.
    fn up(&self, sides: &Sides, v: u32) -> u32 {
        key(&sides.below.origins[v as usize])
            .and_then(|k| sides.above_of.get(&k))
            .map_or(self.below_out[v as usize], |&a| self.above_out[a as usize])
    }

    /// Below vertex `v`, a corner of cap face `k` (`caps[k]`), on the above side: the corner of
    /// above's mirror face, so that a side unpinched along an edge keeps each wedge's copy.
    fn up_in(&self, sides: &Sides, caps: &[[u32; 3]], k: usize, v: u32) -> u32 {
        let r = caps[k].iter().position(|&c| c == v);
        match (&sides.mirrors, r) {
            (Some(mirrors), Some(r)) => self.above_out[mirrors[k][r] as usize],
            _ => self.up(sides, v),
        }
    }
}

/// Adds a vertex to `out`; its index.
fn push(out: &mut Slit, p: glam::Vec3, origin: SlitOrigin, side: Side) -> u32 {
    out.mesh.vertices.push(p);
    out.origins.push(origin);
    out.side.push(side);
    out.mesh.vertices.len() as u32 - 1
}

impl Joined {
    /// Below's vertices, then above's except the plane points outside the window (welded to
    /// below's copy); both sides' surface triangles, below's first.
    fn outside_window(sides: &Sides) -> Joined {
        let (below, above) = (sides.below, sides.above);
        let mut out = Slit { mesh: TriMesh { vertices: Vec::new(), triangles: Vec::new() }, ..empty_slit() };
        let mut below_out: Vec<u32> = Vec::with_capacity(below.mesh.vertices.len());
        for v in 0..below.mesh.vertices.len() {
            let origin = &below.origins[v];
            let first = key(origin).map(|k| sides.below_of[&k] as usize).filter(|&f| f != v);
            let vertex = match first {
                // A pinched side's second copy of a plane point: its own vertex inside the
                // window (where the two wedges are apart), the first copy's outside it.
                Some(_) if sides.inside[v] => push(&mut out, below.mesh.vertices[v], near(origin), Side::Below),
                Some(f) => below_out[f],
                None => {
                    let side = if key(origin).is_some() && !sides.inside[v] { Side::Both } else { Side::Below };
                    push(&mut out, below.mesh.vertices[v], kept(origin), side)
                }
            };
            below_out.push(vertex);
        }
        let above_out: Vec<u32> = (0..above.mesh.vertices.len())
            .map(|v| {
                let origin = &above.origins[v];
                match key(origin).and_then(|k| sides.below_of.get(&k)) {
                    Some(&b) if !sides.inside[b as usize] => below_out[b as usize],
                    Some(_) => push(&mut out, above.mesh.vertices[v], near(origin), Side::Above),
                    None => push(&mut out, above.mesh.vertices[v], kept(origin), Side::Above),
                }
            })
            .collect();
        let on_plane: Vec<bool> = (below.origins.iter().map(key))
            .chain(
                above
                    .origins
                    .iter()
                    .zip(&above_out)
                    .filter(|&(_, &o)| o as usize >= below_out.len())
                    .map(|(o, _)| key(o)),
            )
            .map(|k| k.is_some())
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
        Joined { out, copies: Copies { below_out, above_out }, on_plane }
    }

    /// The caps: below's as it faces, above's reversed on its own copies of the plane points
    /// inside the window; the points the clip made are shared (but for a `Mid`, one per side).
    /// The points made on each edge of the below side, with where along it.
    fn cap_faces(&mut self, sides: &Sides, caps: &[[u32; 3]], polygons: &[(usize, Vec<Point>)]) -> EdgePoints {
        let (out, copies) = (&mut self.out, &self.copies);
        let mut made: HashMap<Point, [u32; 2]> = HashMap::default();
        let mut on_edge = EdgePoints::default();
        for &(k, ref polygon) in polygons {
            let first = caps[k][0];
            let mut ids: Vec<[u32; 2]> = polygon
                .iter()
                .map(|&p| match p {
                    Point::Input(v) => [copies.below_out[v as usize], copies.up_in(sides, caps, k, v)],
                    _ => *made.entry(p).or_insert_with(|| {
                        let x = sides.point_position(p);
                        let origin = match p {
                            Point::OnEdge(lo, hi, _) | Point::Mid(lo, hi) => sides.on_section(lo, hi),
                            _ => match near(&sides.below.origins[first as usize]) {
                                SlitOrigin::Near(pair) => SlitOrigin::Corner(pair),
                                other => other,
                            },
                        };
                        let ids = match p {
                            Point::Mid(..) => {
                                [Side::Below, Side::Above].map(|side| push(out, x.as_vec3(), origin, side))
                            }
                            _ => [push(out, x.as_vec3(), origin, Side::Both); 2],
                        };
                        if let Point::OnEdge(lo, hi, _) | Point::Mid(lo, hi) = p {
                            let (a, b) = (sides.position(lo), sides.position(hi));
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
        on_edge
    }

    /// An open mesh has no caps to clip: the points where the window's edge crosses the
    /// section's edges (below's edges between two plane points) are made here, and an edge that
    /// enters and leaves the window between its ends gets a vertex per side in its part inside.
    fn section_crossings(&mut self, sides: &Sides, on_edge: &mut EdgePoints) {
        let (below, window) = (sides.below, sides.window);
        let scale = 1e-9 * (window.length + (window.v.1 - window.v.0));
        let mut edges: Vec<(u32, u32)> = (below.mesh.triangles.iter())
            .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
            .filter(|&(a, b)| key(&below.origins[a as usize]).is_some() && key(&below.origins[b as usize]).is_some())
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        edges.sort_unstable();
        edges.dedup();
        for (lo, hi) in edges {
            let (a, b) = (sides.position(lo), sides.position(hi));
            let origin = sides.on_section(lo, hi);
            let mut crossings = 0;
            for k in 0..4u8 {
                let (sa, sb) = (window.lines(a)[k as usize], window.lines(b)[k as usize]);
                if (sa < 0.0) == (sb < 0.0) {
                    continue;
                }
                let x = sides.point_position(Point::OnEdge(lo, hi, k));
                let lines = window.lines(x);
                if (0..4).any(|m| m != k as usize && lines[m] < -scale) {
                    continue; // crosses the line outside the window
                }
                let id = push(&mut self.out, x.as_vec3(), origin, Side::Both);
                on_edge.entry((lo, hi)).or_default().push(((x - a).dot(b - a), [id; 2]));
                crossings += 1;
            }
            if crossings == 2 {
                // In and out between its ends: the part inside gets a vertex per side.
                let x = sides.point_position(Point::Mid(lo, hi));
                let ids = [Side::Below, Side::Above].map(|side| push(&mut self.out, x.as_vec3(), origin, side));
                on_edge.entry((lo, hi)).or_default().push(((x - a).dot(b - a), ids));
            }
        }
    }

    /// The section's edges the window's edge crosses: the surface faces on them take the
    /// crossing points `on_edge`, below's face and above's each in its own direction.
    fn subdivide_section(&mut self, sides: &Sides, caps: &[[u32; 3]], on_edge: EdgePoints, open: bool) {
        let (out, copies) = (&mut self.out, &self.copies);
        // Each directed edge of the cap, with the cap face that runs it.
        let cap_edges: HashMap<(u32, u32), usize> =
            (caps.iter().enumerate()).flat_map(|(f, t)| (0..3).map(move |k| ((t[k], t[(k + 1) % 3]), f))).collect();
        // Only faces with two corners on the plane can hold a section edge.
        let on_plane: Vec<bool> =
            (0..out.mesh.vertices.len()).map(|v| self.on_plane.get(v).copied().unwrap_or(true)).collect();
        let mut faces: HashMap<(u32, u32), usize> = HashMap::default();
        // An open mesh's by undirected edge and side (below's triangles come first): it need not
        // be consistently wound, so both sides' faces on an edge outside the window may run it
        // the same way.
        let mut sided: HashMap<((u32, u32), bool), usize> = HashMap::default();
        let below_faces = sides.below.mesh.triangles.len();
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
        let (below_out, up) = (&copies.below_out, |v: u32| copies.up(sides, v));
        // In edge order, so the output does not depend on hashing (a snapshot holds it).
        let mut on_edge: Vec<_> = on_edge.into_iter().collect();
        on_edge.sort_unstable_by_key(|(edge, _)| *edge);
        for ((lo, hi), mut points) in on_edge {
            if open {
                // Each side's face on the edge, whichever way it runs it (an open mesh need not
                // be consistently wound).
                points.sort_by(|a, b| a.0.total_cmp(&b.0)); // from lo to hi
                let [below_ids, above_ids] = [0, 1].map(|side| points.iter().map(|p| p.1[side]).collect::<Vec<u32>>());
                subdivide_sided(out, &mut sided, true, below_out[lo as usize], below_out[hi as usize], &below_ids);
                subdivide_sided(out, &mut sided, false, up(lo), up(hi), &above_ids);
                continue;
            }
            // The cap runs each section edge opposite to the surface face on it.
            let (i, j, face) = match (cap_edges.get(&(lo, hi)), cap_edges.get(&(hi, lo))) {
                (Some(&f), None) => (lo, hi, f),
                (None, Some(&f)) => (hi, lo, f),
                _ => continue, // an edge inside the cap, not on the section's boundary
            };
            points.sort_by(|a, b| a.0.total_cmp(&b.0)); // from lo to hi
            if i != lo {
                points.reverse(); // now from i to j
            }
            // Below's face runs j → i, above's i → j.
            let reversed: Vec<u32> = points.iter().rev().map(|p| p.1[0]).collect();
            let ids: Vec<u32> = points.iter().map(|p| p.1[1]).collect();
            subdivide(out, &mut faces, below_out[j as usize], below_out[i as usize], &reversed);
            let up_in = |v: u32| copies.up_in(sides, caps, face, v);
            subdivide(out, &mut faces, up_in(i), up_in(j), &ids);
        }
    }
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
