//! Defect 8, app side: a script line the app cannot take stops `springcut app --script` before
//! any window opens, with the line number, what is wrong and what is accepted. These need no
//! display: the script is read first.
#![cfg(all(feature = "app", feature = "cli"))]

use std::process::Command;

/// Runs `springcut app --script` with `script`; returns (success, stdout + stderr).
fn app_with_script(name: &str, script: &str) -> (bool, String) {
    let path = std::env::temp_dir().join(format!("springcut-script-{name}-{}.txt", std::process::id()));
    std::fs::write(&path, script).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_springcut"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["app", "--frames", "1", "--script"])
        .arg(&path)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    (out.status.success(), text)
}

/// Each of these was once taken silently: `tool laser` became Select, an unknown key did
/// nothing, extra arguments were dropped, and nan, a negative drag spring or 10⁹ substeps (which
/// hung the window after `key r`) went into the panel.
#[test]
fn bad_script_lines_stop_the_app_naming_the_line_and_the_accepted_values() {
    let cases = [
        ("tool", "1 tool select\n2 tool laser\n", "select, drag, blade, cut"),
        ("key", "2 key q\n", "space"),
        ("extra", "2 click 1 2 3\n", "takes X Y"),
        ("nan", "2 set blade_step nan\n", "finite numbers > 0"),
        ("strength", "2 set drag_strength -1e6\n", "finite numbers >= 0"),
        ("substeps", "2 set substeps 1e9\n", "from 1 to 1000"),
        ("elastic", "2 set elastic 1e6 0.5 1000 0\n", "poisson_ratio (number 2) takes a number from 0.25 to 0.45"),
        ("density", "2 set elastic 1e6 0.3 -5 0\n", "density (number 3) takes finite numbers > 0 in kg/m³"),
    ];
    for (name, script, accepted) in cases {
        let (ok, text) = app_with_script(name, script);
        assert!(!ok, "{name}: the app took `{script}`: {text}");
        let line = if script.starts_with("1 tool select") { "script line 2" } else { "script line 1" };
        assert!(text.contains(line) && text.contains(accepted), "{name}: {text}");
        assert!(!text.contains("headless"), "{name}: the app ran anyway: {text}");
    }
}
