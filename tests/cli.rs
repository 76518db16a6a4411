//! The `springcut` binary: JSON output fields, the cut experiment, and errors as exit codes.
#![cfg(feature = "cli")]

use std::process::Command;

fn springcut(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_springcut"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("springcut runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn json(line: &str) -> serde_json::Value {
    serde_json::from_str(line.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"))
}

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
        ("bench", springcut::bench::Collisions::NAMES),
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
    for (case, fields) in [
        ("cut", "adapter,backend,case,culling,links_tested,particles,particles_tested,repeats,seconds_per_blade_step"),
        ("cut_advancing", "backend,case,culling_speedup,links_cut,particles,pieces,seconds_per_blade_step"),
        ("pick", "adapter,backend,case,hit,particles,repeats,seconds_per_pick"),
        ("profile", "backend,case,kernel,particles,share,us"),
        ("contacts", "backend,case,contacts,integrator,interleaved_ratio_to_without,particles,ratio_to_without"),
    ] {
        let line = lines.iter().find(|v| v["case"] == case).unwrap_or_else(|| panic!("no {case} line"));
        let mut keys: Vec<&str> = line.as_object().expect("an object").keys().map(String::as_str).collect();
        keys.sort();
        assert_eq!(keys.join(","), fields, "{line}");
    }
}
