//! Cutting a closed, outward-wound triangle mesh by a plane into two closed sides, each capped
//! by the plane's section of the solid.
//!
//! **Which side a vertex is on.** A vertex is below when `plane.signed_distance(v) < 0` and
//! above otherwise: a vertex exactly on the plane counts as above, as if the plane were moved
//! down by an infinitesimal. No triangle is then ambiguous, and the sides are what that moved
//! plane would cut, so both stay closed by index. The price is zero-area triangles where the
//! plane passes through vertices: an edge from a below vertex to one on the plane is cut at
//! t = 1, so its plane point sits on that vertex, and the above side keeps the vertex with a
//! zero-area sliver joining it to the plane point. Volumes and areas are unaffected. A
//! component of the above side with every vertex on the plane (the plane touching the mesh at a
//! vertex, an edge or a face lying in the plane) encloses nothing and is left out.
//!
//! **Provenance.** Every output vertex says where it came from in *this split's* input:
//! [`VertexOrigin::Source`] an input vertex, [`VertexOrigin::Edge`] the point on an input edge
//! where the plane crosses it. Splitting an output again (a second, crossing cut, or a cut of one
//! piece) gives provenance in terms of that output's vertices; compose the two to reach the
//! first input.

use super::cap;
use super::plane::Plane;
use super::topology::{check_closed, components};
use crate::error::Error;
use crate::mesh::TriMesh;
use glam::DVec3;
use rustc_hash::FxHashMap as HashMap;

/// Where a vertex of a split's output comes from, in the split's input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VertexOrigin {
    /// Input vertex `0`, unmoved.
    Source(u32),
    /// The point `a + t·(b − a)` on input edge a → b where the plane crosses it: `a` is the
    /// edge's below end, `b` its above end, `t` in (0, 1] (exactly 1 when `b` is on the plane).
    /// Every cap vertex is one; each side has its own copy.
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
    /// Where `normal · x ≥ offset`; its cap faces against the plane's normal.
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
    let below: Vec<bool> = distance.iter().map(|&d| d < 0.0).collect();
    let any_below = (0..below.len()).any(|v| used[v] && below[v]);
    let any_above = (0..below.len()).any(|v| used[v] && !below[v]);
    if !any_below {
        return Ok(Split { below: SidedMesh::empty(), above: SidedMesh::whole(mesh) });
    }
    if !any_above {
        return Ok(Split { below: SidedMesh::whole(mesh), above: SidedMesh::empty() });
    }

    let mut sides = [SidedMesh::empty(), SidedMesh::empty()]; // [below, above]
    let side_of = |v: u32| usize::from(!below[v as usize]);
    // Each input vertex's index on its side, the vertices first in input order.
    let mut source = vec![u32::MAX; mesh.vertices.len()];
    for v in 0..mesh.vertices.len() {
        if used[v] {
            let side = &mut sides[side_of(v as u32)];
            source[v] = side.mesh.vertices.len() as u32;
            side.mesh.vertices.push(mesh.vertices[v]);
            side.origins.push(VertexOrigin::Source(v as u32));
        }
    }
    // Plane points, one per crossed edge (keyed by its below end, above end), with their index
    // on each side and their position in f64 for the cap's triangulation.
    let mut point_of: HashMap<(u32, u32), u32> = HashMap::default();
    let mut on_side: Vec<[u32; 2]> = Vec::new();
    let mut positions: Vec<DVec3> = Vec::new();
    let mut point = |sides: &mut [SidedMesh; 2], x: u32, y: u32| -> u32 {
        let (a, b) = if below[x as usize] { (x, y) } else { (y, x) };
        *point_of.entry((a, b)).or_insert_with(|| {
            let (da, db) = (distance[a as usize], distance[b as usize]);
            let t = da / (da - db); // da < 0 ≤ db, so t in (0, 1]
            let (pa, pb) = (mesh.vertices[a as usize].as_dvec3(), mesh.vertices[b as usize].as_dvec3());
            let p = if t == 1.0 { pb } else { pa + (pb - pa) * t };
            let origin = VertexOrigin::Edge { a, b, t: t as f32 };
            let index = sides.each_mut().map(|side| {
                side.mesh.vertices.push(p.as_vec3());
                side.origins.push(origin);
                side.mesh.vertices.len() as u32 - 1
            });
            on_side.push(index);
            positions.push(p.as_vec3().as_dvec3());
            on_side.len() as u32 - 1
        })
    };
    // Per plane point, the next one along the cap's boundary, run the way the below side's cap
    // runs it (the reverse of the below side's cut edge).
    let mut next: HashMap<u32, u32> = HashMap::default();
    let mut pending: Vec<(usize, u32, [Corner; 3])> = Vec::new();
    for (parent, tri) in (0u32..).zip(&mesh.triangles) {
        let count = tri.iter().filter(|&&i| below[i as usize]).count();
        if count == 0 || count == 3 {
            let side = side_of(tri[0]);
            sides[side].mesh.triangles.push(tri.map(|i| source[i as usize]));
            sides[side].cap.push(false);
            sides[side].parent.push(parent);
            continue;
        }
        // The corner alone on its side first (keeps the winding), then v, w.
        let k = (0..3)
            .find(|&k| {
                below[tri[k] as usize] != below[tri[(k + 1) % 3] as usize]
                    && below[tri[k] as usize] != below[tri[(k + 2) % 3] as usize]
            })
            .unwrap();
        let (lone, v, w) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
        let (p_lv, p_wl) = (point(&mut sides, lone, v), point(&mut sides, w, lone));
        let (lone_side, other) = (side_of(lone), 1 - side_of(lone));
        pending.push((lone_side, parent, [Corner::Source(lone), Corner::Point(p_lv), Corner::Point(p_wl)]));
        pending.push((other, parent, [Corner::Point(p_lv), Corner::Source(v), Corner::Source(w)]));
        pending.push((other, parent, [Corner::Point(p_lv), Corner::Source(w), Corner::Point(p_wl)]));
        // An edge run below → above ends the cap's edge, one run above → below starts it.
        if lone_side == 0 {
            next.insert(p_wl, p_lv);
        } else {
            next.insert(p_lv, p_wl);
        }
    }
    for (side, parent, corners) in pending {
        let tri = corners.map(|c| match c {
            Corner::Source(i) => source[i as usize],
            Corner::Point(p) => on_side[p as usize][side],
        });
        sides[side].mesh.triangles.push(tri);
        sides[side].cap.push(false);
        sides[side].parent.push(parent);
    }

    if mode == SplitMode::Open {
        let [below, above] = sides;
        return Ok(Split { below, above });
    }
    // The loops, each followed from its lowest-numbered point.
    let mut loops = Vec::new();
    let mut seen = vec![false; on_side.len()];
    for start in 0..on_side.len() as u32 {
        if seen[start as usize] {
            continue;
        }
        let mut l = Vec::new();
        let mut p = start;
        while !seen[p as usize] {
            seen[p as usize] = true;
            l.push(p);
            p = next[&p];
        }
        loops.push(l);
    }
    for tri in cap::triangulate(&loops, &positions, plane.normal.as_dvec3())? {
        let [below_side, above_side] = &mut sides;
        below_side.mesh.triangles.push(tri.map(|p| on_side[p as usize][0]));
        below_side.cap.push(true);
        below_side.parent.push(CAP);
        above_side.mesh.triangles.push([tri[0], tri[2], tri[1]].map(|p| on_side[p as usize][1]));
        above_side.cap.push(true);
        above_side.parent.push(CAP);
    }

    let [below_side, above_side] = sides;
    let flat = |side: &SidedMesh, triangles: &[usize]| {
        triangles.iter().all(|&t| {
            side.mesh.triangles[t].iter().all(|&i| match side.origins[i as usize] {
                VertexOrigin::Source(v) => distance[v as usize] == 0.0,
                VertexOrigin::Edge { .. } => true,
            })
        })
    };
    Ok(Split { below: without_flat(below_side, flat), above: without_flat(above_side, flat) })
}

/// A triangle corner before the sides' numbering: an input vertex or a plane point.
#[derive(Clone, Copy)]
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
