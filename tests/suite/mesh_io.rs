//! Mesh files: one mesh written in every format reads back as the same surface and voxelizes
//! to the same lattice; bad files fail with errors naming them.

use glam::Vec3;
use springcut::Error;
use springcut::mesh::{TriMesh, voxelize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A scratch directory for this test binary, emptied first.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("springcut-mesh-io-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The mesh all formats carry: a closed sphere, off the origin, coordinates not round numbers.
fn sphere() -> TriMesh {
    let m = TriMesh::uv_sphere(0.7, 12, 18);
    TriMesh { vertices: m.vertices.iter().map(|v| *v + Vec3::new(0.3, -1.1, 2.05)).collect(), ..m }
}

/// The surface as a sorted list of triangles by corner positions (bits), each rotated to start at
/// its smallest corner so the winding is kept: equal for two meshes of the same triangles whatever
/// their vertex order or welding.
fn surface(m: &TriMesh) -> Vec<[[u32; 3]; 3]> {
    let mut tris: Vec<[[u32; 3]; 3]> = (m.triangles.iter())
        .map(|t| {
            let c = t.map(|i| m.vertices[i as usize].to_array().map(f32::to_bits));
            let k = (0..3).min_by_key(|&k| c[k]).unwrap();
            [c[k], c[(k + 1) % 3], c[(k + 2) % 3]]
        })
        .collect();
    tris.sort();
    tris
}

fn write_obj(m: &TriMesh, path: &Path) {
    let mut s = String::from("# springcut test sphere\no sphere\n");
    for v in &m.vertices {
        writeln!(s, "v {} {} {}", v.x, v.y, v.z).unwrap();
    }
    for t in &m.triangles {
        writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
    }
    std::fs::write(path, s).unwrap();
}

fn write_stl_ascii(m: &TriMesh, path: &Path) {
    let mut s = String::from("solid sphere\n");
    for t in &m.triangles {
        s += "facet normal 0 0 0\nouter loop\n";
        for &i in t {
            let v = m.vertices[i as usize];
            writeln!(s, "vertex {} {} {}", v.x, v.y, v.z).unwrap();
        }
        s += "endloop\nendfacet\n";
    }
    s += "endsolid sphere\n";
    std::fs::write(path, s).unwrap();
}

fn write_stl_binary(m: &TriMesh, path: &Path) {
    let tris: Vec<stl_io::Triangle> = (m.triangles.iter())
        .map(|t| stl_io::Triangle {
            normal: stl_io::Vector::new([0.0; 3]),
            vertices: t.map(|i| stl_io::Vector::new(m.vertices[i as usize].to_array())),
        })
        .collect();
    let mut file = std::fs::File::create(path).unwrap();
    stl_io::write_stl(&mut file, tris.iter()).unwrap();
}

/// Reads `path`, checks it is `expected`'s surface and voxelizes to its lattice.
fn reads_as(path: &Path, expected: &TriMesh) {
    let m = TriMesh::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(surface(&m.welded()), surface(expected), "{}", path.display());
    let s = m.summary();
    assert!(s.is_closed() && s.is_consistently_wound(), "{}: {s}", path.display());
    let (a, b) = (voxelize(&m, 0.1, "read").unwrap(), voxelize(expected, 0.1, "made").unwrap());
    assert_eq!(a.lattice, b.lattice, "{}", path.display());
}

#[test]
fn obj_and_stl_read_back_as_the_mesh_written() {
    let dir = scratch("obj-stl");
    let m = sphere();
    let files = [("s.obj", write_obj as fn(&TriMesh, &Path)), ("a.stl", write_stl_ascii), ("b.STL", write_stl_binary)];
    for (name, write) in files {
        write(&m, &dir.join(name));
        reads_as(&dir.join(name), &m);
    }
    // STL repeats every vertex per triangle; the reader welds bit-identical ones.
    assert_eq!(TriMesh::read(&dir.join("b.STL")).unwrap().vertices.len(), m.vertices.len());
}

/// The error reading `contents` as file `name`, as text.
fn refused(dir: &Path, name: &str, contents: &[u8]) -> String {
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    match TriMesh::read(&path) {
        Ok(m) => panic!("{name} read as {} triangles", m.triangles.len()),
        Err(e) => {
            let text = e.to_string();
            assert!(text.contains(&path.display().to_string()), "{name}: {text}");
            text
        }
    }
}

#[test]
fn bad_obj_and_stl_files_are_refused_naming_the_file() {
    let dir = scratch("bad-obj-stl");
    let missing = dir.join("none.obj");
    let e = TriMesh::read(&missing).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e}");
    assert!(e.to_string().contains("read mesh file") && e.to_string().contains("none.obj"), "{e}");
    let e = refused(&dir, "m.3ds", b"whatever");
    assert!(e.contains(".3ds") && [".obj", ".stl", ".ply", ".gltf", ".glb"].iter().all(|x| e.contains(x)), "{e}");
    let e = refused(&dir, "m", b"v 0 0 0");
    assert!(e.contains("no extension"), "{e}");
    let e = refused(&dir, "points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    assert!(e.contains("no triangles"), "{e}");
    let e = refused(&dir, "nan.obj", b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(e.contains("not finite"), "{e}");
    let e = refused(&dir, "range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    assert!(e.contains("not a valid OBJ") || e.contains("vertex"), "{e}");
    let e = refused(&dir, "junk.obj", b"v 0 zero 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(e.contains("not a valid OBJ"), "{e}");
    let e = refused(&dir, "short.stl", b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0\n");
    assert!(e.contains("not a valid STL"), "{e}");
    let mut binary = vec![0u8; 84];
    binary[80] = 5; // five triangles announced, none there
    let e = refused(&dir, "truncated.stl", &binary);
    assert!(e.contains("not a valid STL"), "{e}");
    let mut binary = vec![0u8; 84 + 50];
    binary[80] = 1;
    for (k, v) in [0.0f32, 0.0, 0.0, f32::INFINITY, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0].iter().enumerate() {
        binary[84 + 4 * k..88 + 4 * k].copy_from_slice(&v.to_le_bytes());
    }
    let e = refused(&dir, "inf.stl", &binary);
    assert!(e.contains("not finite"), "{e}");
}

/// PLY header for `m`, in `format`, with coordinates of `scalar` type and indices of `index`.
fn ply_header(format: &str, scalar: &str, index: &str, vertices: usize, faces: usize) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment springcut test\nelement vertex {vertices}\nproperty {scalar} x\n\
         property {scalar} y\nproperty {scalar} z\nelement face {faces}\nproperty list uchar {index} vertex_indices\n\
         end_header\n"
    )
}

/// The sphere's faces with each band quad ([a, b, d] then [a, d, c]) as one polygon, so the
/// reader's fan triangulation must give the triangles back.
fn polygons(m: &TriMesh) -> Vec<Vec<u32>> {
    let mut out: Vec<Vec<u32>> = Vec::new();
    let mut t = 0;
    while t < m.triangles.len() {
        let a = m.triangles[t];
        match m.triangles.get(t + 1) {
            Some(b) if b[0] == a[0] && b[1] == a[2] => {
                out.push(vec![a[0], a[1], a[2], b[2]]);
                t += 2;
            }
            _ => {
                out.push(a.to_vec());
                t += 1;
            }
        }
    }
    out
}

fn write_ply_ascii(m: &TriMesh, path: &Path) {
    let faces = polygons(m);
    assert!(faces.iter().any(|f| f.len() == 4), "quads to triangulate");
    let mut s = ply_header("ascii", "float", "int", m.vertices.len(), faces.len());
    for v in &m.vertices {
        writeln!(s, "{} {} {}", v.x, v.y, v.z).unwrap();
    }
    for f in &faces {
        writeln!(s, "{} {}", f.len(), f.iter().map(u32::to_string).collect::<Vec<_>>().join(" ")).unwrap();
    }
    std::fs::write(path, s).unwrap();
}

fn write_ply_binary(m: &TriMesh, path: &Path) {
    let faces = polygons(m);
    let mut bytes = ply_header("binary_little_endian", "double", "uint", m.vertices.len(), faces.len()).into_bytes();
    for v in &m.vertices {
        for c in v.to_array() {
            bytes.extend((c as f64).to_le_bytes());
        }
    }
    for f in &faces {
        bytes.push(f.len() as u8);
        for &i in f {
            bytes.extend(i.to_le_bytes());
        }
    }
    std::fs::write(path, bytes).unwrap();
}

/// The glTF JSON of one mesh primitive (positions then u32 indices in buffer 0) on `nodes`.
fn gltf_json(m: &TriMesh, buffer: serde_json::Value, nodes: serde_json::Value) -> serde_json::Value {
    // Over all vertices (not `bounds`, which follows the triangles: one test's are out of range).
    let (lo, hi) = m.vertices.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
    let positions = 12 * m.vertices.len();
    serde_json::json!({
        "asset": { "version": "2.0", "generator": "springcut tests" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": nodes,
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 1, "mode": 4 }] }],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": m.vertices.len(), "type": "VEC3",
              "min": lo.to_array(), "max": hi.to_array() },
            { "bufferView": 1, "componentType": 5125, "count": 3 * m.triangles.len(), "type": "SCALAR" }
        ],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": positions },
            { "buffer": 0, "byteOffset": positions, "byteLength": 12 * m.triangles.len() }
        ],
        "buffers": [buffer]
    })
}

fn gltf_bin(m: &TriMesh) -> Vec<u8> {
    let mut bin: Vec<u8> = m.vertices.iter().flat_map(|v| v.to_array()).flat_map(f32::to_le_bytes).collect();
    bin.extend(m.triangles.iter().flatten().flat_map(|i| i.to_le_bytes()));
    bin
}

/// GLB: a 12-byte header, a JSON chunk padded with spaces, a BIN chunk padded with zeros.
fn glb(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(json).unwrap();
    json.resize(json.len().div_ceil(4) * 4, b' ');
    let mut bin = bin.to_vec();
    bin.resize(bin.len().div_ceil(4) * 4, 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    for word in [0x4654_6C67u32, 2, total as u32, json.len() as u32, 0x4E4F_534A] {
        out.extend(word.to_le_bytes());
    }
    out.extend(&json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(0x004E_4942u32.to_le_bytes());
    out.extend(&bin);
    out
}

fn write_glb(m: &TriMesh, path: &Path) {
    let bin = gltf_bin(m);
    let json = gltf_json(m, serde_json::json!({ "byteLength": bin.len() }), serde_json::json!([{ "mesh": 0 }]));
    std::fs::write(path, glb(&json, &bin)).unwrap();
}

#[test]
fn ply_and_glb_read_back_as_the_mesh_written() {
    let dir = scratch("ply-glb");
    let m = sphere();
    let files = [("a.ply", write_ply_ascii as fn(&TriMesh, &Path)), ("b.ply", write_ply_binary), ("c.glb", write_glb)];
    for (name, write) in files {
        write(&m, &dir.join(name));
        reads_as(&dir.join(name), &m);
    }
}

#[test]
fn gltf_node_transforms_are_applied_through_the_scene_graph() {
    let dir = scratch("gltf");
    let m = sphere();
    let bin = gltf_bin(&m);
    // Node 0 moves by (0, 5, 0); its child node 1, holding the mesh, scales by 2 then moves by (1, 0, 0).
    let nodes = serde_json::json!([
        { "translation": [0.0, 5.0, 0.0], "children": [1] },
        { "mesh": 0, "scale": [2.0, 2.0, 2.0], "translation": [1.0, 0.0, 0.0] }
    ]);
    let expected: Vec<Vec3> = m.vertices.iter().map(|&v| v * 2.0 + Vec3::new(1.0, 5.0, 0.0)).collect();
    use base64::Engine as _;
    let embedded =
        format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&bin));
    std::fs::write(dir.join("sphere.bin"), &bin).unwrap();
    for (name, uri) in [("embedded.gltf", embedded.as_str()), ("external.gltf", "sphere.bin")] {
        let json = gltf_json(&m, serde_json::json!({ "byteLength": bin.len(), "uri": uri }), nodes.clone());
        std::fs::write(dir.join(name), serde_json::to_vec_pretty(&json).unwrap()).unwrap();
        let read = TriMesh::read(&dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(read.triangles, m.triangles, "{name}");
        assert_eq!(read.vertices.len(), expected.len());
        for (a, b) in read.vertices.iter().zip(&expected) {
            assert!((*a - *b).length() < 1e-5, "{name}: {a} against {b}");
        }
        let volume = read.signed_volume();
        assert!((volume / (8.0 * m.signed_volume()) - 1.0).abs() < 1e-5, "{name}: volume {volume}");
    }
}

#[test]
fn bad_ply_and_gltf_files_are_refused_naming_the_file() {
    let dir = scratch("bad-ply-gltf");
    let e = refused(&dir, "junk.ply", b"ply\nformat ascii 1.0\nelement vertex two\nend_header\n");
    assert!(e.contains("not a valid PLY"), "{e}");
    let points = ply_header("ascii", "float", "int", 3, 0) + "0 0 0\n1 0 0\n0 1 0\n";
    let e = refused(&dir, "points.ply", points.as_bytes());
    assert!(e.contains("no triangles"), "{e}");
    let range = ply_header("ascii", "float", "int", 3, 1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
    let e = refused(&dir, "range.ply", range.as_bytes());
    assert!(e.contains("triangle 0") && e.contains("3 vertices"), "{e}");
    let nan = ply_header("ascii", "float", "int", 3, 1) + "0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n";
    let e = refused(&dir, "nan.ply", nan.as_bytes());
    assert!(e.contains("not finite") || e.contains("not a valid PLY"), "{e}");
    let e = refused(&dir, "junk.gltf", b"{ \"asset\": ");
    assert!(e.contains("not a valid glTF"), "{e}");
    let e = refused(&dir, "junk.glb", b"glTF\x02\x00\x00\x00\xff\x00\x00\x00");
    assert!(e.contains("not a valid glTF"), "{e}");
    let m = sphere();
    let bin = gltf_bin(&m);
    let missing = gltf_json(
        &m,
        serde_json::json!({ "byteLength": bin.len(), "uri": "gone.bin" }),
        serde_json::json!([{ "mesh": 0 }]),
    );
    let e = refused(&dir, "missing.gltf", &serde_json::to_vec(&missing).unwrap());
    assert!(e.contains("gone.bin"), "{e}");
    let mut short = gltf_json(&m, serde_json::json!({ "byteLength": bin.len() }), serde_json::json!([{ "mesh": 0 }]));
    let e = refused(&dir, "short.glb", &glb(&short, &bin[..bin.len() / 2]));
    assert!(e.contains("truncated") || e.contains("not a valid glTF"), "{e}");
    let mut bad = m.clone();
    bad.triangles[5][1] = m.vertices.len() as u32 + 3;
    short = gltf_json(&bad, serde_json::json!({ "byteLength": bin.len() }), serde_json::json!([{ "mesh": 0 }]));
    let e = refused(&dir, "range.glb", &glb(&short, &gltf_bin(&bad)));
    assert!(e.contains("uses vertex"), "{e}");
}

#[test]
fn the_shipped_meshes_are_closed_and_voxelize_to_their_volume() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes");
    for name in ["sphere.obj", "torus.obj", "blob.obj"] {
        let m = TriMesh::read(&dir.join(name)).unwrap();
        let s = m.summary();
        assert!(s.is_closed() && s.is_consistently_wound() && s.welded_vertices == s.vertices, "{name}: {s}");
        let (lo, hi) = m.bounds();
        let v = voxelize(&m, (hi - lo).max_element() / 30.0, name).unwrap();
        assert!((v.volume_ratio() - 1.0).abs() < 0.03, "{name}: {v}");
    }
}
