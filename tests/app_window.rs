//! The real window under a display (Xvfb in CI): scripted input, then the saved last frame is
//! checked. Without a display the test is skipped, unless `SPRINGCUT_REQUIRE_DISPLAY=1` (CI sets
//! it), which makes a missing display a failure.
#![cfg(feature = "app")]

use std::process::Command;

#[test]
fn the_app_opens_replays_a_script_and_saves_its_last_frame() {
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        assert!(
            std::env::var("SPRINGCUT_REQUIRE_DISPLAY").map_or(true, |v| v != "1"),
            "SPRINGCUT_REQUIRE_DISPLAY=1 but no DISPLAY is set"
        );
        eprintln!("skipping the window test: no display");
        return;
    }
    let dir = std::env::temp_dir().join(format!("springcut-app-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("app.png");
    let out = Command::new(env!("CARGO_BIN_EXE_springcut"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "app",
            "--scene",
            "scenes/cut-demo.toml",
            "--frames",
            "12",
            "--script",
            "tests/scripts/select-and-cut.txt",
        ])
        .arg("--screenshot")
        .arg(&shot)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "app failed: {stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(!stdout.contains("no display"), "the app fell back to headless: {stdout}");
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert!(info.width > 100 && info.height > 100);
    // The selected particle (magenta) is on screen, and the body is not one flat colour.
    let pixels: Vec<&[u8]> = buf.chunks(4).collect();
    let magenta = pixels.iter().filter(|p| p[0] > 90 && p[2] > 90 && p[1] < 40).count();
    assert!(magenta > 20, "no selected particle visible ({magenta} magenta pixels)");
    let distinct: std::collections::HashSet<[u8; 3]> =
        pixels.iter().map(|p| [p[0] / 32, p[1] / 32, p[2] / 32]).collect();
    assert!(distinct.len() > 8, "the frame is nearly flat: {} colour bins", distinct.len());
}
