//! The `springcut` binary: JSON output fields, the cut experiment, and errors as exit codes.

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
