//! Mesh bodies in scenes (issue 15): `[[body]] mesh = "…"` loads and validates, every bad field is
//! an error naming the field and the fix, pins by region pin exactly the particles in their box,
//! `dt = "auto"` and `spacing_for` work on a mesh body, and the command line reports what was
//! read and made.

use glam::Vec3;
use springcut::mesh::TriMesh;
use springcut::{BodyDesc, Error, Integrator, Material, Pin, Resolution, Scene, SimParams, Stability};

/// A sphere of radius 0.25 m: at p = 0.05 m its box is 10 × 10 × 10 lattice points.
fn sphere() -> TriMesh {
    TriMesh::uv_sphere(0.25, 16, 32)
}

fn sphere_body(spacing: f32) -> BodyDesc {
    BodyDesc::from_mesh(&sphere(), "sphere.obj", 1.0, spacing).unwrap().with_origin(Vec3::new(1.0, 0.5, 1.0))
}

fn invalid_field(result: Result<impl std::fmt::Debug, Error>) -> (String, String) {
    match result {
        Err(Error::InvalidField { field, message }) => (field, message),
        other => panic!("expected InvalidField, got {other:?}"),
    }
}

/// A directory of its own under the temp dir, with `mesh` written as `meshes/ball.obj`.
fn scene_dir(name: &str, mesh: &TriMesh) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("springcut-mesh-scenes-{}-{name}", std::process::id()));
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    let mut obj = String::from("# written by tests/suite/mesh_scenes.rs\n");
    for v in &mesh.vertices {
        obj += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for t in &mesh.triangles {
        obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(dir.join("meshes/ball.obj"), obj).unwrap();
    dir
}

const MESH_SCENE: &str = r#"
[[body]]
mesh = "meshes/ball.obj"
scale = 2.0
spacing = 0.1
origin = [1.0, 0.5, 1.0]
material = "silicone"
pinned = [{ min = [0.0, 0.0, 0.0], max = [4.0, 0.75, 4.0] }]
"#;

#[test]
fn a_toml_mesh_body_loads_relative_to_the_scene_file_and_validates() {
    let dir = scene_dir("loads", &sphere());
    std::fs::write(dir.join("scene.toml"), MESH_SCENE).unwrap();
    let scene = Scene::from_file(dir.join("scene.toml")).unwrap();
    let body = scene.body();
    assert_eq!(body.name, "ball", "named after the file");
    assert_eq!(body.material, Material::silicone());
    // Scaled by 2: a 1 m box whose minimum corner is the origin.
    assert!((body.size - Vec3::ONE).abs().max_element() < 1e-5, "{}", body.size);
    assert_eq!(body.origin, Vec3::new(1.0, 0.5, 1.0));
    // The same body as one built in code from the same mesh.
    let code = BodyDesc::from_mesh(&sphere(), "sphere.obj", 2.0, 0.1).unwrap();
    let (file, made) = (body.lattice().unwrap(), code.lattice().unwrap());
    assert_eq!(file.len(), made.len());
    // The region pins the lower quarter: particles at y = 0.5 + (c + ½)·0.1 <= 0.75, c <= 2.
    let pinned: Vec<usize> = (0..file.len()).filter(|&i| body.is_pinned(&file, i)).collect();
    assert!(!pinned.is_empty());
    assert!(pinned.iter().all(|&i| file.coord(i).y <= 2));
    assert_eq!(pinned.len(), (0..file.len()).filter(|&i| file.coord(i).y <= 2).count());
    // Found from the current directory when the text is given without one: here, not found.
    let e = Scene::from_toml_str(MESH_SCENE).unwrap_err().to_string();
    assert!(e.contains("meshes/ball.obj"), "{e}");
}

#[test]
fn a_mesh_scaled_out_of_the_room_names_the_scale() {
    let dir = scene_dir("too-big", &sphere());
    // Without the pin, whose region the 10 m ball would leave empty.
    let text = MESH_SCENE.replace("scale = 2.0", "scale = 20.0").replace("pinned", "# pinned");
    let (field, message) = invalid_field(Scene::from_toml_str_in(&text, &dir));
    assert_eq!(field, "body[0].scale");
    assert!(message.contains("outside the room") && message.contains("lower the scale"), "{message}");
}

#[test]
fn mesh_and_size_together_and_mesh_fields_on_a_cuboid_are_errors() {
    let body = |fields: &str| format!("[[body]]\nspacing = 0.1\norigin = [1, 1, 1]\n{fields}\n");
    for (fields, field, parts) in [
        ("mesh = \"m.obj\"\nsize = [1, 1, 1]", "body[0].mesh", &["`mesh`", "`size`", "not both"][..]),
        ("size = [1, 1, 1]\nscale = 2", "body[0].scale", &["only to a mesh body", "remove it"][..]),
        ("", "body[0].size", &["is missing", "mesh"][..]),
        ("mesh = \"m.obj\"\nscale = 0", "body[0].scale", &["> 0", "got 0"][..]),
        ("mesh = \"m.obj\"\nscale = -1", "body[0].scale", &["> 0"][..]),
    ] {
        let (f, message) = invalid_field(Scene::from_toml_str(&body(fields)));
        assert_eq!(f, field, "{fields}: {message}");
        for part in parts {
            assert!(message.contains(part), "{fields}: `{part}` not in {message}");
        }
    }
}

#[test]
fn a_missing_mesh_file_is_named_relative_to_the_scene_directory() {
    let text = "[[body]]\nmesh = \"meshes/none.obj\"\nspacing = 0.1\norigin = [1, 1, 1]\n";
    let dir = std::path::Path::new("some/scenes");
    let e = Scene::from_toml_str_in(text, dir).unwrap_err().to_string();
    assert!(e.contains(&dir.join("meshes/none.obj").display().to_string()), "{e}");
}

#[test]
fn a_spacing_that_puts_no_particle_inside_names_the_spacing() {
    let mut scene = Scene::new(sphere_body(0.05));
    scene.validate().unwrap();
    // One point, at the far corner of its 1 m voxel: 0.43 m from the centre, outside the 0.25 m sphere.
    scene.bodies[0].spacing = 1.0;
    let (field, message) = invalid_field(scene.validate());
    assert_eq!(field, "body[0].spacing");
    assert!(message.contains("sphere.obj") && message.contains("smaller spacing"), "{message}");
}

#[test]
fn a_mesh_body_out_of_the_room_names_the_origin_and_too_big_a_one_the_scale() {
    let mut scene = Scene::new(sphere_body(0.05));
    scene.bodies[0].origin = Vec3::new(3.7, 0.5, 1.0);
    let (field, message) = invalid_field(scene.validate());
    assert_eq!(field, "body[0].origin");
    assert!(message.contains("outside the room") && message.contains("move the origin"), "{message}");
    // Scaled to 5 m across: no origin fits it in the 4 m room.
    let mut scene = Scene::new(BodyDesc::from_mesh(&sphere(), "sphere.obj", 10.0, 0.25).unwrap());
    scene.bodies[0].origin = Vec3::ZERO;
    let (field, message) = invalid_field(scene.validate());
    assert_eq!(field, "body[0].scale");
    assert!(message.contains("lower the scale"), "{message}");
}

#[test]
fn a_spacing_past_32_bit_indices_is_too_large_and_names_the_spacing() {
    let mut scene = Scene::new(sphere_body(0.05));
    scene.bodies[0].spacing = 1e-4;
    match scene.validate() {
        Err(Error::TooLarge { message, .. }) => assert!(message.contains("body[0].spacing"), "{message}"),
        other => panic!("expected TooLarge, got {other:?}"),
    }
}

/// A mesh box lies at `origin + (c + ½)·p`: a region pins exactly the particles whose rest
/// positions it holds, here every one below the sphere's middle (c.y <= 4 of 10 layers).
#[test]
fn pins_by_region_pin_exactly_the_particles_in_the_box() {
    let body = sphere_body(0.05).with_pin(Pin::Region { min: Vec3::ZERO, max: Vec3::new(4.0, 0.75, 4.0) });
    let l = body.lattice().unwrap();
    assert_eq!(l.dims, [10, 10, 10]);
    for i in 0..l.len() {
        assert_eq!(body.is_pinned(&l, i), l.coord(i).y <= 4, "particle {i} at {}", l.coord(i));
    }
    let mut scene = Scene::new(body.clone());
    scene.validate().unwrap();
    // A region beside the body holds nothing: an error naming the pin and where the body is.
    scene.bodies[0].pinned = vec![Pin::Region { min: Vec3::splat(3.0), max: Vec3::splat(3.5) }];
    let (field, message) = invalid_field(scene.validate());
    assert_eq!(field, "body[0].pinned[0]");
    assert!(message.contains("holds no particle") && message.contains("move or grow"), "{message}");
    scene.bodies[0].pinned = vec![Pin::Region { min: Vec3::ONE, max: Vec3::ZERO }];
    let (field, message) = invalid_field(scene.validate());
    assert_eq!(field, "body[0].pinned[0]");
    assert!(message.contains("min <= max"), "{message}");
}

/// Regions in a scene file pin a cuboid's particles too: its two lowest layers.
#[test]
fn a_toml_region_pins_a_cuboids_lowest_layers() {
    let text = "[[body]]\nsize = [0.9, 0.9, 0.9]\nspacing = 0.1\norigin = [1.55, 0.5, 1.55]\n\
                pinned = [{ min = [1.0, 0.0, 1.0], max = [3.0, 0.65, 3.0] }, [0, 9, 0]]\n";
    let scene = Scene::from_toml_str(text).unwrap();
    let body = scene.body();
    assert_eq!(body.pinned[0], Pin::Region { min: Vec3::new(1.0, 0.0, 1.0), max: Vec3::new(3.0, 0.65, 3.0) });
    let l = body.lattice().unwrap();
    let pinned = (0..l.len()).filter(|&i| body.is_pinned(&l, i)).count();
    assert_eq!(pinned, 2 * 10 * 10 + 1);
    let bad = text.replace("max = [3.0, 0.65, 3.0]", "max = [3.0, 0.65, 3.0], size = 1");
    assert!(matches!(Scene::from_toml_str(&bad), Err(Error::Toml(_))), "an unknown key in a region is refused");
}

/// An intact sphere's interior particles have every link, as a cuboid's do: the same
/// Gershgorin bound on ω_max (the lattice form: neither is weighted), and `dt = "auto"` finds a
/// step for it.
#[test]
fn dt_auto_and_the_stability_bound_hold_for_a_mesh_body() {
    let material = Material::custom(springcut::Stiffness { structural: 2e4, shear: 2e4, bend: 1e4 }, 10.0);
    let mass = springcut::Mass::PerParticle(1.0);
    let sphere = sphere_body(0.05).with_material(material).with_mass(mass);
    let cube = BodyDesc::cuboid([0.45; 3], 0.05).unwrap().with_material(material).with_mass(mass);
    let (s, c) = (
        Stability::with_drag(&sphere, Integrator::SymplecticEuler, 0.0),
        Stability::with_drag(&cube, Integrator::SymplecticEuler, 0.0),
    );
    assert!((s.omega_max / c.omega_max - 1.0).abs() < 1e-6, "sphere {} cube {}", s.omega_max, c.omega_max);
    assert!(s.omega_estimate > 0.0 && s.omega_estimate <= s.omega_max * 1.000_001);
    let scene = Scene::new(sphere);
    let auto = scene.auto_params(Integrator::SymplecticEuler, SimParams::AUTO_ACCURACY).unwrap();
    assert!(auto.dt > 0.0 && (auto.dt as f64) < 0.5 * s.critical_seconds + 1e-12, "dt {}", auto.dt);
}

/// A mesh body's spacing from features is the finest they ask for (no whole-multiple rule: the
/// box is the mesh's), and a budget too small for it names the feature.
#[test]
fn spacing_for_a_mesh_body_takes_the_feature_and_counts_the_inside() {
    let body = sphere_body(0.05);
    let p = body.spacing_for(&Resolution { min_piece: Some(0.07), ..Resolution::within(100_000) }).unwrap();
    // min_piece 0.07 m: p <= 0.035 m, the 0.5 m box in ceil(0.5 / 0.035) = 15 cells.
    assert!((p - 0.5 / 15.0).abs() < 1e-6, "{p}");
    let inside = body.clone();
    let inside = BodyDesc { spacing: p, ..inside }.lattice().unwrap().len();
    let (field, message) =
        invalid_field(body.spacing_for(&Resolution { min_piece: Some(0.07), ..Resolution::within(inside as u64 - 1) }));
    assert_eq!(field, "resolution.min_piece");
    assert!(message.contains(&format!("{inside} particles")), "{message}");
}

/// What the command line prints comes from this: the mesh's counts and volumes.
#[test]
fn the_mesh_report_counts_what_was_read_and_made() {
    let body = sphere_body(0.05);
    let r = body.mesh_report().unwrap().expect("a mesh body has a report");
    let mesh = sphere();
    assert_eq!((r.summary.vertices, r.summary.triangles), (mesh.vertices.len(), mesh.triangles.len()));
    assert!(r.is_closed(), "{}", r.summary);
    let l = body.lattice().unwrap();
    assert_eq!(r.particles, l.len());
    assert_eq!(r.voxel_volume, l.len() as f64 * (0.05f32 as f64).powi(3));
    // The UV sphere's volume is within 2 % of 4/3·π·r³; the voxels within 10 % of the mesh's.
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 0.25f64.powi(3);
    assert!((r.summary.volume / exact - 1.0).abs() < 0.02, "{}", r.summary.volume);
    assert!((r.voxel_volume / r.summary.volume - 1.0).abs() < 0.1, "{} vs {}", r.voxel_volume, r.summary.volume);
    // Each spring counted once from both its ends' masks.
    let by_ends: usize = (0..l.len()).map(|i| (0..24).filter(|&k| l.neighbour(i, k).is_some()).count()).sum();
    assert_eq!(r.springs * 2, by_ends);
    // An open mesh (one triangle dropped) says how open: its three edges.
    let open = TriMesh::new(mesh.vertices.clone(), mesh.triangles[1..].to_vec(), "open").unwrap();
    let body = BodyDesc::from_mesh(&open, "open", 1.0, 0.05).unwrap();
    let r = body.mesh_report().unwrap().unwrap();
    assert!(!r.is_closed());
    assert_eq!(r.summary.open_edges, 3);
    assert!(BodyDesc::cuboid([0.2; 3], 0.1).unwrap().mesh_report().unwrap().is_none());
}
