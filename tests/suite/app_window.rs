//! The real window under a display (Xvfb in CI): scripted input, then the saved last frame and
//! the run's JSON report are checked. Without a display the tests are skipped, unless
//! `SPRINGCUT_REQUIRE_DISPLAY=1` (CI sets it), which makes a missing display a failure.
#![cfg(all(feature = "app", feature = "cli"))]

use std::path::PathBuf;
use std::process::Command;

use glam::{Vec2, Vec3};
use serde_json::Value;
use springcut::interaction::Camera;

use crate::window;

/// Runs `springcut app` on cut-demo for `frames` frames with `script`; returns its report and
/// the path of the screenshot.
fn run_app(name: &str, script: &str, frames: u32) -> (Value, PathBuf) {
    run_app_on("scenes/cut-demo.toml", name, script, frames)
}

/// [`run_app`] on another scene.
fn run_app_on(scene: &str, name: &str, script: &str, frames: u32) -> (Value, PathBuf) {
    let dir = std::env::temp_dir().join(format!("springcut-app-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (shot, report, script_path) = (dir.join("app.png"), dir.join("report.json"), dir.join("script.txt"));
    std::fs::write(&script_path, script).unwrap();
    let report = window::app_report(
        Command::new(env!("CARGO_BIN_EXE_springcut"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            // Its own state directory: the autosave and the crash marker stay out of $HOME.
            .env("XDG_STATE_HOME", dir.join("state"))
            .args(["app", "--scene", scene, "--frames", &frames.to_string()])
            .arg("--script")
            .arg(&script_path)
            .arg("--screenshot")
            .arg(&shot)
            .arg("--report")
            .arg(&report),
        &report,
    );
    (report, shot)
}

/// Grabs the block's centre and drags it 260 pixels to the right over 30 frames.
const DRAG_RIGHT: &str = "1 tool drag\n1 set drag_strength 20000\n2 drag 640 400 900 400 30\n";

fn vec3(v: &Value) -> Vec3 {
    Vec3::new(v[0].as_f64().unwrap() as f32, v[1].as_f64().unwrap() as f32, v[2].as_f64().unwrap() as f32)
}

fn camera(report: &Value) -> (Camera, Vec2) {
    let c = &report["camera"];
    let f = |k: &str| c[k].as_f64().unwrap() as f32;
    let cam = Camera {
        target: vec3(&c["target"]),
        yaw: f("yaw"),
        pitch: f("pitch"),
        distance: f("distance"),
        fov_y: f("fov_y"),
        near: f("near"),
        far: f("far"),
    };
    let v = &report["viewport"];
    (cam, Vec2::new(v[0].as_f64().unwrap() as f32, v[1].as_f64().unwrap() as f32))
}

fn errors_seen(report: &Value) -> Vec<String> {
    report["errors_seen"].as_array().unwrap().iter().map(|e| e.as_str().unwrap().to_string()).collect()
}

#[test]
fn selecting_and_cutting_in_the_window_shows_the_selection_and_two_pieces() {
    require_display!();
    let script = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/scripts/select-and-cut.txt"));
    let (report, shot) = run_app("select", &script.unwrap(), 12);
    assert_eq!(report["selected"].as_array().unwrap().len(), 1, "{report}");
    assert_eq!(report["pieces"], 2, "three blade steps split the block in two: {report}");
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert!(info.width > 100 && info.height > 100);
    // The selected particle (magenta) is on screen, and the body is not one flat colour.
    let pixels: Vec<&[u8]> = buf.chunks(4).collect();
    let magenta = pixels.iter().filter(|p| p[0] > 90 && p[2] > 90 && p[1] < 40).count();
    assert!(magenta > 20, "no selected particle visible ({magenta} magenta pixels)");
    // Both pieces show, in different colours (the palette's first two: orange and violet).
    let orange = pixels.iter().filter(|p| p[0] as i32 > p[2] as i32 + 60 && p[1] > 60).count();
    let violet = pixels.iter().filter(|p| p[2] as i32 > p[0] as i32 + 30 && p[1] > 40).count();
    assert!(orange > 5000 && violet > 5000, "pieces in colour: {orange} orange, {violet} violet pixels");
    let distinct: std::collections::HashSet<[u8; 3]> =
        pixels.iter().map(|p| [p[0] / 32, p[1] / 32, p[2] / 32]).collect();
    assert!(distinct.len() > 8, "the frame is nearly flat: {} colour bins", distinct.len());
}

/// A sideways mouse drag from the block's centre pulls the block along the camera's screen-right
/// direction (by a spring force, so it slides on the frictionless floor), and releasing stops
/// the pull.
#[test]
fn dragging_in_the_window_pulls_the_block_towards_the_cursor() {
    require_display!();
    let (report, _) = run_app("drag", DRAG_RIGHT, 70);
    let (cam, _) = camera(&report);
    let moved = vec3(&report["centroid"]) - vec3(&report["centroid_start"]);
    let right = cam.forward().cross(Vec3::Y).normalize();
    let along = moved.dot(right);
    assert!(along > 0.02, "the block moved {moved} ({along} m to the right): {report}");
    let sideways = (moved - along * right).with_y(0.0).length();
    assert!(sideways < 0.5 * along, "the block moved {moved}, not mostly to the right");
}

/// Three clicks place A, B and D where the rays through the clicked pixels meet the block or
/// the plane through its centre: each point projects back onto its pixel. Then D is grabbed and
/// dragged to another pixel, which changes the blade's direction and nothing else.
#[test]
fn three_clicks_place_the_blade_and_its_direction_point_can_be_moved() {
    require_display!();
    let clicks = [Vec2::new(560.0, 430.0), Vec2::new(760.0, 390.0), Vec2::new(660.0, 230.0)];
    let moved_to = Vec2::new(720.0, 180.0);
    let place = format!(
        "1 tool blade\n2 click {} {}\n3 click {} {}\n4 click {} {}\n5 key space\n",
        clicks[0].x, clicks[0].y, clicks[1].x, clicks[1].y, clicks[2].x, clicks[2].y
    );
    let (placed, _) = run_app("blade", &place, 8);
    let (cam, viewport) = camera(&placed);
    let blade = &placed["blade"];
    for (key, pixel) in ["a", "b", "d"].iter().zip(clicks) {
        let at = cam.project(vec3(&blade[key]), viewport).unwrap();
        assert!(at.distance(pixel) < 1.5, "{key} projects to {at}, clicked {pixel}: {placed}");
    }
    // The predefined blade's points are far from these clicks, so none of them was a grab.
    assert!(vec3(&blade["a"]).distance(Vec3::new(1.4, 1.2, 1.4)) > 0.05);

    let moved = format!("{place}6 drag {} {} {} {} 3\n", clicks[2].x, clicks[2].y, moved_to.x, moved_to.y);
    let (after, _) = run_app("blade-move", &moved, 12);
    let b = &after["blade"];
    assert_eq!(b["a"], blade["a"], "A stays");
    assert_eq!(b["b"], blade["b"], "B stays");
    let at = cam.project(vec3(&b["d"]), viewport).unwrap();
    assert!(at.distance(moved_to) < 1.5, "D projects to {at}, dragged to {moved_to}");
    assert!(vec3(&b["d"]).distance(vec3(&blade["d"])) > 0.05, "D did not move: {after}");
}

/// Values that read as numbers but that the scene cannot take are shown as errors and the last
/// good scene keeps running: a body the scene does not have, a lattice too large for 32-bit
/// indices, and a blade with A = B. (Values no panel field takes, such as zero spacing, are
/// refused when the script is read: `tests/suite/app_script.rs`.)
#[test]
fn bad_panel_values_show_an_error_and_keep_the_scene_running() {
    require_display!();
    let script = "2 set body 3\n5 set spacing 0.0001\n6 key r\n8 set blade_b 1.4 1.2 1.4\n";
    let (report, _) = run_app("bad", script, 12);
    let errors = errors_seen(&report);
    assert_eq!(errors.len(), 3, "{errors:?}");
    assert!(errors[0].contains("set body") && errors[0].contains("from 0 to 0"), "{}", errors[0]);
    assert!(errors[1].contains("too large") && errors[1].contains("spacing"), "{}", errors[1]);
    assert!(errors[2].contains("blade.b") && errors[2].contains("equals A"), "{}", errors[2]);
    assert_eq!(report["particles"], 1331, "the 11³ block still runs");
    let time = report["time"].as_f64().unwrap();
    let demo = springcut::Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cut-demo.toml")).unwrap();
    let frame = demo.sim.substeps as f64 * demo.sim.dt as f64;
    assert!((time - 12.0 * frame).abs() < 1e-6, "the simulation kept stepping every frame: {time} s");
    assert_eq!(vec3(&report["blade"]["b"]), Vec3::new(2.6, 1.2, 2.6), "the last good blade stays");
}

/// The Body panel's Load (its script line, `FRAME mesh SCALE PATH`, is what the button records)
/// makes the block the shipped sphere at the block's spacing and origin; a missing file then
/// shows an error naming it and the ball keeps running; the demo's blade halves the ball.
#[test]
fn loading_a_mesh_in_the_body_panel_replaces_the_body_and_it_cuts() {
    require_display!();
    let script = "2 mesh 0.4 meshes/sphere.obj\n4 mesh 1 meshes/no-such.obj\n\
                  5 tool cut\n5 set blade_step 0.45\n6 key c\n7 key c\n8 key c\n";
    let (report, _) = run_app("mesh", script, 14);
    let ball = springcut::BodyDesc::from_mesh_file(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/sphere.obj"), 0.4, 0.1);
    assert_eq!(report["particles"], ball.unwrap().particle_count().unwrap(), "{report}");
    let errors = errors_seen(&report);
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert!(errors[0].contains("no-such.obj"), "{}", errors[0]);
    assert_eq!(report["pieces"], 2, "the blade along the diagonal halves the ball: {report}");
    let c = vec3(&report["centroid"]);
    assert!(
        (c.x - 1.9).abs() < 0.05 && (c.z - 1.9).abs() < 0.05 && c.y < 0.45,
        "on the floor at the block's place: {c}"
    );
}

/// After the demo cut, E exports both prisms into the export directory the script names: two
/// OBJ and two GLB files, each prism closed as its files are read, with half the block's volume.
#[test]
fn e_exports_the_pieces_after_the_cut() {
    require_display!();
    let dir = std::env::temp_dir().join(format!("springcut-app-export-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cut = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/scripts/select-and-cut.txt"));
    let script = format!("{}10 export-dir {}\n11 key e\n", cut.unwrap(), dir.display());
    let (report, _) = run_app("export", &script, 13);
    assert!(errors_seen(&report).is_empty(), "{report}");
    for n in 0..2 {
        let volume = crate::cut_invariants::check_exported(&dir, n).signed_volume();
        assert!((volume - 0.5).abs() < 0.02, "prism {n} encloses {volume} m³, half the 1 m³ block");
    }
}

/// The app's cut flows as a user drives them, each exported with E: the shipped mesh ball cut
/// paused (Space, then C until through), playing (C every other frame) and with the continuous
/// blade (V); a box meshed as 12 triangles cut paused. Every exported piece is closed as its
/// files are read (no welding), with no zero-area or repeated face, and holds its share of the
/// mesh's volume: within 1 % paused, 3 % once the pieces fell apart.
#[test]
fn cuts_in_the_app_paused_playing_or_continuous_export_closed_pieces() {
    require_display!();
    let sphere =
        springcut::mesh::TriMesh::read(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/sphere.obj")));
    let half_ball = sphere.unwrap().welded().placed(0.4, Vec3::new(1.6, 0.0, 1.6)).signed_volume() / 2.0;
    // A 0.8 m box of 12 triangles on the floor under the ball scene's blade (z = 2), at spacing 0.1.
    let scenes = std::env::temp_dir().join(format!("springcut-app-flows-{}", std::process::id()));
    std::fs::create_dir_all(&scenes).unwrap();
    let cube = springcut::mesh::TriMesh::unit_cube();
    std::fs::write(scenes.join("box.obj"), cube.to_obj("a box of 12 triangles", 6)).unwrap();
    let ball_scene = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/mesh-cut.toml")).unwrap();
    let box_scene = ball_scene
        .replace("mesh = \"../meshes/sphere.obj\"", "mesh = \"box.obj\"")
        .replace("scale = 0.4 ", "scale = 0.8 ")
        .replace("spacing = 0.05", "spacing = 0.1");
    assert!(box_scene.contains("box.obj") && box_scene.contains("scale = 0.8"), "the ball scene's lines changed");
    std::fs::write(scenes.join("box.toml"), box_scene).unwrap();
    let presses =
        |from: u32, every: u32, n: u32| (0..n).map(|k| format!("{} key c\n", from + k * every)).collect::<String>();
    let ball = "scenes/mesh-cut.toml".to_string();
    let flows = [
        ("paused", ball.clone(), format!("1 key space\n2 tool cut\n{}", presses(3, 1, 25)), 30, half_ball, 0.01),
        ("playing", ball.clone(), format!("2 tool cut\n{}", presses(3, 2, 25)), 62, half_ball, 0.03),
        ("continuous", ball, "2 tool cut\n2 set blade_speed 3\n3 key v\n".to_string(), 34, half_ball, 0.03),
        (
            "box",
            scenes.join("box.toml").display().to_string(),
            format!("1 key space\n2 tool cut\n{}", presses(3, 1, 25)),
            30,
            0.256,
            0.01,
        ),
    ];
    for (name, scene, script, frames, share, tolerance) in flows {
        let dir = scenes.join(format!("export-{name}"));
        let script = format!("{script}{frames} export-dir {}\n{} key e\n", dir.display(), frames + 1);
        let (report, _) = run_app_on(&scene, &format!("flow-{name}"), &script, frames + 3);
        assert_eq!(report["pieces"], 2, "{name}: {report}");
        for n in 0..2 {
            let volume = crate::cut_invariants::check_exported(&dir, n).signed_volume();
            assert!((volume / share - 1.0).abs() < tolerance, "{name}: piece {n} encloses {volume} m³ of {share}");
        }
        assert!(!dir.join("piece-2.obj").exists(), "{name}: two pieces only");
    }
}

/// After the demo cut, X over one piece removes it: one piece is left and it keeps running.
#[test]
fn x_removes_the_piece_under_the_cursor() {
    require_display!();
    let cut = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/scripts/select-and-cut.txt"));
    // A drag tool click puts the cursor over the block (and lets go at once), then X.
    let script = format!("{}10 tool drag\n11 click 640 400\n13 key x\n", cut.unwrap());
    let (report, _) = run_app("remove", &script, 16);
    assert_eq!(report["pieces"], 1, "{report}");
    assert!(errors_seen(&report).is_empty(), "{report}");
}

/// Dragging one cube into another pushes it: the bodies collide. The cubes stand side by side
/// along the default camera's right axis (yaw 0.5), so a horizontal screen drag, which moves
/// the grabbed particle along that axis at its depth, runs one into the other: pulled to where
/// the other stands, the dragged cube shoves it out of the way.
#[test]
fn dragging_one_body_into_another_pushes_it() {
    require_display!();
    let right = Vec3::new(0.5f32.cos(), 0.0, -(0.5f32.sin()));
    let (a, b) = (Vec3::new(1.2, 0.0, 2.2), Vec3::new(1.2, 0.0, 2.2) + 1.2 * right);
    let cube = |o: Vec3, name: &str| {
        format!(
            "[[body]]\nname = \"{name}\"\nsize = [0.4, 0.4, 0.4]\nspacing = 0.1\norigin = [{}, {}, {}]\nmaterial = \"rigid\"\n",
            o.x, o.y, o.z
        )
    };
    let text = format!(
        "[room]\nmax = [4.0, 3.0, 4.0]\nfriction = 0.3\n[sim]\ndt = \"auto\"\naccuracy = 0.1\nintegrator = \"symplectic-euler\"\n{}{}",
        cube(a, "pushed"),
        cube(b, "dragged")
    );
    let path = std::env::temp_dir().join(format!("springcut-push-{}.toml", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let scene = path.to_str().unwrap();
    let (report, _) = run_app_on(scene, "push-look", "", 1);
    let (cam, viewport) = camera(&report);
    assert!(cam.forward().cross(Vec3::Y).normalize().distance(right) < 1e-3, "the default camera changed");
    let centres: Vec<Vec3> = report["body_centroids"].as_array().unwrap().iter().map(vec3).collect();
    let pixel = |p: Vec3| cam.project(p, viewport).expect("in view");
    let (pushed, dragged) = (pixel(centres[0]), pixel(centres[1]));
    let script = format!(
        "1 tool drag\n1 set drag_strength 20000\n2 drag {} {} {} {} 40\n",
        dragged.x, dragged.y, pushed.x, dragged.y
    );
    let (report, _) = run_app_on(scene, "push", &script, 60);
    let moved: Vec<Vec3> = report["body_centroids"].as_array().unwrap().iter().map(vec3).collect();
    let shove = (moved[0] - centres[0]).dot(-right);
    assert!(shove > 0.05, "the pushed cube moved {} ({shove} m along the push): {report}", moved[0] - centres[0]);
}

/// The app steps the engine `Auto` picks for the window's adapter (the CPU engine on a software
/// rasteriser such as lavapipe, the GPU engine on hardware) and says why; the Simulation panel's
/// engine switch moves the running scene over and back in the middle of a drag without losing
/// it: the block ends where it ends in a run that never switched.
#[test]
fn the_app_picks_the_faster_engine_and_switches_it_live() {
    require_display!();
    let drag = DRAG_RIGHT;
    let (stay, _) = run_app("engine-stay", drag, 50);
    let reason = stay["engine_reason"].as_str().unwrap();
    match stay["engine"].as_str().unwrap() {
        "cpu" => assert!(reason.contains("software rasteriser"), "{reason}"),
        engine => assert_eq!(engine, "gpu", "{reason}"),
    }
    let (moved, _) = run_app("engine-switch", &format!("{drag}10 engine gpu\n25 engine cpu\n"), 50);
    assert_eq!(moved["engine"], "cpu");
    assert!(errors_seen(&moved).is_empty(), "{:?}", errors_seen(&moved));
    let (a, b) = (vec3(&stay["centroid"]), vec3(&moved["centroid"]));
    assert!(a.distance(vec3(&stay["centroid_start"])) > 0.02, "the drag moves the block");
    assert!(a.distance(b) < 1e-3, "switching engines moved the block: {a} vs {b}");
}

/// The Stats panel claims a rate only for steps the engine computed: a small cube resting on
/// the floor shows its rate while it settles, and "asleep" once it sleeps (before, it showed
/// the rate of steps it skipped).
#[test]
fn the_stats_panel_says_asleep_once_the_body_sleeps() {
    let dir = std::env::temp_dir().join(format!("springcut-app-asleep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("rest.toml");
    std::fs::write(&scene, "[[body]]\nsize = [0.4, 0.4, 0.4]\nspacing = 0.1\norigin = [1.8, 0.05, 1.8]\n").unwrap();
    let scene = scene.to_str().unwrap();
    let (settling, _) = run_app_on(scene, "settling", "", 3);
    let rate = settling["stats_rate"].as_str().unwrap();
    assert!(rate.ends_with("M particle-steps/s") && !rate.contains("asleep"), "{settling}");
    // About 2 s of simulated time (4 000 steps) to sleep; 300 frames are 5 s.
    let (rested, _) = run_app_on(scene, "rested", "", 300);
    assert!(rested["stats_rate"].as_str().unwrap().starts_with("asleep"), "{rested}");
}

/// The Simulation panel's `auto` integrator, as a user picks it: on an undamped lattice cube
/// (no link damping, no drag) whose scene names seed Verlet, choosing `auto` and pressing Reset
/// runs velocity Verlet (second order there, so the fewest steps for the accuracy) and the
/// panel says so and why; a dt set by hand afterwards ends `auto` and keeps its choice.
#[test]
fn the_simulation_panel_runs_and_explains_the_auto_integrator() {
    let dir = std::env::temp_dir().join(format!("springcut-app-auto-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("undamped.toml");
    std::fs::write(
        &scene,
        "[forces]\ndrag = 0.0\n[sim]\ndt = \"auto\"\nintegrator = \"symplectic-euler\"\n[[body]]\n\
         size = [0.4, 0.4, 0.4]\nspacing = 0.1\norigin = [1.8, 0.5, 1.8]\n\
         stiffness = { structural = 1e4, shear = 1e4, bend = 4e3 }\ndamping = 0.0\n",
    )
    .unwrap();
    let scene = scene.to_str().unwrap();
    let (named, _) = run_app_on(scene, "auto-named", "", 2);
    assert_eq!((named["integrator"].as_str(), named["integrator_auto"].as_str()), (Some("symplectic-euler"), Some("")));
    let (auto, _) = run_app_on(scene, "auto-chosen", "1 integrator auto\n2 key r\n", 5);
    assert_eq!(auto["integrator"].as_str(), Some("velocity-verlet"), "{auto}");
    let line = auto["integrator_auto"].as_str().unwrap();
    assert!(line.starts_with("auto: velocity-verlet (") && line.contains("symplectic-euler"), "{line}");
    assert!(auto["dt"].as_f64().unwrap() > named["dt"].as_f64().unwrap(), "fewer, longer steps: {auto}");
    let (by_hand, _) = run_app_on(scene, "auto-by-hand", "1 integrator auto\n2 set dt 0.001\n3 key r\n", 6);
    assert_eq!(
        (by_hand["integrator"].as_str(), by_hand["integrator_auto"].as_str()),
        (Some("symplectic-euler"), Some("")),
        "{by_hand}"
    );
    assert_eq!(by_hand["error"], Value::Null, "{by_hand}");
}
