//! What the window tests share: whether a display is there (a missing one fails under
//! `SPRINGCUT_REQUIRE_DISPLAY=1`, as in CI) and a fresh scratch directory per test.

use std::path::PathBuf;

/// Whether a display is there; without one the test skips (through
/// [`require_display!`](crate::require_display)), unless `SPRINGCUT_REQUIRE_DISPLAY=1`.
pub(crate) fn have_display() -> bool {
    let there = std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some();
    if !there {
        crate::common::skip_unless_required(
            "SPRINGCUT_REQUIRE_DISPLAY",
            "no display",
            "neither DISPLAY nor WAYLAND_DISPLAY is set",
        );
    }
    there
}

/// An empty directory `springcut-{suite}-{name}-{pid}` under the system's temporary directory.
pub(crate) fn fresh_dir(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("springcut-{suite}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs an `app` command to its end in the window and reads the JSON report it wrote to
/// `report`; fails if the app failed or fell back to the headless demo.
pub(crate) fn app_report(command: &mut std::process::Command, report: &std::path::Path) -> serde_json::Value {
    let out = command.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "app failed: {stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(!stdout.contains("no display"), "the app fell back to headless: {stdout}");
    serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap()
}

/// Steps per frame of `scenes/cut-demo.toml` (its `dt = "auto"` resolved), which the window
/// tests' step stamps are multiples of.
pub(crate) fn cut_demo_steps_per_frame() -> u64 {
    let scene = springcut::Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cut-demo.toml")).unwrap();
    scene.resolved_params().unwrap().substeps as u64
}
