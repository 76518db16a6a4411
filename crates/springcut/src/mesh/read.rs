//! Mesh files: Wavefront OBJ, STL (ASCII and binary), PLY (ASCII and binary) and glTF 2.0
//! (`.gltf`, `.glb`), by their extension. Each reader turns the
//! file into vertices and triangles and [`TriMesh::new`] checks them (no triangles, non-finite
//! coordinates, indices out of range), so every format fails the same way with the file's name.

use super::TriMesh;
use crate::error::{Error, IoOperation};
use glam::{DVec3, Mat4, Vec3};
use std::path::Path;

/// The extensions [`read`] knows, for messages.
pub(super) const EXTENSIONS: &str = ".obj, .stl, .ply, .gltf, .glb";

/// Reads the mesh file at `path`, the format chosen by its extension (case-insensitive).
pub(super) fn read(path: &Path) -> Result<TriMesh, Error> {
    let name = path.display().to_string();
    let bad = |message: String| Error::Mesh { mesh: name.clone(), message };
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let Some(ext) = ext.filter(|e| EXTENSIONS.split(", ").any(|k| &k[1..] == e)) else {
        let has = path.extension().map_or("no extension".into(), |e| format!("extension `.{}`", e.to_string_lossy()));
        return Err(bad(format!(
            "has {has}, not a mesh format springcut reads; save it as one of {EXTENSIONS} (the extension picks the reader)"
        )));
    };
    let bytes = std::fs::read(path).map_err(|e| Error::io(IoOperation::ReadMesh, path, e))?;
    let start = std::time::Instant::now();
    // About 30 bytes a triangle in the smallest of the formats (binary STL has 50).
    super::progress(bytes.len() / 30, || format!("mesh `{name}`: parsing {:.0} MB", bytes.len() as f64 / 1e6));
    let (vertices, triangles) = match ext.as_str() {
        "obj" => obj(&bytes),
        "stl" => stl(&bytes),
        "ply" => ply(&bytes),
        "gltf" | "glb" => gltf(&bytes, path),
        _ => unreachable!("extension checked above"),
    }
    .map_err(bad)?;
    super::progress(triangles.len(), || {
        format!("mesh `{name}`: {} triangles read in {:.1} s", triangles.len(), start.elapsed().as_secs_f64())
    });
    TriMesh::new(vertices, triangles, &name)
}

/// Vertices and triangles, or what is wrong with the file.
type Parsed = Result<(Vec<Vec3>, Vec<[u32; 3]>), String>;

/// A triangle of `usize` indices as `u32` ones (an index past `u32` cannot be in range).
fn triangle(t: [usize; 3]) -> [u32; 3] {
    t.map(|i| u32::try_from(i).unwrap_or(u32::MAX))
}

/// Wavefront OBJ: every object and group, polygons triangulated as fans; materials ignored.
fn obj(bytes: &[u8]) -> Parsed {
    let options = tobj::LoadOptions { triangulate: true, single_index: false, ..Default::default() };
    let (models, _materials) = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &options, |_| {
        Err(tobj::LoadError::OpenFileFailed) // material libraries are not needed
    })
    .map_err(|e| format!("is not a valid OBJ file ({e}); re-export it as OBJ with triangles or polygons"))?;
    let (mut vertices, mut triangles) = (Vec::new(), Vec::new());
    for model in &models {
        let base = vertices.len();
        vertices.extend(model.mesh.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        triangles.extend(model.mesh.indices.chunks_exact(3).map(|t| triangle([0, 1, 2].map(|k| base + t[k] as usize))));
    }
    Ok((vertices, triangles))
}

/// STL, ASCII or binary (told apart by the crate); its repeated vertices merged bit for bit.
fn stl(bytes: &[u8]) -> Parsed {
    let mesh = stl_io::read_stl(&mut std::io::Cursor::new(bytes))
        .map_err(|e| format!("is not a valid STL file ({e}); re-export it as ASCII or binary STL"))?;
    let vertices = mesh.vertices.iter().map(|v| Vec3::from_array(v.0)).collect();
    Ok((vertices, mesh.faces.iter().map(|f| triangle(f.vertices)).collect()))
}

/// PLY, ASCII or binary: the `vertex` element's x, y, z (any numeric type) and the `face`
/// element's `vertex_indices` (or `vertex_index`) lists, polygons triangulated as fans.
fn ply(bytes: &[u8]) -> Parsed {
    use ply_rs_bw::ply::{DefaultElement, Property};
    let ply = ply_rs_bw::parser::Parser::<DefaultElement>::new()
        .read_ply(&mut std::io::Cursor::new(bytes))
        .map_err(|e| format!("is not a valid PLY file ({e}); re-export it as ASCII or binary PLY"))?;
    let number = |p: &Property| match *p {
        Property::Char(v) => Some(v as f64),
        Property::UChar(v) => Some(v as f64),
        Property::Short(v) => Some(v as f64),
        Property::UShort(v) => Some(v as f64),
        Property::Int(v) => Some(v as f64),
        Property::UInt(v) => Some(v as f64),
        Property::Float(v) => Some(v as f64),
        Property::Double(v) => Some(v),
        _ => None,
    };
    let index_list = |p: &Property| -> Option<Vec<i64>> {
        Some(match p {
            Property::ListChar(v) => v.iter().map(|&i| i as i64).collect(),
            Property::ListUChar(v) => v.iter().map(|&i| i as i64).collect(),
            Property::ListShort(v) => v.iter().map(|&i| i as i64).collect(),
            Property::ListUShort(v) => v.iter().map(|&i| i as i64).collect(),
            Property::ListInt(v) => v.iter().map(|&i| i as i64).collect(),
            Property::ListUInt(v) => v.iter().map(|&i| i as i64).collect(),
            _ => return None,
        })
    };
    let elements = |name: &str| ply.payload.get(name).map_or(&[][..], Vec::as_slice);
    let mut vertices = Vec::with_capacity(elements("vertex").len());
    for (n, v) in elements("vertex").iter().enumerate() {
        let Some([x, y, z]) = ["x", "y", "z"]
            .map(|k| v.get(k).and_then(number))
            .into_iter()
            .collect::<Option<Vec<_>>>()
            .and_then(|c| <[f64; 3]>::try_from(c).ok())
        else {
            return Err(format!("vertex {n} has no numeric x, y and z properties; export vertex positions"));
        };
        vertices.push(DVec3::new(x, y, z).as_vec3());
    }
    let mut triangles = Vec::new();
    for (n, f) in elements("face").iter().enumerate() {
        let Some(list) = f.get("vertex_indices").or_else(|| f.get("vertex_index")).and_then(index_list) else {
            return Err(format!("face {n} has no integer `vertex_indices` list; export faces as vertex index lists"));
        };
        if let Some(&i) = list.iter().find(|&&i| i < 0) {
            return Err(format!(
                "face {n} uses vertex index {i}, a negative index (PLY counts vertices from 0); fix the face in the \
                 modelling tool or re-export the mesh"
            ));
        }
        // Past u32: out of range for TriMesh::new to report.
        let at = |k: usize| u32::try_from(list[k]).unwrap_or(u32::MAX);
        triangles.extend((1..list.len().saturating_sub(1)).map(|k| [at(0), at(k), at(k + 1)]));
    }
    Ok((vertices, triangles))
}

/// glTF 2.0, `.gltf` (JSON with external or `data:` buffers) or `.glb` (binary chunk): every
/// primitive of mode TRIANGLES of the meshes the default scene (else the first; else every root
/// node) reaches, each vertex moved by its node's world transform. Images are never read.
fn gltf(bytes: &[u8], path: &Path) -> Parsed {
    use gltf::buffer::Source;
    let fix = "re-export it as glTF 2.0 (.gltf or .glb)";
    let doc = gltf::Gltf::from_slice(bytes).map_err(|e| format!("is not a valid glTF file ({e}); {fix}"))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut buffers = Vec::new();
    for b in doc.buffers() {
        let data = match b.source() {
            Source::Bin => doc
                .blob
                .clone()
                .ok_or_else(|| format!("buffer {} is the GLB binary chunk, but the file has none; {fix}", b.index()))?,
            Source::Uri(uri) => buffer_uri(uri, dir).map_err(|m| format!("buffer {} ({uri}): {m}", b.index()))?,
        };
        if data.len() < b.length() {
            return Err(format!(
                "buffer {} holds {} bytes, fewer than the {} it declares; the file is truncated, {fix}",
                b.index(),
                data.len(),
                b.length()
            ));
        }
        buffers.push(data);
    }
    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => {
            let children: std::collections::HashSet<usize> =
                doc.nodes().flat_map(|n| n.children().map(|c| c.index())).collect();
            doc.nodes().filter(|n| !children.contains(&n.index())).collect()
        }
    };
    let (mut vertices, mut triangles) = (Vec::new(), Vec::new());
    let mut stack: Vec<(gltf::Node, Mat4, usize)> = roots.into_iter().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > doc.nodes().len() {
            return Err(format!("node {} is its own ancestor (the node graph has a cycle); {fix}", node.index()));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        for primitive in node.mesh().iter().flat_map(|m| m.primitives()) {
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let what = format!("mesh {} primitive {}", node.mesh().map_or(0, |m| m.index()), primitive.index());
            let reader = primitive.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
            let Some(positions) = reader.read_positions() else {
                return Err(format!("{what} has no readable POSITION attribute (or it runs past its buffer); {fix}"));
            };
            let base = vertices.len();
            vertices.extend(positions.map(|p| world.transform_point3(Vec3::from_array(p))));
            let count = vertices.len() - base;
            let indices: Vec<usize> = match (primitive.indices(), reader.read_indices()) {
                (None, _) => (0..count).collect(),
                (Some(_), Some(ix)) => ix.into_u32().map(|i| i as usize).collect(),
                (Some(_), None) => return Err(format!("{what}'s indices run past their buffer; {fix}")),
            };
            if let Some(i) = indices.iter().find(|&&i| i >= count) {
                return Err(format!("{what} uses vertex {i}, but it has {count}; {fix}"));
            }
            triangles.extend(indices.chunks_exact(3).map(|t| triangle([t[0] + base, t[1] + base, t[2] + base])));
        }
        stack.extend(node.children().map(|c| (c, world, depth + 1)));
    }
    Ok((vertices, triangles))
}

/// The bytes of a glTF buffer URI: a base64 `data:` URI, or a file relative to the glTF's folder.
fn buffer_uri(uri: &str, dir: &Path) -> Result<Vec<u8>, String> {
    use base64::Engine as _;
    if let Some(rest) = uri.strip_prefix("data:") {
        let Some((_, data)) = rest.split_once(";base64,") else {
            return Err("a data URI that is not base64; embed buffers as base64".into());
        };
        return base64::engine::general_purpose::STANDARD
            .decode(data)
            .map_err(|e| format!("its base64 does not decode ({e})"));
    }
    let file = dir.join(uri.replace("%20", " "));
    std::fs::read(&file).map_err(|e| format!("cannot read `{}` ({e}); keep the .bin beside the .gltf", file.display()))
}
