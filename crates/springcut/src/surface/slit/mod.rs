//! A cut as far as the blade went: a closed mesh slit along a plane inside a [`Window`] (the
//! rectangle of the plane the blade has swept), open there and whole elsewhere.
//!
//! **How.** The mesh is split by the whole plane ([`split_by_plane`](super::split_by_plane)),
//! then the two sides are joined again outside the window (`whole`): each cap face is clipped to
//! the window (Sutherland–Hodgman against its four edge lines, `clip`), the section's points
//! outside it are welded back to one vertex, and the surface triangles along the section are
//! subdivided where the window's edge crosses the section (`subdivide`), so the slit ends on the
//! surface exactly where the blade's edge is. Inside the
//! body the window's edge is the slit's tip: both caps share its vertices, so the slit is a
//! closed pocket open to the outside and every piece stays closed by index. A window that holds
//! the whole section gives the plain split.
//!
//! **Points on the window's edge.** A section point on it (within rounding) is on the slit's
//! tip or ends, where the slit is closed: one vertex for both sides. A window line through a
//! cap face's corner makes no point of its own there (it would be a zero-area face). Crossing
//! points are keyed by what they lie on (an input edge and a window line, or two window lines)
//! and computed from that alone, so neighbouring faces make the same vertex and the same
//! decisions.
//!
//! **Open meshes** ([`SplitMode::Open`]) have no caps: the split's triangles, the plane
//! points welded outside the window, and the section edges the window's edge crosses
//! subdivided at the crossing points, found here from the section's edges.
//!
//! **An edge that enters and leaves the window** between its ends (a blade narrower than a
//! triangle, or a window corner cutting one off) gets a vertex in the middle of its part inside,
//! one copy per side, so the slit's two lips along it are two edges.

mod clip;
mod subdivide;
mod whole;
mod window;

pub use window::Window;

use super::plane::Plane;
use super::split::{CAP, Class, SplitMode, tolerance};
use super::topology::check_closed;
use crate::error::Error;
use crate::mesh::TriMesh;
use whole::slit_whole;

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
    /// Where the slit decided each of `base`'s vertices' side: its position when the blade
    /// first reached a triangle of it (`None` for one not reached yet, which is decided where
    /// it is at the next step). The body moves between steps; the part already cut keeps its
    /// decisions, so the slit behind the blade does not change. `None` as a whole (a snapshot
    /// of format 5 or older): every vertex decided where it is.
    pub decided: Option<Vec<Option<glam::Vec3>>>,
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

/// A mesh slit inside a window ([`slit_by_plane`]: closed and outward-wound by index for a
/// closed [`SplitMode`], as its input; as closed as its input was for an open one).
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

/// Slits `mesh` along `plane` inside `window`; `None` when the plane misses the mesh or the
/// window holds none of its section.
///
/// A closed `mode` ([`SplitMode::Closed`], checked here, or [`SplitMode::KnownClosed`], checked
/// before) takes a closed mesh outward-wound by index, as [`split_by_plane`](super::split_by_plane)
/// does, and gives one closed and outward-wound by index. [`SplitMode::Open`] takes a mesh that
/// need not be closed (an open source mesh): the triangles the window's part of the plane
/// crosses are split on it and the two sides' copies of the points on it kept apart, with no cap
/// faces (there is no inside to close); outside the window the sides are joined as for a closed
/// one, and the output is as closed as its input was.
///
/// Only the triangles the plane crosses or touches are slit (`slit_whole` of them; the rest
/// of the mesh keeps its triangles), and the output numbers the input's vertices as the input
/// does, the new points after them (`onto_input`). The touching ones (a corner exactly on the
/// plane) come along so that a component lying in the plane is seen whole and left out as the
/// whole split leaves it. Which vertices are on the plane is decided with the whole mesh's
/// tolerance (`split::tolerance`), so the part slit decides as the whole split would. An input
/// that is not finite is slit whole (for its error).
pub fn slit_by_plane(mesh: &TriMesh, plane: &Plane, window: &Window, mode: SplitMode) -> Result<Option<Slit>, Error> {
    let distance: Vec<f64> = mesh.vertices.iter().map(|&v| plane.signed_distance(v)).collect();
    let tolerance = tolerance(mesh);
    let whole = || -> Result<Option<Slit>, Error> {
        let vertices: Vec<u32> = (0..mesh.vertices.len() as u32).collect();
        let triangles: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
        let slit = slit_whole(mesh, plane, window, mode, tolerance)?;
        Ok(slit.map(|s| onto_input(s, mesh, &distance, &vertices, &[], &triangles)))
    };
    if plane.check().is_err()
        || mesh.triangles.is_empty()
        || distance.iter().any(|&d| !d.is_finite())
        || mesh.triangles.iter().flatten().any(|&v| v as usize >= mesh.vertices.len())
    {
        return whole(); // its errors
    }
    if mode == SplitMode::Closed {
        check_closed(mesh, "surface")?;
    }
    let (crossing, kept) = near_plane(mesh, &distance, tolerance);
    if crossing.is_empty() {
        return Ok(None); // the plane misses it (or passes between its components)
    }
    let (near, to_input) = only(mesh, &crossing);
    // The crossed triangles close the same section loops the whole mesh has; a component in the
    // plane has all its triangles here.
    let mode = if mode == SplitMode::Open { SplitMode::Open } else { SplitMode::KnownClosed };
    let slit = slit_whole(&near, plane, window, mode, tolerance)?;
    Ok(slit.map(|s| onto_input(s, mesh, &distance, &to_input, &kept, &crossing)))
}

/// `mesh`'s triangles the plane crosses or touches (by the signed `distance` of each vertex and
/// the split's `tolerance`), and the others.
fn near_plane(mesh: &TriMesh, distance: &[f64], tolerance: f64) -> (Vec<u32>, Vec<u32>) {
    let class = |v: u32| Class::of(distance[v as usize], tolerance);
    (0..mesh.triangles.len() as u32).partition(|&t| {
        let c = mesh.triangles[t as usize].map(class);
        c.contains(&Class::On) || (c.contains(&Class::Below) && c.contains(&Class::Above))
    })
}

/// `mesh`'s triangles `triangles` on their own, vertices numbered in first use, and per vertex
/// its number in `mesh`.
fn only(mesh: &TriMesh, triangles: &[u32]) -> (TriMesh, Vec<u32>) {
    let mut local_of = vec![u32::MAX; mesh.vertices.len()];
    let mut to_input = Vec::new();
    let mut near = TriMesh { vertices: Vec::new(), triangles: Vec::with_capacity(triangles.len()) };
    for &t in triangles {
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
    (near, to_input)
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

/// A slit with nothing in it.
fn empty_slit() -> Slit {
    Slit {
        mesh: TriMesh { vertices: Vec::new(), triangles: Vec::new() },
        origins: Vec::new(),
        side: Vec::new(),
        cap: Vec::new(),
        parent: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DVec3, Vec3};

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
                for mode in [SplitMode::KnownClosed, SplitMode::Open] {
                    let local = slit_by_plane(mesh, plane, &window, mode).unwrap().expect("the window meets the mesh");
                    let whole = slit_whole(mesh, plane, &window, mode, tolerance(mesh)).unwrap().unwrap();
                    // The whole slit numbered as the input: the same triangles, corners and sides.
                    let distance: Vec<f64> = mesh.vertices.iter().map(|&v| plane.signed_distance(v)).collect();
                    let vertices: Vec<u32> = (0..mesh.vertices.len() as u32).collect();
                    let triangles: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
                    let whole = onto_input(whole, mesh, &distance, &vertices, &[], &triangles);
                    assert_eq!(local.mesh.vertices.len(), whole.mesh.vertices.len());
                    assert_eq!(described(&local), described(&whole), "{mode:?}, window {length} × {reach}");
                    // The input's vertices keep their numbers.
                    assert_eq!(local.mesh.vertices[..mesh.vertices.len()], mesh.vertices[..]);
                    if mode == SplitMode::KnownClosed {
                        check_closed(&local.mesh, "slit").unwrap();
                    }
                }
            }
        }
        // A plane along a face of the cube touches it: no slit either way.
        let top = Plane::through(Vec3::new(0.0, 0.0, 1.0), Vec3::Z);
        let window =
            Window { origin: DVec3::new(-1.0, -1.0, 1.0), edge: DVec3::X, along: DVec3::Y, length: 2.0, v: (0.0, 2.0) };
        assert!(slit_whole(&cube, &top, &window, SplitMode::KnownClosed, tolerance(&cube)).unwrap().is_none());
        assert!(slit_by_plane(&cube, &top, &window, SplitMode::KnownClosed).unwrap().is_none());
    }
}
