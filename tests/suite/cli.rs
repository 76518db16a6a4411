//! The `springcut` binary: JSON output fields, the cut experiment, and errors as exit codes.
#![cfg(feature = "cli")]

use std::process::Command;

use crate::common::{json, springcut};

#[test]
fn run_json_has_every_field() {
    let (code, out, err) =
        springcut(&["run", "--scene", "scenes/cube-drop.toml", "--steps", "50", "--backend", "cpu", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    for key in [
        "particles",
        "springs",
        "steps",
        "dt",
        "integrator",
        "backend",
        "adapter",
        "seconds",
        "particle_steps_per_s",
        "centroid",
        "kinetic_energy",
        "elastic_energy",
        "gravity_energy",
        "finite",
        "contacts",
        "max_penetration",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    assert_eq!(v["particles"], 1000);
    assert_eq!(v["springs"], 9960);
    assert_eq!(v["finite"], true);
    assert_eq!(v["meshes"], serde_json::json!([]), "a cuboid has no mesh report");
}

/// `run --export DIR` writes the body's surface as OBJ and GLB; a file in the way is refused
/// before the run, naming it.
#[test]
fn run_export_writes_each_piece_as_obj_and_glb() {
    let dir = std::env::temp_dir().join(format!("springcut-cli-export-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().unwrap();
    let (code, stdout, err) =
        springcut(&["run", "--scene", "scenes/cube-drop.toml", "--steps", "20", "--backend", "cpu", "--export", out]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("export     1 pieces"), "{stdout}");
    let (models, _) = tobj::load_obj(dir.join("piece-0.obj"), &tobj::GPU_LOAD_OPTIONS).unwrap();
    // A 10³ cube's six faces: 6 × 9² quads, two triangles each.
    assert_eq!(models[0].mesh.indices.len(), 3 * 6 * 81 * 2);
    let glb = gltf::Gltf::from_slice(&std::fs::read(dir.join("piece-0.glb")).unwrap()).unwrap();
    assert_eq!(glb.meshes().count(), 1);
    let file = dir.join("piece-0.obj");
    let (code, _, err) = springcut(&["run", "--scene", "scenes/cube-drop.toml", "--export", file.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("write exported pieces") && err.contains("piece-0.obj"), "{err}");
}

/// The shipped mesh scene end to end: the blade halves the ball (it stands centred on the
/// blade's plane, between two lattice layers), the JSON names what was read and made, and
/// `--export` writes the two halves, each enclosing about half the ball (read back by `tobj`).
#[test]
fn cut_on_the_mesh_scene_halves_the_ball_and_reports_the_mesh() {
    let dir = std::env::temp_dir().join(format!("springcut-cli-cut-export-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let args = ["--scene", "scenes/mesh-cut.toml", "--backend", "cpu", "--step", "0.1", "--after", "0.05", "--json"];
    let (code, out, err) = springcut(&[&["cut"][..], &args, &["--export", dir.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    let mesh = &v["meshes"][0];
    assert!(mesh["name"].as_str().unwrap().ends_with("meshes/sphere.obj"), "the file read: {v}");
    assert_eq!(mesh["summary"]["open_edges"], 0, "the shipped sphere is closed: {v}");
    // The scaled unit sphere's volume, 4/3 π 0.4³ m³, less what its flat facets cut off.
    let volume = mesh["summary"]["volume"].as_f64().unwrap();
    let ball = 4.0 / 3.0 * std::f64::consts::PI * 0.4f64.powi(3);
    assert!(volume < ball && volume > 0.98 * ball, "mesh volume {volume} m³ vs the ball's {ball} m³");
    let particles = mesh["particles"].as_u64().unwrap();
    assert_eq!(v["pieces"], 2, "{v}");
    let halves: Vec<u64> =
        v["piece_reports"].as_array().unwrap().iter().map(|r| r["particles"].as_u64().unwrap()).collect();
    assert_eq!(halves, vec![particles / 2, particles / 2], "{v}");
    assert!(v["links_cut"].as_u64().unwrap() > 0, "{v}");
    for n in 0..2 {
        // Closed as the files are read (the blade's plane z = 2 is the ball's symmetry plane and
        // holds mesh vertices), no zero-area or repeated face.
        let obj = crate::cut_invariants::check_exported(&dir, n);
        let enclosed = obj.signed_volume();
        // Half the mesh's volume, less what 0.05 s of falling apart deforms.
        assert!((enclosed / (volume / 2.0) - 1.0).abs() < 0.05, "piece {n} encloses {enclosed} m³ of {volume} m³");
        assert!(dir.join(format!("piece-{n}.glb")).is_file());
    }
    assert!(!dir.join("piece-2.obj").exists(), "two pieces only");
}

#[test]
fn size_override_grows_the_cube_and_the_room() {
    let (code, out, err) = springcut(&[
        "run",
        "--scene",
        "scenes/cube-drop.toml",
        "--steps",
        "5",
        "--backend",
        "cpu",
        "--size",
        "48",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(v["particles"], 48 * 48 * 48);
    // Centred in x and z of the (grown) room, still 0.5 m above the floor.
    let c = v["centroid"].as_array().unwrap();
    assert!((c[1].as_f64().unwrap() - (0.5 + 4.7 / 2.0)).abs() < 0.01, "{c:?}");
}

#[test]
fn cut_json_reports_both_prisms() {
    let (code, out, err) = springcut(&[
        "cut",
        "--scene",
        "scenes/cut-demo.toml",
        "--backend",
        "cpu",
        "--after",
        "0.1",
        "--material",
        "soft",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(v["pieces"], 2);
    let reports = v["piece_reports"].as_array().unwrap();
    assert_eq!(reports.len(), 2);
    for r in reports {
        assert!(r["displacement"].is_number() && r["shape_error"].is_number() && r["particles"].is_number());
    }
    for key in ["links_cut", "links_tested", "particles_tested"] {
        assert!(v[key].as_u64().unwrap() > 0, "{key}: {v}");
    }
}

/// `cut --material` takes every preset, with its density (cut-demo, `dt = "auto"`); on
/// cube-drop, whose lattice-form body gives 1 kg per particle, a physical preset used to keep
/// that mass and be refused (`body[0].mass: an elastic material's mass is its density ...`).
#[test]
fn regression_cut_material_takes_every_preset_with_its_density() {
    let run = |scene: &str, blade: &str, name: &str| {
        let (code, out, err) = springcut(&[
            "cut",
            "--scene",
            scene,
            "--backend",
            "cpu",
            "--blade",
            blade,
            "--after",
            "0.05",
            "--material",
            name,
            "--json",
        ]);
        assert_eq!(code, 0, "{scene} --material {name}: {err}");
        let v = json(&out);
        assert!(v["links_cut"].as_u64().unwrap() > 0, "{scene} --material {name}: {v}");
    };
    for &name in springcut::Material::PRESETS {
        run("scenes/cut-demo.toml", "1.4,1.2,1.4,2.6,1.2,2.6,2,2,2,0.2", name);
    }
    run("scenes/cube-drop.toml", "1.4,1.6,1.4,2.6,1.6,2.6,2,2.4,2,0.2", "very-soft");
}

/// Collisions are on by default: a horizontal blade through the settled block leaves its top
/// half standing on the bottom half (the blade's edge runs along x in front of the block and
/// moves edge first through it towards +z, away from D, between the lattice planes at 0.4 and
/// 0.5 m).
#[test]
fn cut_with_a_horizontal_blade_leaves_the_top_resting_on_the_bottom() {
    let (code, out, err) = springcut(&[
        "cut",
        "--scene",
        "scenes/cut-demo.toml",
        "--backend",
        "cpu",
        "--blade",
        "1.3,0.45,1.4,2.7,0.45,1.4,1.3,0.45,0.4,0.2",
        "--settle",
        "3",
        "--after",
        "5",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(v["pieces"], 2, "{v}");
    for r in v["piece_reports"].as_array().unwrap() {
        // Neither half falls or slides: both stay within 1 cm of where the cut left them.
        assert!(r["displacement"].as_f64().unwrap() < 0.01, "{r}");
        assert!(r["shape_error"].as_f64().unwrap() < 1e-3, "{r}");
    }
}

#[test]
fn cut_with_a_degenerate_blade_is_an_error_naming_the_field() {
    let (code, _, err) =
        springcut(&["cut", "--scene", "scenes/cut-demo.toml", "--backend", "cpu", "--blade", "1,1,1,1,1,1,0,2,0,0.1"]);
    assert_eq!(code, 2);
    assert!(err.contains("blade.b"), "{err}");
}

#[test]
fn divergence_exits_with_status_3_and_the_suggestion() {
    let (code, out, err) =
        springcut(&["run", "--scene", "scenes/cube-drop.toml", "--dt", "5e-3", "--backend", "cpu", "--json"]);
    assert_eq!(code, 3, "{err}");
    assert_eq!(json(&out)["finite"], false);
    assert!(err.contains("diverged") && err.contains("try dt"), "{err}");
}

#[test]
fn bad_scene_is_an_error_not_a_panic() {
    let (code, _, err) = springcut(&["run", "--scene", "no/such.toml"]);
    assert_eq!(code, 2);
    assert!(err.contains("no/such.toml") && !err.contains("panicked"), "{err}");
}

/// `bench --json`: the host's copy bandwidth, the resting case (cube-drop's cube asleep costs
/// well under 5 % of it falling) and a line per size with memory, traffic and bandwidth.
#[test]
fn bench_reports_the_resting_case_and_the_traffic_of_a_step() {
    let (code, out, err) = springcut(&[
        "bench",
        "--sizes",
        "8",
        "--backends",
        "cpu",
        "--integrators",
        "seed-verlet,velocity-verlet",
        "--seconds",
        "0.2",
        "--collisions",
        "off",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<serde_json::Value> = out.lines().map(json).collect();
    let case = |name: &'static str| lines.iter().find(|v| v["case"] == name).unwrap_or_else(|| panic!("no {name}"));
    assert!(case("memory")["host_copy_gb_s"].as_f64().unwrap() > 0.0);
    let resting = case("resting");
    let ratio = resting["ratio_to_active"].as_f64().unwrap();
    assert!(ratio <= 0.05, "resting costs {ratio} of active: {resting}");
    assert!(resting["asleep_after_s"].as_f64().unwrap() > 0.5, "it fell and bounced first: {resting}");
    let sized: Vec<_> = lines.iter().filter(|v| v.get("case").is_none()).collect();
    assert_eq!(sized.len(), 2, "one line per integrator: {out}");
    for v in &sized {
        assert_eq!(v["particles"], 512);
        assert_eq!(v["bytes_per_particle"], 56, "the CPU engine's arrays: {v}");
        assert!(v["bandwidth_gb_s"].as_f64().unwrap() > 0.0, "{v}");
    }
    // Velocity Verlet's second kick moves more bytes per step.
    let traffic = |i: &str| sized.iter().find(|v| v["integrator"] == i).unwrap()["traffic_per_particle_step"].as_u64();
    assert!(traffic("velocity-verlet") > traffic("seed-verlet"));
}

#[test]
fn size_zero_is_an_error_naming_the_flag() {
    let (code, _, err) =
        springcut(&["run", "--scene", "scenes/cube-drop.toml", "--steps", "1", "--backend", "cpu", "--size", "0"]);
    assert_eq!(code, 2);
    assert!(err.contains("`--size` must be at least 1 particle per side"), "{err}");
}

/// The library names its own arguments; the command line words them as the flags they came from.
#[test]
fn bad_experiment_and_image_values_name_their_flags() {
    let cut = |flag: &str| {
        let arg = format!("{flag}=-1");
        springcut(&["cut", "--scene", "scenes/cut-demo.toml", "--backend", "cpu", &arg])
    };
    for flag in ["--settle", "--after", "--sweep"] {
        let (code, _, err) = cut(flag);
        assert_eq!(code, 2, "{flag}: {err}");
        assert!(err.contains(&format!("`{flag}` must be")), "{flag}: {err}");
    }
    let out = std::env::temp_dir().join(format!("springcut-zero-{}.png", std::process::id()));
    let (code, _, err) = springcut(&[
        "render",
        "--scene",
        "scenes/cube-drop.toml",
        "--backend",
        "cpu",
        "--width",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("`--width/--height` must be 1..=8192 pixels"), "{err}");
}

/// The flags take the library's names (`FromStr`), and `--help` lists them.
#[test]
fn help_lists_every_name_the_flags_accept() {
    for (command, names) in [
        ("run", springcut::Integrator::NAMES),
        ("run", springcut::Backend::NAMES),
        ("cut", springcut::Material::PRESETS),
        ("cut", springcut::CutMode::NAMES),
        ("bench", springcut_cli::bench::Collisions::NAMES),
    ] {
        let (code, out, err) = springcut(&[command, "--help"]);
        assert_eq!(code, 0, "{err}");
        let listed = format!("[possible values: {}]", names.join(", "));
        assert!(out.contains(&listed), "`{command} --help` lacks {listed}:\n{out}");
    }
}

/// Every `bench` mode's lines keep their fields (scripts read them by name).
#[test]
fn bench_lines_keep_their_fields() {
    let mut lines = Vec::new();
    for mode in ["--cut", "--pick", "--profile", "--collisions=both"] {
        let (code, out, err) = springcut(&["bench", "--sizes", "4", "--backends", "cpu", "--seconds", "0.05", mode]);
        assert_eq!(code, 0, "{mode}: {err}");
        lines.extend(out.lines().map(json));
    }
    // The frame is drawn on the GPU engine's device only.
    let (code, out, err) = springcut(&["bench", "--sizes", "4", "--backends", "gpu", "--seconds", "0.05", "--frame"]);
    assert_eq!(code, 0, "--frame: {err}");
    lines.extend(out.lines().map(json));
    for (case, fields) in [
        ("cut", "adapter,backend,case,culling,links_tested,particles,particles_tested,repeats,seconds_per_blade_step"),
        (
            "cut_advancing",
            "backend,case,culling_speedup,links_cut,particles,pieces,seconds_per_blade_step,surface_seconds_per_blade_step,surface_to_cut",
        ),
        (
            "cut_surface",
            "backend,case,particles,seconds_per_blade_step,steps,surface_seconds_per_blade_step,surface_to_cut,triangles,triangles_after",
        ),
        ("pick", "adapter,backend,case,hit,particles,repeats,seconds_per_pick"),
        ("profile", "backend,case,kernel,particles,share,us"),
        ("contacts", "backend,case,contacts,integrator,interleaved_ratio_to_without,particles,ratio_to_without"),
        (
            "frame",
            "adapter,case,ms_with_particles,ms_with_smooth,ms_with_surface,ms_without_bodies,particles,rounds,smooth_share,substeps,surface_share,triangles",
        ),
    ] {
        let line = lines.iter().find(|v| v["case"] == case).unwrap_or_else(|| panic!("no {case} line"));
        let mut keys: Vec<&str> = line.as_object().expect("an object").keys().map(String::as_str).collect();
        keys.sort();
        assert_eq!(keys.join(","), fields, "{line}");
    }
}

/// As [`springcut`], in `dir`, without a display whatever the machine has (the app falls back
/// to its headless demo).
fn springcut_headless_in(dir: &std::path::Path, args: &[&str]) -> (i32, String, String) {
    let runtime = std::env::temp_dir().join("springcut-cli-xdg");
    std::fs::create_dir_all(&runtime).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_springcut"))
        .args(args)
        .current_dir(dir)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .env("XDG_RUNTIME_DIR", runtime)
        .output()
        .expect("springcut runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// A fresh, empty directory under the system's temporary one.
fn fresh_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("springcut-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn scene_path(name: &str) -> String {
    format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// Every output path and input file used to fail with "cannot read scene file", some only
/// after the work was done. Each names its operation, path and fix now, before any work: the
/// commands below print nothing to stdout (a late check would print the cut or the frames).
#[test]
fn io_errors_name_the_operation_and_the_fix_before_any_work() {
    let dir = fresh_dir("io");
    let missing = dir.join("no/such/dir");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let (m, d, f) = (missing.to_str().unwrap(), dir.to_str().unwrap(), file.to_str().unwrap());
    let png = format!("{m}/x.png");
    let json = format!("{m}/r.json");
    let cases: Vec<(Vec<&str>, String, &str)> = vec![
        (
            vec!["render", "--scene", "scenes/cut-demo.toml", "--backend", "cpu", "--cut", "--out", &png],
            format!("cannot write image `{png}`"),
            "create the directory",
        ),
        (
            vec!["render", "--scene", "scenes/cut-demo.toml", "--backend", "cpu", "--cut", "--out", d],
            format!("cannot write image `{d}`"),
            "name a file inside it",
        ),
        (vec!["study", "--quick", "--out", f], format!("cannot write study output `{f}`"), "name a directory"),
        (
            vec!["study", "--replot", "--out", d],
            format!("cannot read study results `{d}/study.json`"),
            "run that first",
        ),
        (
            vec!["app", "--frames", "2", "--screenshot", &png],
            format!("cannot write image `{png}`"),
            "create the directory",
        ),
        (
            vec!["app", "--frames", "2", "--report", &json],
            format!("cannot write report `{json}`"),
            "create the directory",
        ),
        (vec!["app", "--frames", "2", "--script", &png], format!("cannot read script `{png}`"), "check the path"),
    ];
    for (args, what, fix) in cases {
        let (code, out, err) = springcut_headless_in(std::path::Path::new(env!("CARGO_MANIFEST_DIR")), &args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(&what) && err.contains(fix), "{args:?}: {err}");
        assert!(!err.contains("scene file"), "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?} did work before refusing: {out}");
    }
}

#[test]
fn frames_zero_is_refused_naming_the_flag() {
    let (code, out, err) =
        springcut_headless_in(std::path::Path::new(env!("CARGO_MANIFEST_DIR")), &["app", "--frames", "0"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("`--frames` must be at least 1"), "{err}");
    assert!(out.is_empty(), "{out}");
}

/// Without a display the app used to ignore `--screenshot`, `--report` and `--size` and
/// overwrite `./cut-demo.png` whatever the scene: it honours them now and writes nothing else.
#[test]
fn headless_app_honours_its_flags_and_writes_only_the_files_named() {
    let dir = fresh_dir("headless");
    let demo = scene_path("cut-demo.toml");
    let (code, out, err) = springcut_headless_in(
        &dir,
        &["app", "--scene", &demo, "--frames", "2", "--size", "6", "--screenshot", "shot.png", "--report", "r.json"],
    );
    assert_eq!(code, 0, "{err}");
    assert!(!out.contains(".cargo") && !out.contains(".rs:"), "a build path in the message: {out}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("r.json")).unwrap()).unwrap();
    assert_eq!(report["particles"], 216, "--size 6: {report}");
    assert_eq!(report["frames"], 2, "{report}");
    let png = std::fs::read(dir.join("shot.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let mut files: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    files.sort();
    assert_eq!(files, ["r.json", "shot.png"]);
    // Nothing named, nothing written.
    let (code, _, err) = springcut_headless_in(&dir, &["app", "--scene", &demo, "--frames", "1"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2, "a file nobody named appeared");
}

/// A copy of cut-demo whose fixed dt diverges within a few steps.
fn diverging_scene() -> std::path::PathBuf {
    let text = std::fs::read_to_string(scene_path("cut-demo.toml")).unwrap();
    let text = text.replace("dt = \"auto\"", "dt = 5e-2").replace("accuracy = 0.1", "");
    let path = fresh_dir("diverging").join("diverging.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Divergence exited 2 in `cut` and `render` but 3 in `run`: one status, whatever the command.
#[test]
fn divergence_exits_with_status_3_in_every_command() {
    let scene = diverging_scene();
    let scene = scene.to_str().unwrap();
    let png = fresh_dir("diverging-png").join("x.png");
    for args in [
        vec!["run", "--scene", scene, "--steps", "200", "--backend", "cpu"],
        vec!["cut", "--scene", scene, "--backend", "cpu", "--after", "5"],
        vec!["render", "--scene", scene, "--backend", "cpu", "--steps", "200", "--out", png.to_str().unwrap()],
    ] {
        let (code, _, err) = springcut(&args);
        assert_eq!(code, 3, "{args:?}: {err}");
        assert!(err.contains("diverged"), "{args:?}: {err}");
    }
    let (_, help, _) = springcut(&["--help"]);
    assert!(help.contains("Exit status") && help.contains("3 the simulation diverged"), "{help}");
}

/// `bench` used to measure for seconds before refusing a size, under `--size` and
/// `body[0].spacing`; a bad budget ran with nulls or forever; combined modes ran only one.
/// Every refusal comes before the first line now and names the bench flag.
#[test]
fn bench_refuses_bad_options_before_measuring_anything() {
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--sizes", "0"], "`--sizes` lists 0"),
        (vec!["--sizes", "8,100000"], "`--sizes` lists 100000"),
        (vec!["--seconds", "nan"], "`--seconds` must be a number of seconds from 0.001 to 3600"),
        (vec!["--seconds", "0"], "`--seconds` must be"),
        (vec!["--seconds", "-1"], "`--seconds` must be"),
        (vec!["--seconds", "1e-9"], "`--seconds` must be"),
        (vec!["--seconds", "inf"], "`--seconds` must be"),
        (vec!["--cut", "--pick", "--profile"], "`--cut --pick --profile` each measure one thing"),
        (vec!["--cut", "--collisions", "both"], "`--collisions` `both` compares whole steps"),
    ];
    for (flags, message) in cases {
        let mut args = vec!["bench", "--backends", "cpu"];
        for (flag, default) in [("--sizes", "4"), ("--seconds", "0.01")] {
            if !flags.contains(&flag) {
                args.extend([flag, default]);
            }
        }
        args.extend(flags.iter().copied());
        let (code, out, err) = springcut(&args);
        assert_eq!(code, 2, "{flags:?}: {err}");
        assert!(err.contains(message), "{flags:?}: {err}");
        assert!(!err.contains("body[0]") && !err.contains("`--size`"), "{flags:?}: {err}");
        assert!(out.is_empty(), "{flags:?} measured before refusing: {out}");
    }
}

/// `--step 1e8` cut nothing (the moved blade's f32 coordinates were metres apart) and a
/// `--sweep` that Δs does not divide overshot. The distance decides what is cut, not Δs.
#[test]
fn cut_stops_at_the_distance_asked_and_misses_nothing_at_any_step() {
    let links = |args: &[&str]| {
        let mut all = vec!["cut", "--scene", "scenes/cut-demo.toml", "--backend", "cpu", "--after", "0", "--json"];
        all.extend_from_slice(args);
        let (code, out, err) = springcut(&all);
        assert_eq!(code, 0, "{args:?}: {err}");
        let v = json(&out);
        (v["links_cut"].as_u64().unwrap(), v["blade_travel"].as_f64().unwrap(), v["pieces"].as_u64().unwrap())
    };
    // Through the body: the fine sweep's count, whatever the step.
    let (fine, _, pieces) = links(&["--step", "0.05"]);
    assert_eq!(pieces, 2);
    for step in ["1e7", "1e8", "1e30"] {
        assert_eq!(links(&["--step", step]).0, fine, "--step {step}");
    }
    // 0.45 m down from y = 1.2: the edge stops at 0.75, between the lattice planes 0.7 and 0.8.
    let (want, travel, _) = links(&["--step", "0.05", "--sweep", "0.45"]);
    assert!((travel - 0.45).abs() < 1e-5, "{travel}");
    for step in ["0.3", "0.2", "1e8"] {
        let (got, travel, _) = links(&["--step", step, "--sweep", "0.45"]);
        assert!((travel - 0.45).abs() < 1e-5, "--step {step} went {travel} m");
        assert_eq!(got, want, "--step {step}");
    }
}

/// Width 1e6 was "D lies on the line AB", 1e10 "B equals A": the width is refused on its own.
#[test]
fn absurd_blade_widths_are_refused_with_their_own_message() {
    for width in ["1e6", "1e10"] {
        let blade = format!("1.4,1.2,1.4,2.6,1.2,2.6,2,2,2,{width}");
        let (code, _, err) =
            springcut(&["cut", "--scene", "scenes/cut-demo.toml", "--backend", "cpu", "--blade", &blade]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("`blade.width`") && err.contains("at most 10000 m"), "{width}: {err}");
    }
}

/// `--dt -1` was "unexpected argument": the value reaches the scene's check, named as the flag.
#[test]
fn negative_numbers_reach_the_validation() {
    let (code, _, err) = springcut(&["run", "--scene", "scenes/cube-drop.toml", "--backend", "cpu", "--dt", "-1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("`--dt` must be a positive time step"), "{err}");
    let (code, _, err) = springcut(&["cut", "--scene", "scenes/cut-demo.toml", "--backend", "cpu", "--settle", "-1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("`--settle` must be"), "{err}");
}

/// `run --size` on a two-body scene silently dropped the second body.
#[test]
fn size_on_a_multi_body_scene_is_refused() {
    let (code, out, err) =
        springcut(&["run", "--scene", "scenes/two-bodies.toml", "--backend", "cpu", "--steps", "1", "--size", "5"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("`--size`") && err.contains("has 2 bodies"), "{err}");
    assert!(out.is_empty(), "{out}");
}

/// `render --backend cpu` said "simulated on llvmpipe": it names the engine and the renderer.
#[test]
fn render_names_the_engine_that_simulated() {
    let png = fresh_dir("render-cpu").join("x.png");
    let (code, out, err) = springcut(&[
        "render",
        "--scene",
        "scenes/cube-drop.toml",
        "--backend",
        "cpu",
        "--width",
        "64",
        "--height",
        "48",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("simulated on the CPU engine, drawn on"), "{out}");
}

/// A scene with `integrator = "auto"` (an undamped cube: velocity Verlet chosen) run as a user
/// does: `run` says what it chose and why; `--integrator` is the integrator that runs (not one
/// chosen again); `--dt` ends `auto` without an error, keeping its choice.
#[test]
fn run_says_what_integrator_auto_chose_and_its_flags_override_it() {
    let dir = std::env::temp_dir().join(format!("springcut-cli-auto-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("auto.toml");
    std::fs::write(
        &scene,
        "[forces]\ndrag = 0.0\n[sim]\ndt = \"auto\"\nintegrator = \"auto\"\n[[body]]\n\
         size = [0.4, 0.4, 0.4]\nspacing = 0.1\norigin = [1.8, 0.5, 1.8]\n\
         stiffness = { structural = 1e4, shear = 1e4, bend = 4e3 }\ndamping = 0.0\n",
    )
    .unwrap();
    let scene = scene.to_str().unwrap();
    let run = |extra: &[&str]| {
        let args: Vec<&str> = ["run", "--scene", scene, "--steps", "5", "--backend", "cpu"]
            .into_iter()
            .chain(extra.iter().copied())
            .collect();
        let (code, out, err) = springcut(&args);
        assert_eq!(code, 0, "{extra:?}: {err}");
        out
    };
    let chosen = run(&[]);
    assert!(chosen.contains("with velocity-verlet") && chosen.contains("integrator auto: "), "{chosen}");
    let named = run(&["--integrator", "symplectic-euler"]);
    assert!(named.contains("with symplectic-euler") && !named.contains("integrator auto"), "{named}");
    let by_hand = run(&["--dt", "1e-3"]);
    assert!(by_hand.contains("5 steps of 1e-3 s with velocity-verlet"), "{by_hand}");
}
