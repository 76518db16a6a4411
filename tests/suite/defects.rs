//! Defects a new user hit, each as they met it: the throughput of a resumed or sleeping run,
//! outputs checked before the run, a closed stdout, a snapshot holding NaN, the mesh summary's
//! units and checks (repeated faces, a spacing past the mesh, a negative PLY index, the
//! directory a mesh path starts at).
#![cfg(feature = "cli")]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use glam::Vec3;
use springcut::mesh::TriMesh;
use springcut::{Backend, BodyDesc, Error, Scene, Simulation};
use springcut_cli::bench::HeadlessRun;

use crate::common;

use crate::common::{json, springcut};

/// A fresh directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("springcut-defects-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn text(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A 5³ cube dropped 5 cm: it rests within a few simulated seconds (as in `economy`).
fn settled() -> Simulation {
    let body = BodyDesc::cuboid([0.4, 0.4, 0.4], 0.1).unwrap().with_origin(Vec3::new(1.8, 0.05, 1.8));
    let mut sim = Simulation::new(&Scene::new(body), Backend::Cpu).unwrap();
    while !sim.is_resting() {
        assert!(sim.time() < 20.0, "the small drop did not come to rest");
        sim.step(50).unwrap();
    }
    sim
}

#[test]
fn a_resumed_run_reports_only_the_steps_it_took() {
    let dir = scratch("resume");
    let snap = dir.join("a.snap");
    let save = ["run", "--scene", "scenes/cube-drop.toml", "--steps", "200", "--backend", "cpu", "--save", text(&snap)];
    let (code, _, err) = springcut(&save);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = springcut(&["run", "--resume", text(&snap), "--steps", "1", "--backend", "cpu", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!((v["steps"].as_u64(), v["steps_requested"].as_u64()), (Some(1), Some(1)), "{v}");
    let (code, out, err) = springcut(&["run", "--resume", text(&snap), "--steps", "1", "--backend", "cpu"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("stepping   1 steps") && out.contains("to t = "), "{out}");
}

#[test]
fn a_sleeping_body_claims_no_throughput() {
    let run = HeadlessRun::of(settled(), 500).unwrap();
    assert_eq!((run.steps, run.computed), (500, 0));
    assert_eq!(run.particle_steps_per_s(), None, "no step was computed");
    assert_eq!(run.report().unwrap().particle_steps_per_s, None);
    // Through the binary: resumed asleep, it says so instead of a rate.
    let dir = scratch("asleep");
    let snap = dir.join("rest.snap");
    settled().snapshot().unwrap().write_to(&snap).unwrap();
    let (code, out, err) = springcut(&["run", "--resume", text(&snap), "--steps", "300", "--backend", "cpu"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("stepping   300 steps") && out.contains("asleep"), "{out}");
    assert!(!out.contains("particle-steps/s"), "{out}");
    let (_, out, _) = springcut(&["run", "--resume", text(&snap), "--steps", "300", "--backend", "cpu", "--json"]);
    let v = json(&out);
    assert!(v["steps_computed"] == 0 && v["particle_steps_per_s"].is_null(), "{v}");
}

/// Whether this process may write where permissions say it may not (root).
fn permissions_bite(dir: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o555)).unwrap();
    std::fs::write(dir.join("probe"), b"").is_err()
}

#[test]
fn save_and_export_destinations_are_checked_before_the_run() {
    let dir = scratch("outputs");
    let file = dir.join("afile");
    std::fs::write(&file, b"in the way").unwrap();
    // Far more steps than the test could wait for: a refusal must come before them.
    let long = ["--scene", "scenes/cube-drop.toml", "--steps", "100000000", "--backend", "cpu"];
    for command in ["run", "cut"] {
        let base: Vec<&str> = match command {
            "run" => [&["run"][..], &long].concat(),
            _ => vec!["cut", "--scene", "scenes/cut-demo.toml", "--backend", "cpu", "--after", "1e6"],
        };
        let under_file = file.join("x.snap");
        let (code, _, err) = springcut(&[&base[..], &["--save", text(&under_file)]].concat());
        assert_eq!(code, 2, "{command} --save: {err}");
        assert!(err.contains("afile` is a file") && !err.contains("does not exist"), "{command} --save: {err}");
        let (code, _, err) = springcut(&[&base[..], &["--export", text(&file.join("out"))]].concat());
        assert_eq!(code, 2, "{command} --export: {err}");
        assert!(err.contains("afile` is a file"), "{command} --export: {err}");
    }
    let locked = dir.join("locked");
    std::fs::create_dir(&locked).unwrap();
    if !permissions_bite(&locked) {
        eprintln!("skipping the read-only directory: this user writes there anyway (root)");
        return;
    }
    for (flag, path) in [("--save", locked.join("x.snap")), ("--export", locked.join("out"))] {
        let (code, _, err) = springcut(&[&["run"][..], &long, &[flag, text(&path)]].concat());
        assert_eq!(code, 2, "{flag}: {err}");
        assert!(err.contains("locked") && err.to_lowercase().contains("permission"), "{flag}: {err}");
    }
    let (code, _, err) = springcut(&[&["run"][..], &long, &["--export", text(&locked)]].concat());
    assert_eq!(code, 2, "--export into the read-only directory itself: {err}");
}

#[test]
fn a_closed_stdout_ends_quietly_and_still_saves() {
    use std::os::unix::process::ExitStatusExt;
    let dir = scratch("pipe");
    let snap = dir.join("kept.snap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_springcut"))
        .args(["run", "--scene", "scenes/cube-drop.toml", "--steps", "300", "--backend", "cpu", "--save", text(&snap)])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // `| head -0`: the reader goes before the first line is written.
    drop(child.stdout.take());
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let status = child.wait().unwrap();
    assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{err}");
    assert!(status.success() || status.signal() == Some(13), "{status:?}: {err}");
    assert!(snap.is_file(), "the snapshot asked for is written whoever reads stdout");
}

/// CRC-32 (IEEE), the snapshot header's checksum.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { (c >> 1) ^ 0xEDB8_8320 } else { c >> 1 };
        }
    }
    !c
}

/// A snapshot file of `scene` after 10 steps whose particle 0 has a NaN x, its checksum made
/// valid again (as an edit or a bad writer would leave it), written to `path`.
fn nan_snapshot(scene: &Scene, path: &Path) {
    let mut sim = Simulation::new(scene, Backend::Cpu).unwrap();
    sim.step(10).unwrap();
    let snapshot = sim.snapshot().unwrap();
    assert!(snapshot.is_finite());
    let mut bytes = snapshot.to_bytes().unwrap();
    // Every particle's x, as the body stores them (four little-endian bytes each).
    let pattern: Vec<u8> = sim.positions().unwrap().iter().flat_map(|p| p.x.to_le_bytes()).collect();
    let at: Vec<usize> =
        (0..bytes.len() - pattern.len()).filter(|&i| bytes[i..i + pattern.len()] == pattern[..]).collect();
    assert_eq!(at.len(), 1, "the positions are found once");
    bytes[at[0]..at[0] + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let crc = crc32(&bytes[24..]);
    bytes[20..24].copy_from_slice(&crc.to_le_bytes());
    std::fs::write(path, &bytes).unwrap();
}

#[test]
fn a_snapshot_with_a_nan_position_and_a_valid_checksum_is_refused() {
    let dir = scratch("nan");
    let path = dir.join("nan.snap");
    nan_snapshot(&common::scene("cube-drop.toml"), &path);
    let e = springcut::Snapshot::read_from(&path).unwrap_err();
    assert!(matches!(e, Error::Snapshot { .. }), "{e}");
    let (code, _, err) = springcut(&["run", "--resume", text(&path), "--steps", "10", "--backend", "cpu"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nan.snap") && err.contains("positions") && err.contains("NaN"), "{err}");
    assert!(!err.contains("try dt"), "refused when read, not run into a divergence: {err}");
}

/// The app offered a crashed session's NaN autosave, went back to it on every divergence and
/// autosaved it again: now the recovery is refused, naming the file, the app runs on from its
/// scene, and what it autosaves on closing is finite.
#[cfg(feature = "app")]
#[test]
fn the_app_neither_recovers_nor_keeps_a_nan_state() {
    require_display!();
    let dir = crate::window::fresh_dir("defects", "nan-recovery");
    let state = dir.join("state/springcut");
    std::fs::create_dir_all(&state).unwrap();
    let recovery = state.join("recovery.snapshot");
    nan_snapshot(&common::scene("cut-demo.toml"), &recovery);
    // The marker of a session that is gone: a crash.
    std::fs::write(state.join("running"), "4194999").unwrap();
    let (report, script) = (dir.join("report.json"), dir.join("script.txt"));
    std::fs::write(&script, "1 engine cpu\n1 recover yes\n").unwrap();
    let mut app = Command::new(env!("CARGO_BIN_EXE_springcut"));
    app.current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("XDG_STATE_HOME", dir.join("state"))
        .args(["app", "--scene", "scenes/cut-demo.toml", "--frames", "3", "--script"])
        .arg(&script)
        .arg("--report")
        .arg(&report);
    let report = crate::window::app_report(&mut app, &report);
    let seen: Vec<&str> = report["errors_seen"].as_array().unwrap().iter().filter_map(|e| e.as_str()).collect();
    assert!(seen.iter().any(|e| e.contains("recovery.snapshot") && e.contains("not finite")), "{report}");
    assert_eq!(report["steps"], 3 * crate::window::cut_demo_steps_per_frame(), "it ran on from the scene: {report}");
    assert!(report["centroid"].as_array().unwrap().iter().all(|c| c.as_f64().is_some_and(f64::is_finite)), "{report}");
    assert!(springcut::Snapshot::read_from(&recovery).unwrap().is_finite(), "the closing autosave is finite");
}

/// A scene of one mesh body (`mesh`, relative to the scene's directory) at `spacing`.
fn mesh_scene(dir: &Path, mesh: &str, scale: f32, spacing: f32) -> PathBuf {
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        format!(
            "[[body]]\nmesh = \"{mesh}\"\nscale = {scale}\nspacing = {spacing}\norigin = [1.5, 0.0, 1.5]\nmaterial = \
             \"soft\"\n"
        ),
    )
    .unwrap();
    scene
}

#[test]
fn the_mesh_summary_gives_the_scaled_volume_in_cubic_metres() {
    let dir = scratch("units");
    std::fs::write(dir.join("box.obj"), TriMesh::unit_cube().to_obj("", 6)).unwrap();
    let scene = mesh_scene(&dir, "box.obj", 0.5, 0.05);
    let (code, out, err) = springcut(&["run", "--scene", text(&scene), "--steps", "1", "--backend", "cpu"]);
    assert_eq!(code, 0, "{err}");
    let line = out.lines().find(|l| l.starts_with("mesh ")).unwrap_or_else(|| panic!("{out}"));
    assert!(line.contains("volume 1.2500e-1 m³") && !line.contains("units of the file"), "{line}");
}

#[test]
fn repeated_faces_are_dropped_with_a_warning() {
    let cube = TriMesh::unit_cube();
    let clean = BodyDesc::from_mesh(&cube, "box", 1.0, 0.1).unwrap().particle_count().unwrap();
    assert_eq!(clean, 1000);
    let mut twice = cube.clone();
    twice.triangles.extend_from_slice(&cube.triangles[..2]);
    let mut double_sided = cube.clone();
    double_sided.triangles.extend(cube.triangles.iter().map(|t| [t[0], t[2], t[1]]));
    for (name, mesh) in [("a face twice", &twice), ("every face both ways", &double_sided)] {
        let body = BodyDesc::from_mesh(mesh, "box", 1.0, 0.1).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(body.particle_count().unwrap(), clean, "{name}");
        let report = body.mesh_report().unwrap().unwrap();
        assert!(report.summary.is_closed(), "{name}: {}", report.summary);
        assert!(report.repeated_warning().is_some(), "{name}");
    }
    // The voxelizer alone, as a library caller uses it, drops them too.
    let voxels = springcut::mesh::voxelize(&double_sided, 0.1, "box").unwrap();
    assert_eq!(voxels.particles() as u64, clean);
    let dir = scratch("repeated");
    std::fs::write(dir.join("box.obj"), twice.to_obj("", 6)).unwrap();
    let scene = mesh_scene(&dir, "box.obj", 1.0, 0.1);
    let (code, out, err) = springcut(&["run", "--scene", text(&scene), "--steps", "1", "--backend", "cpu"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("1000 particles"), "{out}");
    assert!(err.contains("2 exact duplicates") && err.contains("dropped"), "{err}");
}

#[test]
fn a_spacing_past_the_mesh_is_refused_naming_spacing_and_the_size() {
    let e = BodyDesc::from_mesh(&TriMesh::unit_cube(), "box", 0.1, 0.2).unwrap_err();
    let Error::InvalidField { field, message } = &e else { panic!("{e}") };
    assert!(field.ends_with("spacing"), "{e}");
    assert!(message.contains("0.1000 × 0.1000 × 0.1000 m") && message.contains("at most 0.0500"), "{e}");
    let dir = scratch("coarse");
    std::fs::write(dir.join("box.obj"), TriMesh::unit_cube().to_obj("", 6)).unwrap();
    let (code, _, err) = springcut(&["run", "--scene", text(&mesh_scene(&dir, "box.obj", 0.1, 0.2)), "--steps", "1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("body[0].spacing"), "{err}");
}

#[test]
fn a_negative_ply_index_is_shown_as_negative() {
    let dir = scratch("ply");
    let path = dir.join("bad.ply");
    let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
               element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n";
    std::fs::write(&path, ply).unwrap();
    let e = TriMesh::read(&path).unwrap_err().to_string();
    assert!(e.contains("bad.ply") && e.contains("-1") && e.contains("negative"), "{e}");
    assert!(!e.contains("4294967295"), "{e}");
}

#[test]
fn a_missing_mesh_names_the_scene_directory_it_was_looked_for_in() {
    let dir = scratch("missing");
    let scene = mesh_scene(&dir, "nothere.obj", 1.0, 0.1);
    let e = Scene::from_file(&scene).unwrap_err().to_string();
    assert!(e.contains("nothere.obj") && e.contains("scene file's directory"), "{e}");
    assert!(e.contains(text(&dir)) && !e.contains("current directory"), "{e}");
}
