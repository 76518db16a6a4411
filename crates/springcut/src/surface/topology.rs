//! How a mesh hangs together by vertex index: closedness and winding (the condition a split
//! needs and keeps) and connected components.

use crate::error::Error;
use crate::mesh::TriMesh;
use rustc_hash::FxHashMap as HashMap;

/// Checks, by vertex index (not position), that every edge is in exactly two triangles which run
/// it in opposite directions, that every index is in range and that no triangle repeats a corner.
/// A mesh with no triangles passes. `what` names the mesh in the error.
///
/// This is the closedness a split needs of its input and gives its outputs. It differs from
/// [`TriMesh::summary`], which welds by position first: a split's output keeps distinct vertices
/// at one position (the two sides' copies, and plane points on edges ending on the plane), so
/// splitting it again works by index.
pub fn check_closed(mesh: &TriMesh, what: &str) -> Result<(), Error> {
    let bad = |message: String| Err(Error::Mesh { mesh: what.to_string(), message });
    let n = mesh.vertices.len();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if tri.iter().any(|&i| i as usize >= n) {
            return bad(format!("triangle {t} uses vertex {tri:?}, but the mesh has {n} vertices"));
        }
        if tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0] {
            return bad(format!("triangle {t} {tri:?} repeats a corner; remove it (it encloses nothing)"));
        }
    }
    // The common case, fast: every directed edge once and its reverse too (sorted lists, no
    // hashing: a cut checks the whole surface at every blade step). Otherwise the first bad
    // edge is found below.
    let key = |a: u32, b: u32| (a as u64) << 32 | b as u64;
    let mut forward: Vec<u64> = Vec::with_capacity(mesh.triangles.len() * 3);
    let mut backward: Vec<u64> = Vec::with_capacity(mesh.triangles.len() * 3);
    for tri in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            forward.push(key(a, b));
            backward.push(key(b, a));
        }
    }
    forward.sort_unstable();
    backward.sort_unstable();
    if forward == backward && forward.windows(2).all(|w| w[0] != w[1]) {
        return Ok(());
    }
    // Per undirected edge: triangles using it, and how many run it lo → hi.
    let mut edges: HashMap<(u32, u32), (u32, u32)> =
        HashMap::with_capacity_and_hasher(mesh.triangles.len() * 3 / 2, Default::default());
    for tri in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let e = edges.entry((a.min(b), a.max(b))).or_default();
            e.0 += 1;
            e.1 += u32::from(a < b);
        }
    }
    // Report the first bad edge in triangle order, so the message does not depend on hashing.
    for tri in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let (count, forward) = edges[&(a.min(b), a.max(b))];
            if count < 2 {
                return bad(format!(
                    "is not closed: edge {a}–{b} is in {count} triangle (every edge must be in exactly two); \
                     weld it (TriMesh::welded) and fill its holes"
                ));
            }
            if count > 2 {
                return bad(format!(
                    "is not manifold: edge {a}–{b} is in {count} triangles (every edge must be in exactly two); \
                     separate the surfaces that meet there"
                ));
            }
            if forward != 1 {
                return bad(format!(
                    "is not consistently wound: both triangles on edge {a}–{b} run it the same way; \
                     flip the inward-facing ones so every triangle faces out"
                ));
            }
        }
    }
    Ok(())
}

/// The connected components of the mesh's triangles, two triangles joined when they share a
/// vertex index: each component as its triangles' indices in ascending order, the components in
/// the order of their first triangle.
pub fn components(mesh: &TriMesh) -> Vec<Vec<usize>> {
    // Union-find over vertices, halving paths.
    let mut parent: Vec<u32> = (0..mesh.vertices.len() as u32).collect();
    fn root(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            parent[i as usize] = parent[parent[i as usize] as usize];
            i = parent[i as usize];
        }
        i
    }
    for tri in &mesh.triangles {
        let r = root(&mut parent, tri[0]);
        for &i in &tri[1..] {
            let s = root(&mut parent, i);
            parent[s as usize] = r;
        }
    }
    // Each root's component, by vertex index (no hashing: this runs on every cut).
    let mut slot = vec![usize::MAX; mesh.vertices.len()];
    let mut out: Vec<Vec<usize>> = Vec::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let r = root(&mut parent, tri[0]) as usize;
        if slot[r] == usize::MAX {
            slot[r] = out.len();
            out.push(Vec::new());
        }
        out[slot[r]].push(t);
    }
    out
}
