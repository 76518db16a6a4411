//! Pieces as meshes ([`PieceMesh`]) and their files: Wavefront OBJ (text, written here: each
//! point of the surface once, each normal once, faces indexing both, so the file is closed as
//! the piece is) and glTF 2.0 binary (the document built with the `gltf` crate's JSON types and
//! its GLB container; a vertex per position and normal, as glTF has one index per vertex).

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use glam::Vec3;

use super::embedded::Surface;
use super::shading::Shading;
use crate::error::{Error, IoOperation};
use crate::mesh::TriMesh;

/// One piece's surface in its current shape, with normals: smooth where the faces join
/// smoothly, sharp at creases and at cut faces' rims (their vertices are separate there;
/// [`Shading`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PieceMesh {
    /// The body the piece came from.
    pub body: usize,
    /// Its piece label ([`crate::Simulation::piece_labels`]).
    pub label: u32,
    /// Vertices and triangles (outward).
    pub mesh: TriMesh,
    /// Unit normal per vertex.
    pub normals: Vec<Vec3>,
    /// Per vertex, its point of the piece's surface: the vertices of one point with their own
    /// normals (along a crease, a cut face's rim) share it; a file that indexes positions apart
    /// from normals (OBJ) writes each point once.
    pub points: Vec<u32>,
}

/// The pieces of `surface` at particle positions `x` with piece labels `labels`, leaving out
/// vertices of particles `active` says are gone (removed pieces). Normals as drawn: per shaded
/// vertex, over its fan.
pub fn pieces_of(surface: &Surface, x: &[Vec3], labels: &[u32], active: impl Fn(u32) -> bool) -> Vec<PieceMesh> {
    let whole = surface.mesh(x);
    let shading = Shading::of(&whole, &surface.cut);
    let normals = shading.normals(&shading.positions(&whole));
    // Per piece label: its mesh, normals and points, each shaded vertex's index in it and each
    // surface vertex's point.
    #[derive(Default)]
    struct Building {
        mesh: TriMesh,
        normals: Vec<Vec3>,
        points: Vec<u32>,
        index: HashMap<u32, u32>,
        point: HashMap<u32, u32>,
    }
    let mut pieces: BTreeMap<u32, Building> = BTreeMap::new();
    for (t, corners) in whole.triangles.iter().zip(&shading.corners) {
        let anchor = surface.anchor(t[0] as usize);
        if !active(anchor) {
            continue;
        }
        let [a, b, c] = t.map(|i| whole.vertices[i as usize]);
        // A sliver's corners may have no normal of their own: its face's, or any.
        let flat = (b - a).cross(c - a).try_normalize().unwrap_or(Vec3::Z);
        let b = pieces.entry(labels[anchor as usize]).or_default();
        let tri = std::array::from_fn(|k| {
            let s = corners[k];
            *b.index.entry(s).or_insert_with(|| {
                b.mesh.vertices.push(whole.vertices[t[k] as usize]);
                let n = normals[s as usize];
                b.normals.push(if n == Vec3::ZERO { flat } else { n });
                let points = b.point.len() as u32;
                b.points.push(*b.point.entry(t[k]).or_insert(points));
                b.mesh.vertices.len() as u32 - 1
            })
        });
        b.mesh.triangles.push(tri);
    }
    (pieces.into_iter())
        .map(|(label, b)| {
            let piece = PieceMesh { body: surface.body, label, mesh: b.mesh, normals: b.normals, points: b.points };
            without_tiny(piece)
        })
        .collect()
}

/// A triangle flatter than this share of its piece's size is tiny: its corners are collinear
/// within f32's rounding (a cut's cap around a vertex lying just off the blade's plane, once the
/// body moved), and its normal is noise.
const TINY_HEIGHT: f64 = 1e-7;

/// An edge this share of its piece's size or shorter may be collapsed to rid a tiny triangle.
const SHORT_EDGE: f64 = 1e-4;

/// `piece` with its tiny triangles gone, each by collapsing its shortest edge (both its points
/// one, at the first's position, and the two triangles on it dropped) where that edge is short
/// and the collapse keeps the surface 2-manifold (the two points' only common neighbours are the
/// two triangles' third corners). Closed stays closed; the shape moves by at most the edge's
/// length. Points and vertices are renumbered in order of use.
fn without_tiny(mut piece: PieceMesh) -> PieceMesh {
    use std::collections::HashSet;
    let (lo, hi) = piece.mesh.bounds();
    let size = (hi - lo).as_dvec3().length();
    let mut refused: HashSet<(u32, u32)> = HashSet::new();
    let mut changed = false;
    loop {
        let (x, points) = (&piece.mesh.vertices, &piece.points);
        let candidate = piece.mesh.triangles.iter().find_map(|t| {
            let at = t.map(|v| x[v as usize].as_dvec3());
            let length = |k: usize| at[k].distance(at[(k + 1) % 3]);
            let longest = length(0).max(length(1)).max(length(2));
            let height = (at[1] - at[0]).cross(at[2] - at[0]).length() / longest.max(f64::MIN_POSITIVE);
            let k = (0..3).min_by(|&i, &j| length(i).total_cmp(&length(j)))?;
            let (a, b) = (points[t[k] as usize], points[t[(k + 1) % 3] as usize]);
            (height <= TINY_HEIGHT * size && length(k) <= SHORT_EDGE * size && !refused.contains(&(a, b)))
                .then_some((a, b))
        });
        let Some((a, b)) = candidate else { break };
        // The link condition, by points.
        let mut around = [HashSet::new(), HashSet::new()];
        let mut opposite = HashSet::new();
        for t in &piece.mesh.triangles {
            let q = t.map(|v| points[v as usize]);
            for (k, p) in [a, b].into_iter().enumerate() {
                if q.contains(&p) {
                    around[k].extend(q.iter().copied().filter(|&r| r != p));
                }
            }
            if q.contains(&a) && q.contains(&b) {
                opposite.extend(q.iter().copied().filter(|&r| r != a && r != b));
            }
        }
        let common: HashSet<u32> = around[0].intersection(&around[1]).copied().filter(|&r| r != a && r != b).collect();
        if opposite.len() != 2 || common != opposite {
            refused.extend([(a, b), (b, a)]);
            continue;
        }
        let target = piece.points.iter().position(|&p| p == a).map(|v| piece.mesh.vertices[v]).unwrap_or_default();
        for (v, p) in piece.points.iter_mut().enumerate() {
            if *p == b {
                *p = a;
                piece.mesh.vertices[v] = target;
            }
        }
        let points = &piece.points;
        piece.mesh.triangles.retain(|t| {
            let q = t.map(|v| points[v as usize]);
            q[0] != q[1] && q[1] != q[2] && q[2] != q[0]
        });
        changed = true;
    }
    if changed { renumbered(piece) } else { piece }
}

/// `piece` with only the vertices its triangles use, and its points, each numbered in order of
/// first use.
fn renumbered(piece: PieceMesh) -> PieceMesh {
    let mut vertex = vec![u32::MAX; piece.mesh.vertices.len()];
    let mut point: HashMap<u32, u32> = HashMap::new();
    let mut out = PieceMesh { mesh: TriMesh::default(), normals: Vec::new(), points: Vec::new(), ..piece };
    for t in &piece.mesh.triangles {
        let tri = t.map(|v| {
            if vertex[v as usize] == u32::MAX {
                vertex[v as usize] = out.mesh.vertices.len() as u32;
                out.mesh.vertices.push(piece.mesh.vertices[v as usize]);
                out.normals.push(piece.normals[v as usize]);
                let next = point.len() as u32;
                out.points.push(*point.entry(piece.points[v as usize]).or_insert(next));
            }
            vertex[v as usize]
        });
        out.mesh.triangles.push(tri);
    }
    out
}

/// The piece as Wavefront OBJ text, `comment` first: a `v` line per point of the surface, a
/// `vn` line per normal, and `f p//n` lines (1-based), so a reader that does not weld sees the
/// piece closed.
pub fn to_obj(piece: &PieceMesh, comment: &str) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    for line in comment.lines() {
        let _ = writeln!(out, "# {line}");
    }
    let mut written = vec![false; piece.mesh.vertices.len()];
    for (v, &p) in piece.mesh.vertices.iter().zip(&piece.points) {
        // Points are numbered in their first vertex's order.
        if !std::mem::replace(&mut written[p as usize], true) {
            let _ = writeln!(out, "v {} {} {}", v.x, v.y, v.z);
        }
    }
    for n in &piece.normals {
        let _ = writeln!(out, "vn {} {} {}", n.x, n.y, n.z);
    }
    for t in &piece.mesh.triangles {
        let [(a, na), (b, nb), (c, nc)] = t.map(|i| (piece.points[i as usize] + 1, i + 1));
        let _ = writeln!(out, "f {a}//{na} {b}//{nb} {c}//{nc}");
    }
    out
}

/// The piece as a glTF 2.0 binary: one mesh of one indexed triangle primitive with positions
/// and normals, in one node of one scene.
pub fn to_glb(piece: &PieceMesh, name: &str) -> Vec<u8> {
    use gltf::json::validation::Checked::Valid;
    use gltf::json::validation::USize64;
    use gltf::json::{self, accessor, buffer, mesh};
    let positions: Vec<u8> = bytemuck::cast_slice(&piece.mesh.vertices).to_vec();
    let normals: Vec<u8> = bytemuck::cast_slice(&piece.normals).to_vec();
    let indices: Vec<u8> = bytemuck::cast_slice(&piece.mesh.triangles).to_vec();
    let mut bin = Vec::new();
    let mut root = json::Root::default();
    let buffer = root.push(json::Buffer {
        byte_length: USize64::from(positions.len() + normals.len() + indices.len()),
        extensions: None,
        extras: Default::default(),
        name: None,
        uri: None,
    });
    let mut view = |bytes: &[u8], target| {
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        root.push(buffer::View {
            buffer,
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            extensions: None,
            extras: Default::default(),
            name: None,
            target: Some(Valid(target)),
        })
    };
    let views = [
        view(&positions, buffer::Target::ArrayBuffer),
        view(&normals, buffer::Target::ArrayBuffer),
        view(&indices, buffer::Target::ElementArrayBuffer),
    ];
    let (lo, hi) =
        piece.mesh.vertices.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    let mut accessor = |view, count: usize, component, type_, bounds: Option<(Vec3, Vec3)>| {
        root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Valid(accessor::GenericComponentType(component)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(type_),
            min: bounds.map(|(lo, _)| json::Value::from(lo.to_array().to_vec())),
            max: bounds.map(|(_, hi)| json::Value::from(hi.to_array().to_vec())),
            name: None,
            normalized: false,
            sparse: None,
        })
    };
    let n = piece.mesh.vertices.len();
    let position =
        accessor(views[0], n, accessor::ComponentType::F32, accessor::Type::Vec3, (n > 0).then_some((lo, hi)));
    let normal = accessor(views[1], n, accessor::ComponentType::F32, accessor::Type::Vec3, None);
    let index =
        accessor(views[2], 3 * piece.mesh.triangles.len(), accessor::ComponentType::U32, accessor::Type::Scalar, None);
    let primitive = mesh::Primitive {
        attributes: BTreeMap::from([
            (Valid(mesh::Semantic::Positions), position),
            (Valid(mesh::Semantic::Normals), normal),
        ]),
        extensions: None,
        extras: Default::default(),
        indices: Some(index),
        material: None,
        mode: Valid(mesh::Mode::Triangles),
        targets: None,
    };
    let mesh = root.push(json::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some(name.to_string()),
        primitives: vec![primitive],
        weights: None,
    });
    let node = root.push(json::Node { mesh: Some(mesh), name: Some(name.to_string()), ..Default::default() });
    root.push(json::Scene { extensions: None, extras: Default::default(), name: None, nodes: vec![node] });
    let text = json::serialize::to_string(&root).expect("a glTF document serialises");
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header { magic: *b"glTF", version: 2, length: 0 },
        json: Cow::Owned(text.into_bytes()),
        bin: Some(Cow::Owned(bin)),
    };
    glb.to_vec().expect("a GLB of in-memory buffers writes")
}

/// Writes `DIR/piece-<n>.obj` and `DIR/piece-<n>.glb` for each piece (n from 0 in the order
/// given), creating `dir`; returns the paths written.
pub fn write_pieces(dir: &Path, pieces: &[PieceMesh], comment: &str) -> Result<Vec<std::path::PathBuf>, Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(IoOperation::WriteExport, dir, e))?;
    let mut written = Vec::new();
    for (n, piece) in pieces.iter().enumerate() {
        let name = format!("piece-{n}");
        let obj = dir.join(format!("{name}.obj"));
        let line = format!("{comment}\nbody {} piece label {}", piece.body, piece.label);
        std::fs::write(&obj, to_obj(piece, &line)).map_err(|e| Error::io(IoOperation::WriteExport, &obj, e))?;
        let glb = dir.join(format!("{name}.glb"));
        std::fs::write(&glb, to_glb(piece, &name)).map_err(|e| Error::io(IoOperation::WriteExport, &glb, e))?;
        written.extend([obj, glb]);
    }
    Ok(written)
}
