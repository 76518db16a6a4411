//! `springcut app --record`: a session driven through the real window (Xvfb in CI) is recorded
//! as a script stamped with simulation steps, and replaying the recording with `--script` on the
//! CPU engine ends in the same state bit for bit. Skipped without a display unless
//! `SPRINGCUT_REQUIRE_DISPLAY=1`.
#![cfg(all(feature = "app", feature = "cli"))]

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

use crate::window;

fn dir(name: &str) -> PathBuf {
    window::fresh_dir("record", name)
}

/// Runs the app on cut-demo for `frames` frames with `extra` arguments; returns its report.
fn run_app(dir: &Path, name: &str, frames: u32, extra: &[&std::ffi::OsStr]) -> Value {
    let report = dir.join(format!("{name}.json"));
    window::app_report(
        Command::new(env!("CARGO_BIN_EXE_springcut"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            // Its own state directory: the autosave and the crash marker stay out of $HOME.
            .env("XDG_STATE_HOME", dir.join("state"))
            .args(["app", "--scene", "scenes/cut-demo.toml", "--frames", &frames.to_string()])
            .arg("--report")
            .arg(&report)
            .args(extra),
        &report,
    )
}

/// The session: the CPU engine, a selection click, a panel edit of Δs, three blade steps with
/// the scene's blade (which split the block), a drag, then a new blade from three clicks and a
/// panel edit of its width.
pub(crate) const SESSION: &str = "1 engine cpu
2 tool select
3 click 640 400
4 tool cut
4 set blade_step 0.45
5 key c
6 key c
7 key c
9 tool drag
9 set drag_strength 20000
10 drag 640 400 900 400 8
22 tool blade
23 click 560 430
24 click 760 390
25 click 660 230
26 set blade_width 0.3
";

#[test]
fn replaying_a_recorded_session_ends_in_the_same_state_bit_for_bit() {
    require_display!();
    let dir = dir("replay");
    let (script, recording) = (dir.join("session.txt"), dir.join("recording.txt"));
    std::fs::write(&script, SESSION).unwrap();
    let live = run_app(
        &dir,
        "live",
        34,
        &["--script".as_ref(), script.as_os_str(), "--record".as_ref(), recording.as_os_str()],
    );
    let text = std::fs::read_to_string(&recording).unwrap();
    // The recording is the app's input, each line stamped with the step it came before.
    let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    assert!(lines.iter().all(|l| l.split_whitespace().nth(1).is_some_and(|w| w.starts_with('@'))), "{text}");
    // Each line is stamped with its frame's first step: frame × cut-demo's steps per frame.
    let f = window::cut_demo_steps_per_frame();
    for expected in [
        "0 @0 window 1280 800".to_string(),
        format!("1 @{} engine cpu", f),
        format!("3 @{0} press 640.0 400.0\n3 @{0} release", 3 * f),
        format!("4 @{0} key 4\n4 @{0} set blade_step 0.45", 4 * f),
        format!("5 @{} key c", 5 * f),
        format!("10 @{} press 640.0 400.0", 10 * f),
        "move 900.0 400.0".to_string(),
        "set blade_width 0.3".to_string(),
    ] {
        assert!(text.contains(&expected), "`{expected}` not recorded:\n{text}");
    }
    assert_eq!(live["pieces"], 2, "the session cuts the block in two: {live}");
    assert_eq!(live["engine"], "cpu");

    let replay = run_app(&dir, "replay", 34, &["--script".as_ref(), recording.as_os_str()]);
    assert!(replay["errors_seen"].as_array().unwrap().is_empty(), "{replay}");
    for key in ["state_hash", "steps", "springs", "pieces", "selected", "blade", "centroid", "camera"] {
        assert_eq!(replay[key], live[key], "{key} differs after the replay");
    }
    assert!(live["state_hash"].is_string());

    // A replay that drifts from its recording says so, naming the line.
    let key_c = format!("5 @{} key c", 5 * f);
    let drifted = text.replace(&key_c, &format!("5 @{} key c", 5 * f - 10));
    let drifted_path = dir.join("drifted.txt");
    std::fs::write(&drifted_path, drifted).unwrap();
    let off = run_app(&dir, "drifted", 20, &["--script".as_ref(), drifted_path.as_os_str()]);
    let errors = off["errors_seen"].to_string();
    // The line's number in the recording (a window or camera line before it may shift it).
    let line = text.lines().position(|l| l.trim() == key_c).expect("the recording keys C in frame 5") + 1;
    let expected =
        format!("script line {line}: recorded before step {} but replayed before step {}", 5 * f - 10, 5 * f);
    assert!(errors.contains(&expected), "{errors}");
}

/// The recording is written as it happens: a run killed before it ends leaves every line up to
/// then, and what it left reads back as a script.
#[test]
fn a_recording_survives_the_app_being_killed() {
    require_display!();
    let dir = dir("killed");
    let (script, recording) = (dir.join("session.txt"), dir.join("recording.txt"));
    std::fs::write(&script, "2 tool select\n3 click 640 400\n").unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_springcut"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("XDG_STATE_HOME", dir.join("state"))
        .args(["app", "--scene", "scenes/cut-demo.toml", "--script"])
        .arg(&script)
        .arg("--record")
        .arg(&recording)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut text = String::new();
    for _ in 0..600 {
        text = std::fs::read_to_string(&recording).unwrap_or_default();
        if text.contains("release") {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let f = window::cut_demo_steps_per_frame();
    assert!(text.contains(&format!("3 @{0} press 640.0 400.0\n3 @{0} release\n", 3 * f)), "{text}");
    let again = std::fs::read_to_string(&recording).unwrap();
    assert!(springcut_cli::app::script::Script::parse(&again).is_ok(), "{again}");
}

/// Material edits through the Body panel's fields: a physical material (`set elastic`), then the
/// lattice form (`set stiffness`, which keeps the physical springs at the spacing, and a mass per
/// particle), each taking effect on Reset. The recording replays them to the same state, and a
/// mass set while the mass comes from the density is refused with the reason.
#[test]
fn material_edits_are_recorded_as_lines_that_replay_them() {
    require_display!();
    let dir = dir("material");
    let (script, recording) = (dir.join("session.txt"), dir.join("recording.txt"));
    let session = "1 engine cpu
2 set mass 2
3 set elastic 2e6 0.4 1200 500
4 key r
8 set stiffness 3e4 5e4 8e3
9 set mass 0.5
10 key r
";
    std::fs::write(&script, session).unwrap();
    let live = run_app(
        &dir,
        "live",
        14,
        &["--script".as_ref(), script.as_os_str(), "--record".as_ref(), recording.as_os_str()],
    );
    let text = std::fs::read_to_string(&recording).unwrap();
    for expected in ["set elastic 2000000.0 0.4 1200.0 500.0", "set stiffness 30000.0 50000.0 8000.0", "set mass 0.5"] {
        assert!(text.contains(expected), "`{expected}` not recorded:\n{text}");
    }
    // `set mass 2` on cut-demo's rigid block, whose mass is its density: refused, nothing changed.
    let errors = live["errors_seen"].to_string();
    assert!(errors.contains("set mass") && errors.contains("density"), "{errors}");
    assert!(!text.contains("set mass 2.0"), "a refused value was recorded:\n{text}");
    // After the last Reset: the lattice form, 0.5 kg per particle, 1331 particles.
    let materials = live["materials"].to_string();
    assert!(materials.contains("Lattice") && materials.contains("PerParticle(0.5)"), "{materials}");
    let total = live["particle_mass_total"].as_f64().unwrap();
    assert!((total - 0.5 * 1331.0).abs() < 1e-3, "{total} kg");

    let replay = run_app(&dir, "replay", 14, &["--script".as_ref(), recording.as_os_str()]);
    for key in ["state_hash", "steps", "materials", "particle_mass_total"] {
        assert_eq!(replay[key], live[key], "{key} differs after the replay");
    }
}
