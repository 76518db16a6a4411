//! Scene files mutated field by field: the shipped scenes, shrunk to a few hundred particles,
//! with values replaced by weird numbers, wrong types and shapes, keys removed or invented,
//! bodies multiplied, and the text truncated; loaded, and simulated when accepted.

use springcut::{Backend, Error, Scene, Simulation};
use toml::{Table, Value};

use super::invariants::{check_state, names_one_of};
use super::rng::{Rng, tally};

const SHIPPED: &[(&str, &str)] = &[
    ("cube-drop", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cube-drop.toml"))),
    ("cut-demo", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cut-demo.toml"))),
    ("study-cube", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/study-cube.toml"))),
    ("two-bodies", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/two-bodies.toml"))),
    // The physical form: E, ν, ρ, η mutated like any other field.
    ("silicone-beam", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/silicone-beam.toml"))),
];

/// A path into the TOML tree: table keys and array indices.
#[derive(Debug, Clone)]
enum Seg {
    Key(String),
    Index(usize),
}

fn leaves(v: &Value, path: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        Value::Table(t) => {
            for (k, v) in t {
                path.push(Seg::Key(k.clone()));
                out.push(path.clone());
                leaves(v, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                out.push(path.clone());
                leaves(v, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn get_mut<'a>(root: &'a mut Value, path: &[Seg]) -> &'a mut Value {
    path.iter().fold(root, |v, s| match (s, v) {
        (Seg::Key(k), Value::Table(t)) => t.get_mut(k).unwrap(),
        (Seg::Index(i), Value::Array(a)) => &mut a[*i],
        _ => unreachable!("paths come from the tree"),
    })
}

/// The key names along a path (what an error must mention one of).
fn names(path: &[Seg]) -> Vec<String> {
    path.iter().filter_map(|s| if let Seg::Key(k) = s { Some(k.clone()) } else { None }).collect()
}

fn weird_value(rng: &mut Rng) -> Value {
    match rng.below(12) {
        0..5 => Value::Float(rng.weird() as f64),
        5 => Value::Integer(*rng.pick(&[0, -1, 1, i64::MAX, i64::MIN, 1 << 32, 1 << 40])),
        6 => Value::String(rng.pick(&["", "auto", "x", "rigid", "top", "nan", "1e30"]).to_string()),
        7 => Value::Boolean(rng.chance(0.5)),
        8 => Value::Array(vec![]),
        9 => Value::Array((0..rng.below(6)).map(|_| Value::Float(rng.mostly(-2.0, 2.0, 0.3) as f64)).collect()),
        10 => Value::Table(Table::new()),
        _ => Value::Float(1e300),
    }
}

/// Shrinks every body to at most 5 particles per side (a few hundred particles).
fn shrink(root: &mut Value) {
    if let Some(Value::Array(bodies)) = root.get_mut("body") {
        for body in bodies {
            let spacing = body.get("spacing").and_then(Value::as_float).unwrap_or(0.1);
            if let Some(Value::Array(size)) = body.get_mut("size") {
                for s in size.iter_mut() {
                    if let Some(x) = s.as_float() {
                        *s = Value::Float(x.min(4.0 * spacing));
                    }
                }
            }
        }
    }
}

/// One mutated scene: its text and the names an error about it must mention one of (empty:
/// any error that names a line or a field).
pub(crate) fn mutated(rng: &mut Rng) -> (String, Vec<String>, &'static str) {
    let (name, text) = *rng.pick(SHIPPED);
    let mut root: Value = toml::from_str(text).expect("shipped scene parses");
    shrink(&mut root);
    let mut paths = Vec::new();
    leaves(&root, &mut Vec::new(), &mut paths);
    let path = rng.pick(&paths).clone();
    let mut expect = names(&path);
    match rng.below(10) {
        0..6 => *get_mut(&mut root, &path) = weird_value(rng),
        6 => {
            // Remove the key or array entry.
            let (last, parent) = path.split_last().unwrap();
            match (last, get_mut(&mut root, parent)) {
                (Seg::Key(k), Value::Table(t)) => drop(t.remove(k)),
                (Seg::Index(i), Value::Array(a)) => drop(a.remove(*i)),
                _ => {}
            }
        }
        7 => {
            // An unknown key next to the chosen one.
            let (_, parent) = path.split_last().unwrap();
            if let Value::Table(t) = get_mut(&mut root, parent) {
                t.insert("colour".into(), Value::Float(1.0));
                expect = vec!["colour".into()];
            }
        }
        8 => {
            // Many copies of the first body (overlapping; more than MAX_BODIES sometimes).
            if let Some(Value::Array(bodies)) = root.get_mut("body") {
                let first = bodies[0].clone();
                for _ in 0..rng.below(20) {
                    bodies.push(first.clone());
                }
            }
            expect = vec!["body".into()];
        }
        _ => expect.clear(),
    }
    let mut text = toml::to_string(&root).expect("a TOML tree prints");
    if expect.is_empty() {
        // Truncated at a random character.
        let cut = rng.below(text.len() as u64 + 1) as usize;
        let cut = (0..=cut).rev().find(|&c| text.is_char_boundary(c)).unwrap();
        text.truncate(cut);
    }
    (text, expect, name)
}

/// Loads one mutated scene; simulates it a few steps on the CPU engine when it loads.
pub(crate) fn run(seed: u64) {
    let mut rng = Rng::new(seed);
    let (text, expect, name) = mutated(&mut rng);
    if std::env::var("SPRINGCUT_FUZZ_TRACE").is_ok() {
        eprintln!("{name}, mutated (an error must name one of {expect:?}):\n{text}");
    }
    match Scene::from_toml_str(&text) {
        Err(e) => {
            tally::add(&tally::SCENE_REJECTED, 1);
            check_error(&e, &expect)
        }
        Ok(scene) => simulate(&scene, &expect),
    }
}

fn check_error(e: &Error, expect: &[String]) {
    if expect.is_empty() {
        // A truncated file: a TOML error with its line, or a named field.
        let text = e.with_causes();
        assert!(
            matches!(e, Error::InvalidField { .. }) || text.contains("line") || text.contains("missing field"),
            "error names no line or field: {text}"
        );
    } else {
        let names: Vec<&str> = expect.iter().map(String::as_str).collect();
        names_one_of(e, &names);
    }
}

fn simulate(scene: &Scene, expect: &[String]) {
    let particles: u64 = scene.bodies.iter().map(|b| b.particle_count().unwrap_or(u64::MAX)).sum();
    if particles > 3000 {
        return;
    }
    let mut sim = match Simulation::new(scene, Backend::Cpu) {
        Ok(sim) => sim,
        Err(e) => {
            tally::add(&tally::SCENE_REJECTED, 1);
            return check_error(&e, expect);
        }
    };
    tally::add(&tally::SCENE_SIMULATED, 1);
    check_state(&sim);
    for _ in 0..4 {
        match sim.step(5) {
            Ok(()) => check_state(&sim),
            Err(e @ Error::Diverged { .. }) => {
                tally::add(&tally::SCENE_DIVERGED, 1);
                assert!(e.to_string().contains("dt"), "{e}");
                // A dt from the physics must hold for the scene's own forces.
                // A launch past a tenth of the watchdog's cap (1e18 m/s) is accepted and its
                // first step reported as a divergence (tests/suite/regression_extremes.rs relies on
                // it: scene seed 10000911, velocity 1e30); any other auto-dt divergence fails.
                let launch = scene.bodies.iter().map(|b| b.velocity.length()).fold(0.0, f32::max);
                assert!(scene.sim.auto_accuracy.is_none() || launch >= 1e17, "dt = \"auto\" diverged: {e}");
                return;
            }
            Err(e) => panic!("step failed: {}", e.with_causes()),
        }
    }
    // The scene's own blades, stepped through the body as the cut experiment does.
    for mut blade in scene.blades.clone() {
        for _ in 0..8 {
            match sim.advance_blade(&mut blade, springcut::CutMode::Swept) {
                Ok(_) => check_state(&sim),
                Err(e) => return names_one_of(&e, &["blade"]),
            }
        }
    }
}
