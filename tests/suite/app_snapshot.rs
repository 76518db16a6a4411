//! Snapshots in the real window (Xvfb in CI): save and open (Ctrl+S / Ctrl+O and the panel's
//! path), the recovery file after a crash, and a divergence that goes back to the last good
//! state (defect 4, app side). Skipped without a display unless `SPRINGCUT_REQUIRE_DISPLAY=1`.
#![cfg(all(feature = "app", feature = "cli"))]

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use springcut::Snapshot;

use crate::window;

fn dir(name: &str) -> PathBuf {
    window::fresh_dir("snap", name)
}

/// The app on cut-demo with its state directory in `dir`.
fn app(dir: &Path) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_springcut"));
    cmd.current_dir(env!("CARGO_MANIFEST_DIR")).env("XDG_STATE_HOME", dir.join("state")).args([
        "app",
        "--scene",
        "scenes/cut-demo.toml",
    ]);
    cmd
}

/// Runs the app for `frames` frames with `script`; returns its report.
fn run(dir: &Path, name: &str, script: &str, frames: u32) -> Value {
    let (report, script_path) = (dir.join(format!("{name}.json")), dir.join(format!("{name}.txt")));
    std::fs::write(&script_path, script).unwrap();
    window::app_report(
        app(dir).args(["--frames", &frames.to_string(), "--script"]).arg(&script_path).arg("--report").arg(&report),
        &report,
    )
}

fn errors(report: &Value) -> Vec<String> {
    report["errors_seen"].as_array().unwrap().iter().map(|e| e.as_str().unwrap().to_string()).collect()
}

/// cut-demo's steps per frame (80 at its `dt = "auto"` with the `rigid` preset).
static STEPS_PER_FRAME: std::sync::LazyLock<u64> = std::sync::LazyLock::new(window::cut_demo_steps_per_frame);

/// Ctrl+S saves the simulation and the blade where it stands; Ctrl+O in the same session
/// goes back to it, and opening the file in a new session continues from it bit for bit. A file
/// that is not a snapshot is an error naming it, and the simulation runs on untouched.
#[test]
fn ctrl_s_saves_and_ctrl_o_opens_the_simulation_with_its_blade() {
    require_display!();
    let dir = dir("save-open");
    let saved = dir.join("saved.snapshot");
    let script = format!(
        "1 engine cpu\n2 tool cut\n2 set blade_step 0.45\n3 key c\n4 path {}\n4 key ctrl+s\n6 key c\n7 key c\n9 key ctrl+o\n",
        saved.display()
    );
    let first = run(&dir, "first", &script, 12);
    assert!(errors(&first).is_empty(), "{first}");
    let snapshot = Snapshot::read_from(&saved).unwrap();
    assert_eq!(snapshot.steps_taken(), 4 * *STEPS_PER_FRAME, "saved before frame 4's step");
    let blade = snapshot.blades.first().expect("the blade is saved");
    let xyz = |v: &Value| [0, 1, 2].map(|i| v[i].as_f64().unwrap() as f32);
    assert_eq!(xyz(&first["blade"]["a"]), blade.a().to_array(), "Ctrl+O brings the blade back where it was saved");
    assert_eq!(first["steps"], 4 * *STEPS_PER_FRAME + 3 * *STEPS_PER_FRAME, "{first}");
    assert_eq!(first["pieces"], 1, "the two later blade steps are undone by the open: {first}");
    assert!(first["notice"].as_str().unwrap().contains("opened"), "{first}");

    let open =
        format!("1 engine cpu\n1 path scenes/cut-demo.toml\n1 key ctrl+o\n2 path {}\n2 key ctrl+o\n", saved.display());
    let second = run(&dir, "second", &open, 5);
    let seen = errors(&second);
    assert_eq!(seen.len(), 1, "{seen:?}");
    assert!(seen[0].contains("scenes/cut-demo.toml"), "the error names the file: {}", seen[0]);
    // Opened before frame 2's step: frames 2, 3 and 4 ran on it, as frames 9, 10 and 11 did above.
    assert_eq!(second["state_hash"], first["state_hash"], "a new session continues from the file bit for bit");
    assert_eq!(second["steps"], first["steps"]);
}

/// A session killed while it runs leaves its autosave and marker; the next start offers the
/// recovery in the panel, keeps offering it until answered, and `recover yes` continues from
/// the autosaved state. A clean close autosaves and offers nothing.
#[test]
fn after_a_crash_the_next_start_offers_the_autosaved_state() {
    require_display!();
    let dir = dir("recovery");
    let recovery = dir.join("state/springcut/recovery.snapshot");
    let script = dir.join("crash.txt");
    std::fs::write(&script, "1 engine cpu\n2 tool cut\n2 set blade_step 0.45\n3 key c\n4 key c\n5 key c\n").unwrap();
    let mut child = app(&dir)
        .env("SPRINGCUT_AUTOSAVE_SECONDS", "0")
        .arg("--script")
        .arg(&script)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut autosaved = None;
    for _ in 0..600 {
        if let Ok(s) = Snapshot::read_from(&recovery)
            && s.steps_taken() >= 8 * *STEPS_PER_FRAME
        {
            autosaved = Some(s);
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(autosaved.is_some(), "no autosave past frame 8 in 60 s");
    // What the killed session autosaved last (it may have saved again before it died).
    let autosaved = Snapshot::read_from(&recovery).unwrap();
    assert!(!autosaved.blades.is_empty(), "the blade is autosaved");

    let unanswered = run(&dir, "unanswered", "", 2);
    let prompt = unanswered["recovery_prompt"].as_str().expect("the recovery is offered");
    assert!(prompt.contains("recovery.snapshot"), "{prompt}");
    assert_eq!(Snapshot::read_from(&recovery).unwrap().steps_taken(), autosaved.steps_taken(), "nothing overwrote it");

    let recovered = run(&dir, "recovered", "1 recover yes\n", 3);
    assert!(recovered["recovery_prompt"].is_null(), "{recovered}");
    assert!(errors(&recovered).is_empty(), "{recovered}");
    assert_eq!(recovered["pieces"], 2, "the cut of the crashed session is back: {recovered}");
    assert_eq!(recovered["steps"], autosaved.steps_taken() + 2 * *STEPS_PER_FRAME, "{recovered}");

    // That session closed cleanly: its state is the recovery file now and nothing is offered.
    assert!(!dir.join("state/springcut/running").exists());
    assert_eq!(Snapshot::read_from(&recovery).unwrap().steps_taken(), autosaved.steps_taken() + 2 * *STEPS_PER_FRAME);
    let clean = run(&dir, "clean", "", 1);
    assert!(clean["recovery_prompt"].is_null(), "{clean}");
}

/// Defect 4, app side: `set dt 1` and Reset made the block explode and reported 40 s
/// simulated. Now the divergence is shown, the app goes back to the state before the edit with
/// the settings it ran with and keeps running, and no time it did not simulate is counted.
#[test]
fn a_diverging_edit_goes_back_to_the_last_good_state_and_keeps_running() {
    require_display!();
    let dir = dir("diverge");
    let before = run(&dir, "before", "", 1);
    let dt = before["dt"].as_f64().unwrap();
    let report = run(&dir, "diverge", "2 set dt 1\n3 key r\n", 10);
    let seen = errors(&report);
    assert_eq!(seen.len(), 1, "{seen:?}");
    assert!(
        seen[0].contains("diverged")
            && seen[0].contains(&format!("went back to the last good state (step {}", 3 * *STEPS_PER_FRAME)),
        "{}",
        seen[0]
    );
    assert_eq!(report["dt"].as_f64().unwrap(), dt, "the settings it ran with");
    // Frames 0–2 stepped, frame 3's step diverged and was undone, frames 4–9 stepped.
    assert_eq!(report["steps"], 9 * *STEPS_PER_FRAME, "{report}");
    let time = report["time"].as_f64().unwrap();
    assert!((time - 9.0 * *STEPS_PER_FRAME as f64 * dt).abs() < 1e-6, "{time} s simulated");
    let centre = |k: &str| [0, 1, 2].map(|i| report[k][i].as_f64().unwrap());
    let (start, end) = (centre("centroid_start"), centre("centroid"));
    let moved = (0..3).map(|i| (end[i] - start[i]).powi(2)).sum::<f64>().sqrt();
    assert!(moved < 0.2, "the block ends {moved} m from where it started: it exploded");
}
