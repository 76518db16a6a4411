//! The crates' layers point down only (ARCHITECTURE.md, "Layers"): a module may name modules of
//! its own layer or below, never above. This reads every `crate::…` path in the code of the
//! library (`crates/springcut/src/`) and of the program (`src/`, whose modules sit above the
//! library's and name it as `springcut::`)
//! (comments, where doc links may point anywhere, are left out; crate-root names re-exported by
//! `src/lib.rs` count as their module) and fails on every upward one, so an engine importing
//! the facade, or the scene importing an engine, fails `cargo test`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Each top-level module and its layer, lowest first.
const LAYERS: &[(&str, u32)] = &[
    // Plain data and geometry.
    ("error", 0),
    ("geometry", 0),
    ("lattice", 0),
    ("report", 0),
    ("backend", 0),
    ("memory", 0),
    // The physical model of one body, its blade, its time stepping.
    ("material", 1),
    ("body", 1),
    ("mesh", 1),
    ("surface", 1),
    ("blade", 1),
    ("params", 1),
    ("stability", 1),
    // A scene: bodies in a room.
    ("scene", 2),
    // What both engines start from and are checked against.
    ("state", 3),
    ("uniforms", 3),
    ("energy", 3),
    ("shape", 3),
    ("reference", 3),
    ("snapshot", 3),
    // The engines, their interface and their kernels.
    ("engine", 4),
    ("passes", 4),
    ("shaders", 4),
    ("cpu", 4),
    ("gpu", 4),
    // One body's engine split across ranks: the CPU engine per subdomain, over a Communicator.
    ("distributed", 4),
    // The facade.
    ("simulation", 5),
    // What uses a simulation.
    ("experiment", 6),
    ("interaction", 6),
    ("render", 6),
    ("study", 6),
    ("bench", 6),
    ("demo", 6),
    // The program's standard output (a closed pipe is no error).
    ("stdout", 6),
    // The ranks `mpirun` started (the program's; the library's transport is `distributed`).
    ("cluster", 6),
    // The desktop app.
    ("app", 7),
];

fn layer(module: &str) -> u32 {
    LAYERS
        .iter()
        .find(|(m, _)| *m == module)
        .unwrap_or_else(|| panic!("module `{module}` has no layer in tests/suite/layering.rs; add it"))
        .1
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The crate-root names `src/lib.rs` re-exports, with the module each comes from.
fn root_names(lib: &str) -> BTreeMap<String, String> {
    let mut names = BTreeMap::new();
    let text = lib.replace('\n', " ");
    for stmt in text.split(';') {
        let Some(rest) = stmt.trim().strip_prefix("pub use ") else { continue };
        let Some((module, items)) = rest.split_once("::") else { continue };
        let items = items.trim().trim_start_matches('{').trim_end_matches('}');
        for item in items.split(',') {
            let name = item.trim().rsplit("::").next().unwrap().to_string();
            if !name.is_empty() {
                names.insert(name, module.trim().to_string());
            }
        }
    }
    names
}

/// Every module a file names through `crate::`.
fn named_modules(text: &str, roots: &BTreeMap<String, String>) -> Vec<String> {
    let mut found = Vec::new();
    for (at, _) in text.match_indices("crate::") {
        let before = text[..at].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue; // e.g. `$crate::`
        }
        let rest = &text[at + "crate::".len()..];
        let segment: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
        if segment.is_empty() {
            // `crate::{a, b}`: each item's first segment.
            if let Some(list) = rest.strip_prefix('{').and_then(|r| r.split_once('}')) {
                for item in list.0.split(',') {
                    let first = item.trim().split("::").next().unwrap().trim().to_string();
                    found.push(roots.get(&first).cloned().unwrap_or(first));
                }
            }
        } else if let Some(module) = roots.get(&segment) {
            found.push(module.clone());
        } else {
            found.push(segment);
        }
    }
    found.retain(|m| !m.is_empty() && m.chars().next().unwrap().is_lowercase());
    found
}

#[test]
fn layers_point_down_only() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut upward = Vec::new();
    for src in [root.join("crates/springcut/src"), root.join("src")] {
        upward.extend(upward_imports(&src));
    }
    upward.sort();
    upward.dedup();
    assert!(upward.is_empty(), "imports that point up:\n{}", upward.join("\n"));
}

/// The upward imports of the crate whose sources are `src`.
fn upward_imports(src: &Path) -> Vec<String> {
    let roots = root_names(&std::fs::read_to_string(src.join("lib.rs")).unwrap());
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut upward = Vec::new();
    for file in files {
        let relative = file.strip_prefix(src).unwrap();
        let first = relative.components().next().unwrap().as_os_str().to_string_lossy().to_string();
        let module = first.trim_end_matches(".rs").to_string();
        if module == "lib" || module == "bin" {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        let code: String =
            text.lines().filter(|l| !l.trim_start().starts_with("//")).map(|l| format!("{l}\n")).collect();
        for named in named_modules(&code, &roots) {
            let (from, to) = (layer(&module), layer(&named));
            if to > from {
                upward.push(format!("{} (layer {from}) names `crate::{named}` (layer {to})", file.display()));
            }
        }
    }
    upward
}

#[test]
fn the_checker_sees_an_upward_import() {
    let roots = root_names("pub use simulation::{Simulation, SimulationBuilder};\npub use error::Error;");
    let named = named_modules("use crate::Simulation;\nuse crate::{error::Error, scene::Scene};", &roots);
    assert_eq!(named, ["simulation", "error", "scene"]);
}
