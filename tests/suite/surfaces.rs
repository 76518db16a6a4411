//! Bodies' embedded surfaces: at rest a body's surface is its source mesh (a cuboid's six faces),
//! it follows the particles, it is drawn lit, and its pieces export as OBJ and GLB files that
//! standard readers read back with the same triangles and volume.

use crate::common;

use glam::Vec3;
use springcut::mesh::TriMesh;
use springcut::render::{Renderer, View, default_camera};
use springcut::{BodyDesc, Forces, Scene};

/// A ball of radius 0.2 m (a UV sphere, p = 0.05) and a 0.3 m cube, floating apart.
fn scene() -> Scene {
    let ball = BodyDesc::from_mesh(&TriMesh::uv_sphere(0.2, 16, 32), "ball", 1.0, 0.05).unwrap().with_origin(Vec3::ONE);
    let cube = BodyDesc::cuboid([0.3; 3], 0.05).unwrap().with_origin(Vec3::new(2.0, 1.0, 1.0));
    let mut scene = Scene::new(ball);
    scene.bodies.push(cube);
    scene.forces = Forces { gravity: Vec3::ZERO, ..Forces::default() };
    scene
}

fn volume(mesh: &TriMesh) -> f64 {
    mesh.signed_volume()
}

#[test]
fn at_rest_each_surface_is_its_source_shape_on_both_engines() {
    let scene = scene();
    let ball = TriMesh::uv_sphere(0.2, 16, 32);
    let placed = ball.placed(1.0, Vec3::ONE);
    for sim in common::engines(&scene) {
        let x = sim.positions().unwrap();
        let [s0, s1] = sim.surfaces() else { panic!("one surface per body") };
        let m0 = s0.mesh(&x);
        assert_eq!(m0.triangles.len(), placed.triangles.len());
        let worst = m0.vertices.iter().zip(&placed.vertices).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
        assert!(worst < 1e-5 * 0.4, "a ball vertex is {worst} m off the mesh");
        let cube = s1.mesh(&x);
        let summary = cube.summary();
        assert!(summary.is_closed() && summary.is_consistently_wound(), "{summary:?}");
        assert!((volume(&cube) - 0.027).abs() < 1e-6, "the cube's surface encloses {} m³", volume(&cube));
        let (lo, hi) = cube.bounds();
        assert!(lo.distance(Vec3::new(2.0, 1.0, 1.0)) < 1e-6 && hi.distance(Vec3::new(2.3, 1.3, 1.3)) < 1e-6);
    }
}

/// Moving the particles moves the surface with them: a uniform stretch about the centre by
/// 10 % scales the enclosed volume by 1.1³ (the bindings are affine).
#[test]
fn the_surface_follows_the_particles() {
    let scene = scene();
    for mut sim in common::engines(&scene) {
        let x = sim.positions().unwrap();
        let before = volume(&sim.surfaces()[0].mesh(&x));
        let c = Vec3::new(1.2, 1.2, 1.2);
        let stretched: Vec<Vec3> = x.iter().map(|p| c + (*p - c) * 1.1).collect();
        sim.set_positions(&stretched).unwrap();
        let after = volume(&sim.surfaces()[0].mesh(&sim.positions().unwrap()));
        let ratio = after / before;
        assert!((ratio - 1.331).abs() < 1e-4, "volume ratio {ratio}");
    }
}

/// `export_pieces` writes one OBJ and one GLB per piece; `tobj` and `gltf` read them back with
/// the surface's triangle count and volume, and normals pointing out.
#[test]
fn exported_pieces_read_back_with_the_same_triangles_and_volume() {
    let scene = scene();
    let sim = springcut::Simulation::new(&scene, springcut::Backend::Cpu).unwrap();
    let dir = std::env::temp_dir().join(format!("springcut-export-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let files = sim.export_pieces(&dir).unwrap();
    let pieces = sim.piece_meshes().unwrap();
    assert_eq!(pieces.len(), 2, "two bodies, uncut");
    assert_eq!(files.len(), 4);
    for (n, piece) in pieces.iter().enumerate() {
        let expected = volume(&piece.mesh);
        // OBJ through tobj, closed as read (no welding); GLB through gltf, closed once welded.
        let obj = crate::cut_invariants::check_exported(&dir, n);
        assert_eq!(obj.triangles.len(), piece.mesh.triangles.len());
        assert!((volume(&obj) - expected).abs() < 1e-6 * expected.abs().max(1e-3), "OBJ volume {}", volume(&obj));
        let (glb, normals) = crate::cut_invariants::read_glb(&dir.join(format!("piece-{n}.glb")));
        assert!((volume(&glb) - expected).abs() < 1e-6 * expected.abs().max(1e-3), "GLB volume {}", volume(&glb));
        // Normals point away from the piece's centre (both shapes are convex).
        let centre = glb.vertices.iter().sum::<Vec3>() / glb.vertices.len() as f32;
        let inward = glb.vertices.iter().zip(&normals).filter(|(v, n)| (**v - centre).dot(**n) < 0.0).count();
        assert_eq!(inward, 0, "piece {n}: {inward} normals point in");
    }
}

/// The default view draws the surfaces lit: the ball's pixels cover its silhouette and their
/// brightness varies with the angle to the light (more than a dozen distinct shades).
#[test]
fn surfaces_are_drawn_lit() {
    let ctx = require_gpu!();
    let mut scene = scene();
    scene.bodies.truncate(1);
    let sim = springcut::Simulation::builder().context(ctx).build(&scene).unwrap();
    let mut renderer = Renderer::for_simulation(&sim, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    let view = View { room: false, ..View::new(default_camera(&sim).unwrap(), [240, 180]) };
    let img = renderer.render_image(&sim, &view).unwrap();
    let background = img.pixel(0, 0);
    let body: Vec<[u8; 4]> =
        img.rgba.chunks(4).map(|p| [p[0], p[1], p[2], p[3]]).filter(|p| *p != background).collect();
    assert!(body.len() > 2000, "{} body pixels", body.len());
    let shades: std::collections::BTreeSet<u8> = body.iter().map(|p| p[0]).collect();
    assert!(shades.len() > 12, "{} shades of red: not lit", shades.len());
    // The particles alone (spheres) are a different picture; the surface hides the interior.
    let spheres =
        renderer.render_image(&sim, &View { room: false, ..View::particles(view.camera, [240, 180]) }).unwrap();
    assert_ne!(spheres.rgba, img.rgba);
}

/// Shaded smoothly, the drawn surface has creases where the shape has, and the GPU computes
/// what its CPU twin does: after a horizontal cut through the ball and the cube, on both engines, every drawn
/// point sits where the surface's vertex is and has the normal `Shading::normals` gives at the
/// drawn points; the ball's normals are radial (within its facets' angle), a cube face's are the
/// face's, a cut face's the blade plane's.
#[test]
fn surfaces_are_drawn_smooth_with_creases_and_the_cpu_twins_normals() {
    use springcut::surface::shading::Shading;
    let ctx = require_gpu!();
    let blade =
        springcut::Blade::new(Vec3::new(0.1, 1.13, 0.1), Vec3::new(3.9, 1.13, 0.1), Vec3::new(0.1, 1.13, 3.9), 3.8)
            .unwrap();
    let cpu = springcut::Simulation::new(&scene(), springcut::Backend::Cpu).unwrap();
    let gpu = springcut::Simulation::builder().context(ctx.clone()).build(&scene()).unwrap();
    for mut sim in [cpu, gpu] {
        let engine = sim.engine_choice().engine;
        sim.cut(&blade, springcut::CutMode::Discrete).unwrap();
        let mut renderer = Renderer::new(ctx.clone(), wgpu::TextureFormat::Rgba8UnormSrgb);
        let view = View { room: false, smooth: true, ..View::new(default_camera(&sim).unwrap(), [64, 48]) };
        renderer.render_image(&sim, &view).unwrap();
        let drawn = renderer.drawn_surface_points().unwrap();
        let x = sim.positions().unwrap();
        let mut first = 0;
        for (n, surface) in sim.surfaces().iter().enumerate() {
            let mesh = surface.mesh(&x);
            let shading = Shading::of(&mesh, &surface.cut);
            let at = shading.positions(&mesh);
            let normals = shading.normals(&at);
            // Which of the shaded vertices are on cut faces.
            let mut cut = vec![false; at.len()];
            for (c, &k) in shading.corners.iter().zip(&surface.cut) {
                c.iter().for_each(|&s| cut[s as usize] = k);
            }
            for ((p, normal), cut) in at.iter().zip(&normals).zip(cut) {
                let what = format!("{engine:?}: body {n}'s normal {normal} at {p}");
                if cut {
                    // Flat on the blade's plane, facing down on the upper piece, up on the lower.
                    assert!((p.y - 1.13).abs() < 1e-5 && normal.y.abs() > 1.0 - 1e-6, "{what} on a cut face");
                } else if n == 0 {
                    let radial = (*p - Vec3::splat(1.2)).normalize();
                    assert!(normal.dot(radial) > 0.98, "{what}: not radial");
                } else {
                    // A face's normal: an axis, on the face that axis points out of.
                    let axis = normal.abs().max_position();
                    let d = *p - Vec3::new(2.15, 1.15, 1.15);
                    let on_face = (d[axis] - 0.15 * normal[axis].signum()).abs() < 1e-5;
                    assert!(normal[axis].abs() > 1.0 - 1e-6 && on_face, "{what}: not the face's");
                }
            }
            // The kernel against its twin on the same points (a thin cap triangle turns a
            // rounding difference in its corners into a larger one in its normal).
            let here = &drawn[first..first + at.len()];
            first += at.len();
            let drawn_at: Vec<Vec3> = here.iter().map(|[p, _]| *p).collect();
            for (([p, n], q), m) in here.iter().zip(&at).zip(shading.normals(&drawn_at)) {
                assert!(p.distance(*q) < 1e-5, "{engine:?}: drawn at {p}, the surface's vertex at {q}");
                assert!(n.distance(m) < 1e-5, "{engine:?}: drawn normal {n}, the CPU twin's {m}");
            }
        }
        assert_eq!(drawn.len(), first, "{engine:?}: drawn points");
    }
}
