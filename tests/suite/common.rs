//! Shared test support: the GPU context (software adapter first, a fresh device per test) and
//! scene loading.

use springcut::gpu::context::GpuContext;
use springcut::{Backend, Scene, Simulation};

/// A device for one test, or `None` (test skipped) when no adapter exists; tests take it through
/// [`require_gpu!`](crate::require_gpu). With `SPRINGCUT_REQUIRE_GPU=1` a missing adapter fails
/// the test instead: CI sets it so that GPU tests can never pass by skipping.
pub(crate) fn gpu() -> Option<GpuContext> {
    match open() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            skip_unless_required("SPRINGCUT_REQUIRE_GPU", "no GPU device", &e);
            None
        }
    }
}

/// The one rule for a test whose machine lacks what it needs (`missing`): it skips, with a
/// line saying why, unless `require` is set to 1 (as CI sets it), where it fails.
pub(crate) fn skip_unless_required(require: &str, missing: &str, why: &str) {
    assert!(std::env::var(require).map_or(true, |v| v != "1"), "{require}=1 but {missing}: {why}");
    eprintln!("skipping: {missing} ({why})");
}

fn open() -> Result<GpuContext, String> {
    static ADAPTER: std::sync::OnceLock<Result<wgpu::Adapter, String>> = std::sync::OnceLock::new();
    let adapter = ADAPTER.get_or_init(|| {
        // Prefer the software adapter unless WGPU_ADAPTER_NAME picks one: results then do not
        // depend on which hardware the test machine happens to have.
        if std::env::var("WGPU_ADAPTER_NAME").is_err() {
            let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
            let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
            if let Some(a) = adapters.into_iter().find(|a| a.get_info().device_type == wgpu::DeviceType::Cpu) {
                return Ok(a);
            }
        }
        springcut::gpu::context::best_adapter().map_err(|e| e.to_string())
    });
    let adapter = adapter.as_ref().map_err(Clone::clone)?;
    GpuContext::open(adapter).map_err(|e| e.to_string())
}

/// A scene from `scenes/`.
pub(crate) fn scene(name: &str) -> Scene {
    Scene::from_file(format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"))).expect("shipped scene loads")
}

/// Both engines for `scene`: the CPU one always, the GPU one when a device exists.
pub(crate) fn engines(scene: &Scene) -> Vec<Simulation> {
    let mut sims = vec![Simulation::new(scene, Backend::Cpu).unwrap()];
    if let Some(ctx) = gpu() {
        sims.push(Simulation::builder().context(ctx).build(scene).unwrap());
    }
    sims
}

/// Runs the `springcut` binary from the repository root: its exit code, stdout and stderr.
#[cfg(feature = "cli")]
pub(crate) fn springcut(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_springcut"))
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

/// One line of the binary's output as JSON.
#[cfg(feature = "cli")]
pub(crate) fn json(line: &str) -> serde_json::Value {
    serde_json::from_str(line.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"))
}
