//! What the window tests share: whether a display is there (a missing one fails under
//! `SPRINGCUT_REQUIRE_DISPLAY=1`, as in CI) and a fresh scratch directory per test.

use std::path::PathBuf;

/// Whether a display is there; without one the test skips, unless `SPRINGCUT_REQUIRE_DISPLAY=1`.
pub(crate) fn have_display() -> bool {
    if std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some() {
        return true;
    }
    assert!(
        std::env::var("SPRINGCUT_REQUIRE_DISPLAY").map_or(true, |v| v != "1"),
        "SPRINGCUT_REQUIRE_DISPLAY=1 but no DISPLAY is set"
    );
    eprintln!("skipping the window test: no display");
    false
}

/// An empty directory `springcut-{suite}-{name}-{pid}` under the system's temporary directory.
#[allow(dead_code)] // not every window test keeps files
pub(crate) fn fresh_dir(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("springcut-{suite}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
