//! What every cut must leave, checked on the meshes a user gets, and a property test that drives
//! the checks over shapes, planes and blade steps.
//!
//! The checks (`defects`) are written here from the definitions, not with the library's own
//! `check_closed`: closed by index (every directed edge once, its reverse once: so 2-manifold
//! along edges and consistently wound), no triangle repeating a corner or another triangle's
//! corners, none of zero area, wound outward. Volumes are checked against the exact split of the
//! input computed another way (`reference_volume`: each input triangle clipped to the half-space
//! and coned from a point on the plane, so the section contributes nothing).
//!
//! The property test is deterministic (a seeded generator); `cargo test --test suite
//! cut_invariants::` runs its quick form (800 cases, about 5 100 cuts, 9 s on the 2-core VM), and
//! `SPRINGCUT_CUT_CASES=N` a larger one: `SPRINGCUT_CUT_CASES=8000 cargo test --test suite
//! cut_invariants::property -- --nocapture` (about 64 000 cuts, 105 s there).

use glam::{DVec3, Vec3};
use springcut::mesh::TriMesh;
use springcut::surface::slit::{Window, slit_by_plane};
use springcut::surface::{Plane, SplitMode, split_by_plane};

/// What is wrong with a mesh that should be a closed, outward-wound surface; all zero when
/// nothing is.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Defects {
    /// Directed edges whose reverse no triangle runs (holes, or a winding flipped across them).
    pub open: usize,
    /// Directed edges run by more than one triangle (more than two triangles on an edge).
    pub non_manifold: usize,
    /// Triangles with a repeated corner, or of zero area (a height under 1e-12 of the size).
    pub degenerate: usize,
    /// Triangles of some area but flat within f32's rounding of their corners (a height under
    /// 1e-7 of the size): not a hole or a zero-area face, but a normal that is noise.
    pub tiny: usize,
    /// Triangles on the same three corners as an earlier one.
    pub repeated: usize,
    /// Whether the enclosed volume is negative (wound inward).
    pub inward: bool,
}

impl Defects {
    /// Nothing wrong, not even a tiny triangle.
    pub(crate) fn none(&self) -> bool {
        *self == Defects::default()
    }
}

/// The mesh's [`Defects`].
pub(crate) fn defects(mesh: &TriMesh) -> Defects {
    use std::collections::HashMap;
    let mut out = Defects::default();
    if mesh.triangles.is_empty() {
        return out;
    }
    let (lo, hi) = mesh.bounds();
    let size = (hi - lo).as_dvec3().length();
    let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
    let mut corners: HashMap<[u32; 3], usize> = HashMap::new();
    let mut volume = 0.0;
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize].as_dvec3());
        volume += a.dot(b.cross(c)) / 6.0;
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        let height = if longest > 0.0 { (b - a).cross(c - a).length() / longest } else { 0.0 };
        if t[0] == t[1] || t[1] == t[2] || t[2] == t[0] || height <= 1e-12 * size {
            out.degenerate += 1;
        } else if height <= 1e-7 * size {
            out.tiny += 1;
        }
        let mut sorted = *t;
        sorted.sort_unstable();
        *corners.entry(sorted).or_default() += 1;
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    out.repeated = corners.values().map(|&n| n - 1).sum();
    for (&(a, b), &n) in &directed {
        if n > 1 {
            out.non_manifold += 1;
        }
        if !directed.contains_key(&(b, a)) {
            out.open += 1;
        }
    }
    out.inward = volume < 0.0;
    out
}

/// The volume of `mesh` inside every half-space of `cuts` (a plane, and whether the part below
/// it is kept): each triangle clipped to them (Sutherland–Hodgman) and coned from `apex`, a
/// point on every plane, so the sections' cones are flat and the caps are never needed.
pub(crate) fn reference_volume(mesh: &TriMesh, cuts: &[(Plane, bool)], apex: DVec3) -> f64 {
    for (plane, _) in cuts {
        let d = plane.normal.as_dvec3().dot(apex) - plane.offset as f64;
        assert!(d.abs() < 1e-6, "the apex is off a plane by {d}");
    }
    let mut volume = 0.0;
    for t in &mesh.triangles {
        let mut polygon: Vec<DVec3> = t.iter().map(|&i| mesh.vertices[i as usize].as_dvec3()).collect();
        for (plane, keep_below) in cuts {
            let n = plane.normal.as_dvec3();
            let inside = |p: DVec3| {
                let d = n.dot(p) - plane.offset as f64;
                if *keep_below { -d } else { d }
            };
            let mut clipped = Vec::new();
            for k in 0..polygon.len() {
                let (p, q) = (polygon[k], polygon[(k + 1) % polygon.len()]);
                let (dp, dq) = (inside(p), inside(q));
                if dp >= 0.0 {
                    clipped.push(p);
                }
                if (dp >= 0.0) != (dq >= 0.0) {
                    clipped.push(p + (q - p) * (dp / (dp - dq)));
                }
            }
            polygon = clipped;
        }
        for k in 1..polygon.len().saturating_sub(1) {
            let (a, b, c) = (polygon[0] - apex, polygon[k] - apex, polygon[k + 1] - apex);
            volume += a.dot(b.cross(c)) / 6.0;
        }
    }
    volume
}

/// An exported OBJ as a reader that does not weld sees it: tobj's positions and the faces'
/// position indices (each face's normals indexed apart).
pub(crate) fn read_obj(path: &std::path::Path) -> TriMesh {
    let options = tobj::LoadOptions { single_index: false, triangulate: true, ..Default::default() };
    let (models, _) = tobj::load_obj(path, &options).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(models.len(), 1, "{}: one object", path.display());
    let m = &models[0].mesh;
    TriMesh {
        vertices: m.positions.chunks(3).map(|p| Vec3::new(p[0], p[1], p[2])).collect(),
        triangles: m.indices.chunks(3).map(|t| [t[0], t[1], t[2]]).collect(),
    }
}

/// An exported GLB as the `gltf` crate reads it: its one primitive's positions and triangles,
/// and its normals.
pub(crate) fn read_glb(path: &std::path::Path) -> (TriMesh, Vec<Vec3>) {
    let file =
        gltf::Gltf::from_slice(&std::fs::read(path).unwrap()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let prim = file.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|_| file.blob.as_deref());
    let vertices: Vec<Vec3> = reader.read_positions().unwrap().map(Vec3::from).collect();
    let normals: Vec<Vec3> = reader.read_normals().unwrap().map(Vec3::from).collect();
    let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    (TriMesh { vertices, triangles: indices.chunks(3).map(|t| [t[0], t[1], t[2]]).collect() }, normals)
}

/// Exported piece `n` in `dir` as a user's tools see it: the OBJ closed as read, the GLB closed
/// once its coincident positions are one (glTF has a vertex per position and normal), neither
/// with a degenerate or repeated triangle. Returns the OBJ's mesh.
pub(crate) fn check_exported(dir: &std::path::Path, n: usize) -> TriMesh {
    let obj_path = dir.join(format!("piece-{n}.obj"));
    let obj = read_obj(&obj_path);
    let d = defects(&obj);
    assert!(d.none(), "{}: {d:?}", obj_path.display());
    let glb_path = dir.join(format!("piece-{n}.glb"));
    let (glb, _) = read_glb(&glb_path);
    let d = defects(&glb.welded());
    assert!(d.none(), "{} (welded): {d:?}", glb_path.display());
    assert_eq!(glb.triangles.len(), obj.triangles.len(), "the OBJ and the GLB of piece {n}");
    obj
}

/// A deterministic generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn direction(&mut self) -> Vec3 {
        loop {
            let v = DVec3::new(self.unit(), self.unit(), self.unit()) * 2.0 - 1.0;
            if v.length_squared() > 0.01 && v.length_squared() <= 1.0 {
                return v.normalize().as_vec3();
            }
        }
    }
}

/// A box `size` with each face an n × n grid of squares, two triangles each, welded.
pub(crate) fn fine_box(size: Vec3, n: u32) -> TriMesh {
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    // Each face by its normal axis and direction: a grid in the other two axes, wound outward.
    for axis in 0..3 {
        for positive in [false, true] {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let base = vertices.len() as u32;
            for i in 0..=n {
                for j in 0..=n {
                    let mut p = Vec3::ZERO;
                    p[axis] = if positive { size[axis] } else { 0.0 };
                    p[u] = size[u] * i as f32 / n as f32;
                    p[v] = size[v] * j as f32 / n as f32;
                    vertices.push(p);
                }
            }
            let at = |i: u32, j: u32| base + i * (n + 1) + j;
            for i in 0..n {
                for j in 0..n {
                    let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                    // u × v is the axis: counter-clockwise in (u, v) faces +axis.
                    if positive {
                        triangles.extend([[a, b, c], [a, c, d]]);
                    } else {
                        triangles.extend([[a, c, b], [a, d, c]]);
                    }
                }
            }
        }
    }
    TriMesh { vertices, triangles }.welded()
}

/// An icosphere of radius 1: the icosahedron with each triangle split in four `levels` times.
fn icosphere(levels: u32) -> TriMesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut vertices: Vec<Vec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .map(|p| Vec3::from_array(p).normalize())
    .to_vec();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut middle = std::collections::HashMap::new();
        let mut mid = |a: u32, b: u32, vertices: &mut Vec<Vec3>| {
            *middle.entry((a.min(b), a.max(b))).or_insert_with(|| {
                vertices.push(((vertices[a as usize] + vertices[b as usize]) / 2.0).normalize());
                vertices.len() as u32 - 1
            })
        };
        triangles = triangles
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = (mid(a, b, &mut vertices), mid(b, c, &mut vertices), mid(c, a, &mut vertices));
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    TriMesh { vertices, triangles }
}

/// A lumpy ball: a UV sphere with each vertex moved out or in by a smooth function of where it
/// is, different per seed.
fn blob(rng: &mut Rng) -> TriMesh {
    let mut mesh = TriMesh::uv_sphere(1.0, 10, 20);
    let (a, b, c) = (rng.unit() as f32 * 3.0 + 1.0, rng.unit() as f32 * 3.0 + 1.0, rng.unit() as f32 * 0.3);
    for v in &mut mesh.vertices {
        *v *= 1.0 + c * (a * v.x).sin() * (b * v.y).cos();
    }
    mesh
}

/// The shapes the property test cuts, by name.
fn shapes(rng: &mut Rng) -> Vec<(String, TriMesh)> {
    let mut shapes = vec![
        ("cube of 12 triangles".to_string(), TriMesh::unit_cube()),
        ("box of 12 triangles".to_string(), fine_box(Vec3::new(1.0, 0.5, 0.25), 1)),
        ("finely meshed box".to_string(), fine_box(Vec3::new(1.0, 0.6, 0.8), 6)),
        ("uv sphere".to_string(), TriMesh::uv_sphere(1.0, 12, 24)),
        ("icosphere".to_string(), icosphere(2)),
        ("torus".to_string(), TriMesh::torus(1.0, 0.35, 24, 12)),
    ];
    let meshes = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes");
    for name in ["sphere.obj", "torus.obj", "blob.obj"] {
        let mesh = TriMesh::read(&meshes.join(name)).expect("a shipped mesh").welded();
        shapes.push((format!("meshes/{name}"), mesh));
    }
    for k in 0..3 {
        shapes.push((format!("blob {k}"), blob(rng)));
    }
    shapes
}

/// A plane for `mesh` of one of the kinds a user's blade meets: through a vertex, containing an
/// edge, containing a face, a symmetry plane (through the bounds' centre along an axis), along
/// an axis through a vertex (many vertices on it for a grid), or anywhere.
fn plane_for(mesh: &TriMesh, rng: &mut Rng) -> (Plane, &'static str) {
    let vertex = |rng: &mut Rng| mesh.vertices[mesh.triangles[rng.below(mesh.triangles.len())][rng.below(3)] as usize];
    let (lo, hi) = mesh.bounds();
    let axis = |rng: &mut Rng| [Vec3::X, Vec3::Y, Vec3::Z][rng.below(3)];
    match rng.below(6) {
        0 => (Plane::through(vertex(rng), rng.direction()), "through a vertex"),
        1 => {
            let t = mesh.triangles[rng.below(mesh.triangles.len())];
            let k = rng.below(3);
            let (a, b) = (mesh.vertices[t[k] as usize], mesh.vertices[t[(k + 1) % 3] as usize]);
            let normal = (b - a).cross(rng.direction());
            (Plane::through(a, normal.normalize()), "along an edge")
        }
        2 => {
            let t = mesh.triangles[rng.below(mesh.triangles.len())].map(|i| mesh.vertices[i as usize]);
            (Plane::through(t[0], (t[1] - t[0]).cross(t[2] - t[0]).normalize()), "containing a face")
        }
        3 => (Plane::through((lo + hi) / 2.0, axis(rng)), "a symmetry plane"),
        4 => (Plane::through(vertex(rng), axis(rng)), "along an axis through a vertex"),
        _ => {
            let at = lo + (hi - lo) * Vec3::new(rng.unit() as f32, rng.unit() as f32, rng.unit() as f32);
            (Plane::through(at, rng.direction()), "anywhere")
        }
    }
}

/// A failed case, to print.
struct Failure {
    case: String,
    what: String,
}

/// What a cut's defects mean for the property test: `Err` a failure (a hole, a non-manifold
/// edge, a flipped or zero-area or repeated face); `Ok(Some(..))` a known limit, counted: a tiny
/// triangle (flat within f32's rounding, not of zero area), where the window's edge passes just
/// beside a sharp corner of the section (two section edges from one point at an angle of about
/// 1e-3 rad, on the shipped blob cut along an axis through its vertices) or a vertex grazes the
/// plane just beyond the split's tolerance.
fn judge(d: Defects, what: impl Fn() -> String) -> Result<Option<String>, String> {
    if d.open > 0 || d.non_manifold > 0 || d.degenerate > 0 || d.repeated > 0 || d.inward {
        Err(format!("{}: {d:?}", what()))
    } else if !d.none() {
        Ok(Some(format!("{}: {d:?}", what())))
    } else {
        Ok(None)
    }
}

/// One split of `mesh` by `plane`: both sides free of defects, their volumes the exact split.
fn check_split(mesh: &TriMesh, plane: &Plane, limits: &mut Vec<String>) -> Result<[TriMesh; 2], String> {
    let split = split_by_plane(mesh, plane, SplitMode::Closed).map_err(|e| format!("refused: {e}"))?;
    let whole = mesh.signed_volume();
    let apex = plane.normal.as_dvec3() * plane.offset as f64;
    for (side, below) in [(&split.below, true), (&split.above, false)] {
        let name = if below { "below" } else { "above" };
        limits.extend(judge(defects(&side.mesh), || format!("{name} side"))?);
        let got = if side.is_empty() { 0.0 } else { side.mesh.signed_volume() };
        let want = reference_volume(mesh, &[(*plane, below)], apex);
        // The exact split within f32 positions' rounding (a few steps of the largest
        // coordinate, over the surface's area) and the split's tolerance (a vertex within 1e-5
        // of the size from the plane is on it: the surface near the plane moves by at most that).
        if (got - want).abs() > 1e-5 * whole + rounding(mesh) + snapping(mesh) {
            return Err(format!("{} side's volume {got} against {want}", if below { "below" } else { "above" }));
        }
        // Cut-face vertices on the plane.
        let (lo, hi) = mesh.bounds();
        let size = (hi - lo).as_dvec3().length();
        for (t, _) in side.mesh.triangles.iter().zip(&side.cap).filter(|(_, c)| **c) {
            for &v in t {
                let off = plane.signed_distance(side.mesh.vertices[v as usize]).abs();
                if off > 1e-5 * size {
                    return Err(format!("a cap vertex {off} off the plane"));
                }
            }
        }
    }
    Ok([split.below.mesh, split.above.mesh])
}

/// The surface's area.
fn area(mesh: &TriMesh) -> f64 {
    (mesh.triangles.iter())
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.vertices[i as usize].as_dvec3());
            (b - a).cross(c - a).length() / 2.0
        })
        .sum()
}

/// How much f32 rounding of `mesh`'s positions may change a volume: four steps of its largest
/// coordinate over its area.
fn rounding(mesh: &TriMesh) -> f64 {
    let (lo, hi) = mesh.bounds();
    4.0 * f32::EPSILON as f64 * lo.abs().max(hi.abs()).max_element() as f64 * area(mesh)
}

/// How much the split's tolerance may change a side's volume: 1e-5 of the largest extent over
/// the surface's area (a bound: only the part within the tolerance of the plane moves).
fn snapping(mesh: &TriMesh) -> f64 {
    let (lo, hi) = mesh.bounds();
    1e-5 * (hi - lo).max_element() as f64 * area(mesh)
}

/// A blade sweeping `plane` across `mesh` in steps of `step` (a share of the mesh's size): the
/// slit after every step free of defects, and the last, through, the split's volume.
fn check_sweep(
    mesh: &TriMesh,
    plane: &Plane,
    rng: &mut Rng,
    step: f64,
    limits: &mut Vec<String>,
) -> Result<(), String> {
    let (lo, hi) = mesh.bounds();
    let size = (hi - lo).as_dvec3().length();
    let centre = ((lo + hi) / 2.0).as_dvec3();
    let normal = plane.normal.as_dvec3();
    let edge = {
        let a = normal.any_orthonormal_vector();
        let b = normal.cross(a);
        let angle = rng.unit() * std::f64::consts::TAU;
        a * angle.cos() + b * angle.sin()
    };
    let along = normal.cross(edge);
    // The blade's edge line through the plane's point nearest the centre, wider than the body
    // by a random share or narrower (a partial slit), starting outside it.
    let on_plane = centre - normal * (normal.dot(centre) - plane.offset as f64);
    let length = size * (0.3 + 1.2 * rng.unit());
    let origin = on_plane - edge * (length * rng.unit()) - along * size;
    let mut reach = 0.0;
    while reach < 2.0 * size {
        reach += step * size;
        let window = Window { origin, edge, along, length, v: (0.0, reach) };
        let Some(slit) = slit_by_plane(mesh, plane, &window, SplitMode::Closed).map_err(|e| format!("refused: {e}"))?
        else {
            continue;
        };
        let what = || format!("slit at reach {:.3} of {:.3}", reach / size, length / size);
        limits.extend(judge(defects(&slit.mesh), what)?);
        let volume = slit.mesh.signed_volume();
        if (volume - mesh.signed_volume()).abs() > 1e-5 * mesh.signed_volume() + rounding(mesh) {
            return Err(format!("slit at reach {:.3}: volume {volume} of {}", reach / size, mesh.signed_volume()));
        }
    }
    Ok(())
}

/// What a run found.
struct Run {
    failures: Vec<Failure>,
    /// The known limits met (see [`judge`]), by case.
    limits: Vec<Failure>,
    cuts: usize,
}

/// Runs `cases` cases (a shape, a plane of some kind, a split, a crossing split of each side, and
/// a blade sweep every few cases).
fn run(cases: usize, seed: u64) -> Run {
    let mut rng = Rng(seed);
    let shapes = shapes(&mut rng);
    let mut failures = Vec::new();
    let mut limits = Vec::new();
    let mut met = Vec::new();
    let mut cuts = 0;
    for case in 0..cases {
        let (name, mesh) = &shapes[case % shapes.len()];
        let (plane, kind) = plane_for(mesh, &mut rng);
        let label = format!("case {case}: {name}, {kind}, {plane:?}");
        cuts += 1;
        match check_split(mesh, &plane, &mut met) {
            Err(what) => failures.push(Failure { case: label.clone(), what }),
            Ok(sides) => {
                for (k, side) in sides.iter().enumerate() {
                    if side.triangles.is_empty() {
                        continue;
                    }
                    let (again, again_kind) = plane_for(side, &mut rng);
                    cuts += 1;
                    let before = met.len();
                    let result = check_split(side, &again, &mut met);
                    for m in &mut met[before..] {
                        *m = format!("side {k} cut again {again_kind}, {again:?}: {m}");
                    }
                    if let Err(what) = result {
                        let case = format!("{label}, side {k} cut again {again_kind}, {again:?}");
                        failures.push(Failure { case, what });
                    }
                }
            }
        }
        if case % 8 == 0 {
            let step = [0.013, 0.05, 0.2, 0.7, 3.0][rng.below(5)];
            if let Err(what) = check_sweep(mesh, &plane, &mut rng, step, &mut met) {
                failures.push(Failure { case: format!("{label}, swept in steps of {step}"), what });
            }
            cuts += (2.0 / step).ceil() as usize;
        }
        limits.extend(met.drain(..).map(|what| Failure { case: label.clone(), what }));
    }
    Run { failures, limits, cuts }
}

#[test]
fn property_every_cut_of_every_shape_leaves_closed_pieces_of_the_exact_volumes() {
    let cases = std::env::var("SPRINGCUT_CUT_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(800);
    let started = std::time::Instant::now();
    let Run { failures, limits, cuts } = run(cases, 0x5eed_c075);
    eprintln!(
        "{cases} cases, {cuts} cuts, {} failed, {} met a known limit, in {:.1} s",
        failures.len(),
        limits.len(),
        started.elapsed().as_secs_f64()
    );
    for f in failures.iter().take(20).chain(limits.iter().take(20)) {
        eprintln!("{}\n    {}", f.case, f.what);
    }
    assert!(failures.is_empty(), "{} of {cases} cases failed (the first above)", failures.len());
    // The known limits stay rare: under one cut in a thousand (62 983 cuts at 8 000 cases met
    // 30, all tiny triangles on the shipped blob; 433 before the split merged crowded section
    // points).
    assert!(limits.len() * 1000 <= cuts, "{} of {cuts} cuts met a known limit", limits.len());
}

#[test]
fn the_checks_catch_what_they_look_for() {
    let cube = TriMesh::unit_cube();
    assert!(defects(&cube).none());
    let mut open = cube.clone();
    open.triangles.pop();
    assert_eq!(defects(&open).open, 3);
    let mut twice = cube.clone();
    twice.triangles.push(cube.triangles[0]);
    let d = defects(&twice);
    assert_eq!((d.repeated, d.non_manifold), (1, 3));
    let mut sliver = cube.clone();
    sliver.vertices.push((cube.vertices[0] + cube.vertices[1]) / 2.0);
    sliver.triangles.push([0, 1, 8]);
    assert_eq!(defects(&sliver).degenerate, 1);
    let mut flipped = cube.clone();
    flipped.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    assert!(defects(&flipped).inward && defects(&flipped).open == 0);
}

/// A plane along a torus's edge whose two faces both dip below it (found by the property test,
/// case 821): the solid below is two wedges meeting along the edge, which the split gives as
/// two closed, 2-manifold wedges (each with its own copies of the edge's points), not one
/// surface with four triangles on an edge.
#[test]
fn a_plane_touching_a_valley_edge_leaves_two_wedges_not_a_pinch() {
    let mesh = TriMesh::torus(1.0, 0.35, 24, 12);
    let plane = Plane { normal: Vec3::new(0.33845216, -0.2577049, 0.90500736), offset: 0.6251491 };
    let mut met = Vec::new();
    let [below, above] = check_split(&mesh, &plane, &mut met).unwrap();
    assert!(met.is_empty(), "{met:?}");
    assert_eq!((defects(&below), defects(&above)), (Defects::default(), Defects::default()));
    // The edge the plane lies along: its two faces are below, and both its ends are on the plane.
    let on = |v: Vec3| plane.signed_distance(v).abs() < 1e-6;
    let pinched = below.vertices.iter().filter(|&&v| on(v)).count();
    let unique: std::collections::HashSet<[u32; 3]> =
        below.vertices.iter().filter(|&&v| on(v)).map(|v| v.to_array().map(f32::to_bits)).collect();
    assert!(pinched > unique.len(), "the wedges share no copied point: {pinched} on the plane");
}

/// The window's far edge crossing the shipped blob's section where a cap face's edge runs from a
/// point on the window's side line to one on its far line, inside the window between them
/// (found by the property test, case 6752 of 8 000): each side gets its own copy of that edge's
/// middle, where before both sides' caps shared the edge and four faces met on it.
#[test]
fn a_window_across_a_cap_edge_between_two_points_on_its_edge_opens_the_edge() {
    let meshes = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes");
    let mesh = TriMesh::read(&meshes.join("blob.obj")).expect("the shipped blob").welded();
    let plane = Plane { normal: Vec3::new(0.164326, -0.7511818, -0.63931435), offset: 0.75510967 };
    let window = Window {
        origin: DVec3::new(3.782644782026568, 0.35804155529755416, -0.6295448073355594),
        edge: DVec3::new(0.062101396718549196, -0.6389607500657513, 0.7667284810586283),
        along: DVec3::new(-0.9844492449873583, -0.16569573654965905, -0.05834842463979138),
        length: 2.300369200646217,
        v: (0.0, 4.614502880971276),
    };
    let slit = slit_by_plane(&mesh, &plane, &window, SplitMode::Closed).unwrap().expect("the window holds a section");
    assert_eq!(defects(&slit.mesh), Defects::default());
    assert!((slit.mesh.signed_volume() - mesh.signed_volume()).abs() <= 1e-5 * mesh.signed_volume());
}

/// [`a_plane_touching_a_valley_edge_leaves_two_wedges_not_a_pinch`]'s plane turned over, so the
/// side above is the two wedges, and slit inside a window round the valley edge: the slit's
/// upper cap takes each wedge's own copy of the edge's points (from the above side's own cap
/// faces), so the slit is closed and 2-manifold.
#[test]
fn a_slit_through_a_valley_edge_from_above_keeps_the_upper_wedges_apart() {
    let mesh = TriMesh::torus(1.0, 0.35, 24, 12);
    let plane = Plane { normal: -Vec3::new(0.33845216, -0.2577049, 0.90500736), offset: -0.6251491 };
    let split = split_by_plane(&mesh, &plane, SplitMode::Closed).unwrap();
    assert_eq!(defects(&split.above.mesh), Defects::default());
    let normal = plane.normal.as_dvec3();
    let (edge, along) = (normal.any_orthonormal_vector(), normal.cross(normal.any_orthonormal_vector()));
    let centre = normal * plane.offset as f64;
    let mut slits = 0;
    for &(u, v) in &[(0.3, 0.3), (0.5, 0.5), (0.8, 0.2), (3.0, 3.0)] {
        let window = Window {
            origin: centre - edge * 1.5 - along * 1.5,
            edge,
            along,
            length: 3.0 * u + 0.1,
            v: (0.0, 3.0 * v + 0.1),
        };
        let Some(slit) = slit_by_plane(&mesh, &plane, &window, SplitMode::Closed).unwrap() else { continue };
        slits += 1;
        assert_eq!(defects(&slit.mesh), Defects::default(), "window {u} × {v}");
    }
    assert!(slits >= 3, "{slits} windows held a section");
}
