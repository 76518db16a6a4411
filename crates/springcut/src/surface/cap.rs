//! The cap: the plane's section of the solid, bounded by the section's directed edges,
//! triangulated in the plane's 2-D coordinates.
//!
//! The cap must close the side it belongs to *by index*: every section edge in exactly one cap
//! triangle, run its way, and every other cap edge in two opposite ones. First a constrained
//! Delaunay triangulation (spade's, on exact predicates) of the section's points with its edges
//! as constraints; its faces left of each section edge, and those reached from them without
//! crossing one, are the cap. No cap triangle then has zero area, and points on a straight run
//! of the section (a square face crossed by the plane) are corners like any other. Where that
//! fails (two points at one position, a section edge through another point or crossing another:
//! a section that touches or crosses itself by rounding), the section's loops go to earcut
//! (Mapbox's ear clipping with hole bridging, the georust port), whose skipped points are put
//! back as zero-area fans, and, where that does not close them either, to a fan per loop, which
//! still closes the side and encloses the right volume (a planar cap's signed area is the loops'
//! area whatever the fan), though its triangles may overlap.

use crate::error::Error;
use glam::{DVec2, DVec3};
use rustc_hash::FxHashMap as HashMap;
use spade::handles::{FixedDirectedEdgeHandle, FixedFaceHandle, FixedVertexHandle, InnerTag};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

/// Triangles covering the region the section's directed `edges` (between indices into `points`)
/// bound on their left seen from `normal`, each facing `normal` and running the edges their way.
pub(super) fn triangulate(edges: &[(u32, u32)], points: &[DVec3], normal: DVec3) -> Result<Vec<[u32; 3]>, Error> {
    if edges.is_empty() {
        return Ok(Vec::new());
    }
    let u = normal.any_orthonormal_vector();
    let v = normal.cross(u);
    let flat: Vec<DVec2> = points.iter().map(|p| DVec2::new(p.dot(u), p.dot(v))).collect();
    let triangles = match delaunay(edges, &flat).filter(|t| closes(t, edges)) {
        Some(triangles) => triangles,
        None => triangulate_loops(&loops(edges), &flat)?,
    };
    Ok(without_flat_ears(triangles, &flat))
}

/// `triangles` with each flat one (its corners collinear within a millionth of the cap's size,
/// so its normal is rounding noise once the body moves) replaced where a flip of its longest
/// edge makes two that are not: three points in a row along the section (the plane just missing
/// a vertex, its edges crossing close round it) make such an ear, which the Delaunay criterion
/// prefers to two long needles. The flip keeps the cap closed by index; a flat triangle on a
/// section edge (its longest edge a constraint) stays.
fn without_flat_ears(mut triangles: Vec<[u32; 3]>, flat: &[DVec2]) -> Vec<[u32; 3]> {
    let at = |i: u32| flat[i as usize];
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for &i in triangles.iter().flatten() {
        (lo, hi) = (lo.min(at(i)), hi.max(at(i)));
    }
    let threshold = 1e-6 * (hi - lo).length();
    // The least height of a triangle (twice its area over its longest edge), signed by its turn.
    let height = |t: &[u32; 3]| {
        let [a, b, c] = t.map(at);
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        if longest > 0.0 { (b - a).perp_dot(c - a) / longest } else { 0.0 }
    };
    if !triangles.iter().any(|t| height(t) < threshold) {
        return triangles;
    }
    let mut by_edge: HashMap<(u32, u32), usize> = HashMap::default();
    for (n, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            by_edge.insert((t[k], t[(k + 1) % 3]), n);
        }
    }
    // Each flip raises the least height of the two triangles it touches, so this ends; the bound
    // only guards against rounding.
    for _ in 0..4 * triangles.len() {
        let mut flipped = false;
        for n in 0..triangles.len() {
            let t = triangles[n];
            let h = height(&t);
            if h >= threshold {
                continue;
            }
            // The longest edge a → b, c the corner opposite it.
            let k = (0..3)
                .max_by(|&i, &j| {
                    let len = |k: usize| (at(t[(k + 1) % 3]) - at(t[k])).length_squared();
                    len(i).total_cmp(&len(j))
                })
                .unwrap();
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            let Some(&m) = by_edge.get(&(b, a)) else { continue }; // a section edge
            let other = triangles[m];
            let d = other[(other.iter().position(|&v| v == b).unwrap() + 2) % 3];
            let (one, two) = ([a, d, c], [d, b, c]);
            if height(&one).min(height(&two)) <= h.max(height(&other).min(h)) {
                continue;
            }
            for tri in [t, other] {
                for k in 0..3 {
                    by_edge.remove(&(tri[k], tri[(k + 1) % 3]));
                }
            }
            (triangles[n], triangles[m]) = (one, two);
            for (i, tri) in [(n, one), (m, two)] {
                for k in 0..3 {
                    by_edge.insert((tri[k], tri[(k + 1) % 3]), i);
                }
            }
            flipped = true;
        }
        if !flipped {
            break;
        }
    }
    triangles
}

/// The constrained Delaunay triangulation's faces inside the section; `None` where the section's
/// edges do not make one (see the module's notes).
fn delaunay(edges: &[(u32, u32)], flat: &[DVec2]) -> Option<Vec<[u32; 3]>> {
    let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
    let mut ids: Vec<u32> = edges.iter().flat_map(|&(a, b)| [a, b]).collect();
    ids.sort_unstable();
    ids.dedup();
    let mut handle: HashMap<u32, FixedVertexHandle> = HashMap::default();
    let mut point_of: HashMap<FixedVertexHandle, u32> = HashMap::default();
    for &p in &ids {
        let at = flat[p as usize];
        let h = cdt.insert(Point2::new(at.x, at.y)).ok()?;
        if point_of.insert(h, p).is_some() {
            return None; // two points at one position
        }
        handle.insert(p, h);
    }
    let mut constraints: Vec<FixedDirectedEdgeHandle> = Vec::with_capacity(edges.len());
    for &(a, b) in edges {
        let added = cdt.try_add_constraint(handle[&a], handle[&b]);
        let [e] = added.as_slice() else { return None }; // through another point, or crossing an edge
        let e = cdt.directed_edge(*e);
        constraints.push(if e.from().fix() == handle[&a] { e.fix() } else { e.rev().fix() });
    }
    // The faces left of the section's edges, and all they reach without crossing one.
    let mut inside = vec![false; cdt.num_all_faces()];
    let mut stack: Vec<FixedFaceHandle<InnerTag>> = Vec::new();
    for &e in &constraints {
        stack.push(cdt.directed_edge(e).face().fix().as_inner()?);
    }
    while let Some(f) = stack.pop() {
        if std::mem::replace(&mut inside[f.index()], true) {
            continue;
        }
        for e in cdt.face(f).adjacent_edges() {
            if !e.is_constraint_edge() {
                stack.push(e.rev().face().fix().as_inner()?); // the outside reached: not a section
            }
        }
    }
    if constraints.iter().any(|&e| inside[cdt.directed_edge(e).rev().face().fix().index()]) {
        return None; // inside on both sides of a section edge
    }
    let triangles: Vec<[u32; 3]> = (cdt.inner_faces())
        .filter(|f| inside[f.fix().index()])
        .map(|f| f.vertices().map(|h| point_of[&h.fix()]))
        .collect();
    let area = |t: &[u32; 3]| signed_area(&t.map(|i| flat[i as usize]));
    triangles.iter().all(|t| area(t) > 0.0).then_some(triangles)
}

/// The section's edges as loops, each followed from its lowest point (at a point where the
/// section touches itself, on along the first edge from it not yet taken).
fn loops(edges: &[(u32, u32)]) -> Vec<Vec<u32>> {
    let mut out_of: HashMap<u32, Vec<u32>> = HashMap::default();
    for &(a, b) in edges {
        out_of.entry(a).or_default().push(b);
    }
    let mut starts: Vec<u32> = out_of.keys().copied().collect();
    starts.sort_unstable();
    let mut loops = Vec::new();
    for start in starts {
        while let Some(mut p) = out_of.get_mut(&start).and_then(|n| n.pop()) {
            let mut l = vec![start];
            while p != start {
                l.push(p);
                match out_of.get_mut(&p).and_then(|n| n.pop()) {
                    Some(q) => p = q,
                    None => break, // an open run (not a section): closed by its fan
                }
            }
            loops.push(l);
        }
    }
    loops
}

/// The loops' triangles by earcut (an outer loop, counter-clockwise seen from the normal, with
/// its holes, clockwise), falling back to a fan per group.
fn triangulate_loops(loops: &[Vec<u32>], flat: &[DVec2]) -> Result<Vec<[u32; 3]>, Error> {
    if let Some(l) = loops.iter().find(|l| l.len() < 3) {
        return Err(Error::Mesh {
            mesh: "surface".into(),
            message: format!(
                "meets the plane in a loop of {} points, which encloses nothing; the mesh has two triangles on the \
                 same corners (remove one pair)",
                l.len()
            ),
        });
    }
    let ring = |l: &[u32]| l.iter().map(|&i| flat[i as usize]).collect::<Vec<_>>();
    let areas: Vec<f64> = loops.iter().map(|l| signed_area(&ring(l))).collect();

    // Holes go to the smallest outer loop around them; a loop of no area, or a hole with no
    // outer loop (rounding on a sliver), is a group of its own.
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut group_of_outer = HashMap::default();
    for (l, &a) in areas.iter().enumerate() {
        if a > 0.0 {
            group_of_outer.insert(l, groups.len());
        }
        groups.push(vec![l]);
    }
    let mut merged = vec![false; loops.len()];
    for (h, &a) in areas.iter().enumerate() {
        if a >= 0.0 {
            continue;
        }
        let hole = ring(&loops[h]);
        let parent = (0..loops.len())
            .filter(|&o| areas[o] > -a && inside_most(&hole, &ring(&loops[o])))
            .min_by(|&x, &y| areas[x].total_cmp(&areas[y]));
        if let Some(o) = parent {
            groups[group_of_outer[&o]].push(h);
            merged[h] = true;
        }
    }

    let mut out = Vec::new();
    let mut earcut = earcut::Earcut::<f64>::new();
    for (g, group) in groups.iter().enumerate() {
        if merged[groups[g][0]] {
            continue; // a hole now triangulated with its outer loop
        }
        let group: Vec<&[u32]> = group.iter().map(|&l| loops[l].as_slice()).collect();
        let mut triangles = if areas[groups[g][0]] > 0.0 { ear_cut(&mut earcut, &group, flat) } else { Vec::new() };
        let edges: Vec<(u32, u32)> =
            group.iter().flat_map(|l| (0..l.len()).map(move |k| (l[k], l[(k + 1) % l.len()]))).collect();
        if !closes(&triangles, &edges) {
            triangles = group.iter().flat_map(|l| fan(l)).collect();
        }
        out.extend(triangles);
    }
    Ok(out)
}

/// Earcut's triangles for one outer loop and its holes, turned to face the loops' way, with the
/// points it skipped put back as fans.
fn ear_cut(earcut: &mut earcut::Earcut<f64>, group: &[&[u32]], flat: &[DVec2]) -> Vec<[u32; 3]> {
    // Each loop without repeats of its previous point (a vertex on the plane puts several plane
    // points at its position), which earcut would otherwise bridge to in either copy; a loop
    // left with under three points encloses nothing and is closed by its own (flat) fan.
    let mut ids: Vec<u32> = Vec::new();
    let mut holes = Vec::new();
    let mut flat_fans = Vec::new();
    for (k, l) in group.iter().enumerate() {
        let mut ring: Vec<u32> = Vec::new();
        for &p in l.iter() {
            if ring.last().is_none_or(|&q| flat[q as usize] != flat[p as usize]) {
                ring.push(p);
            }
        }
        while ring.len() > 1 && flat[ring[0] as usize] == flat[*ring.last().unwrap() as usize] {
            ring.pop();
        }
        if ring.len() < 3 {
            if k == 0 {
                return Vec::new(); // the outer loop is flat: the caller fans the group
            }
            flat_fans.extend(fan(l));
            continue;
        }
        if k > 0 {
            holes.push(ids.len() as u32);
        }
        ids.extend(ring);
    }
    let mut indices: Vec<u32> = Vec::new();
    earcut.earcut(ids.iter().map(|&i| flat[i as usize].to_array()), &holes, &mut indices);
    let mut triangles: Vec<[u32; 3]> =
        indices.chunks_exact(3).map(|c| [ids[c[0] as usize], ids[c[1] as usize], ids[c[2] as usize]]).collect();
    // Earcut winds all its triangles one way; turn them to the loops' way (outer loop positive).
    let area: f64 = triangles.iter().map(|t| signed_area(&t.map(|i| flat[i as usize]))).sum();
    if area < 0.0 {
        triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }
    // Points earcut skipped: between two kept points a … r of a loop, the skipped q₁ … q_k
    // (on the segment a–r, or on a or r) close with the fan (qᵢ, qᵢ₊₁, r), q₀ = a, whose
    // boundary is the loop's path a → q₁ → … → q_k → r plus r → a, which cancels earcut's a → r.
    let kept: rustc_hash::FxHashSet<u32> = triangles.iter().flatten().copied().collect();
    for l in group {
        let Some(first) = l.iter().position(|i| kept.contains(i)) else { continue };
        let n = l.len();
        let mut chain = vec![l[first]];
        for s in 1..=n {
            let p = l[(first + s) % n];
            if kept.contains(&p) {
                for w in chain.windows(2) {
                    triangles.push([w[0], w[1], p]);
                }
                chain.clear();
            }
            chain.push(p);
        }
    }
    triangles.extend(flat_fans);
    triangles
}

/// Whether `triangles` close the section's `edges` by index: every section edge in one
/// triangle, run its way, and not the other way; every other edge once each way; no triangle
/// repeats a corner.
fn closes(triangles: &[[u32; 3]], edges: &[(u32, u32)]) -> bool {
    let mut count: HashMap<(u32, u32), u32> = HashMap::default();
    for t in triangles {
        if t[0] == t[1] || t[1] == t[2] || t[2] == t[0] {
            return false;
        }
        for k in 0..3 {
            *count.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    let boundary: rustc_hash::FxHashSet<(u32, u32)> = edges.iter().copied().collect();
    let get = |e: (u32, u32)| count.get(&e).copied().unwrap_or(0);
    boundary.iter().all(|&(a, b)| get((a, b)) == 1 && get((b, a)) == 0)
        && count.iter().all(|(&(a, b), &c)| {
            boundary.contains(&(a, b)) || boundary.contains(&(b, a)) || (c == 1 && get((b, a)) == 1)
        })
}

/// A loop's fan from its first point: closes it by index whatever its shape.
fn fan(l: &[u32]) -> Vec<[u32; 3]> {
    (1..l.len() - 1).map(|i| [l[0], l[i], l[i + 1]]).collect()
}

/// The shoelace area, positive counter-clockwise.
fn signed_area(ring: &[DVec2]) -> f64 {
    let n = ring.len();
    (0..n).map(|i| ring[i].perp_dot(ring[(i + 1) % n])).sum::<f64>() * 0.5
}

/// Whether most of `inner`'s points are inside `outer` (even-odd rule); a majority, because
/// loops may touch at a point where the plane passes through a vertex.
fn inside_most(inner: &[DVec2], outer: &[DVec2]) -> bool {
    let inside = inner.iter().filter(|&&p| contains(outer, p)).count();
    2 * inside > inner.len()
}

/// Even-odd point-in-polygon test.
fn contains(ring: &[DVec2], p: DVec2) -> bool {
    let mut inside = false;
    let mut j = ring.len() - 1;
    for i in 0..ring.len() {
        let (a, b) = (ring[i], ring[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}
