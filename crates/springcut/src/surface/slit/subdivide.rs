//! The surface faces on a section edge the window's edge crosses, replaced by fans through
//! the crossing points, so the slit ends on the surface exactly where the blade's edge is.

use rustc_hash::FxHashMap as HashMap;

use super::Slit;

/// Replaces the face with directed edge `a` → `b` by a fan from its third corner through
/// `points` (ordered from `a` to `b`).
pub(super) fn subdivide(out: &mut Slit, faces: &mut HashMap<(u32, u32), usize>, a: u32, b: u32, points: &[u32]) {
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
pub(super) fn subdivide_sided(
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
