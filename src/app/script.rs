//! Scripted input: one event per line, `FRAME [@STEP] ACTION ARGS`, e.g. `10 click 400 300`,
//! `20 drag 400 300 480 300 30` (press, move over 30 frames, release), `5 key space`,
//! `1 tool select`, `30 engine cpu` (the Simulation panel's engine), `8 set spacing 0.0001`
//! (what typing a value into a panel field does; see [`Setting`]) and `9 set elastic 2e6 0.45
//! 1100 40` (the body's physical material: E, ν, ρ, η) and `3 mesh 0.5 meshes/blob.obj` (the
//! Body panel's Load: the mesh file at that scale). `#` starts a comment.
//!
//! `springcut app --record FILE` writes the same format (see `docs/app.md`): the pointer as
//! `press`, `move` and `release`, the camera as `camera`, the window's size as `window`, and
//! each line stamped `@STEP` with the simulation step it came before. Replaying such a file
//! checks each stamp, so a replay that drifts from the recording says where.
//!
//! Every line is checked when the script is read: an unknown action, key, tool or setting,
//! a missing or extra argument, or a value outside what the panel field takes is an error that
//! names the line and lists what is accepted; [`Setting::check`] is the same check the app
//! applies to a value before it touches the running simulation.

use std::fmt;

use super::actions::{Action, Key, Setting, Tool};
use springcut::CutMode;
use springcut::Error;
use springcut::Integrator;

/// One line of a script.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// The frame (counted from 0) at whose start the action runs.
    pub frame: u64,
    /// The simulation step the recording saw when the action ran (`@STEP`), if stamped.
    pub step: Option<u64>,
    /// Line number in the file, 1-based (0 for events made in code).
    pub line: usize,
    /// What happens.
    pub action: Action,
}

/// The name among the library's `names` that parses back to `value` (each name spelled once,
/// where the library parses it).
fn name_of<T: std::str::FromStr + PartialEq>(names: &'static [&'static str], value: T) -> &'static str {
    names.iter().copied().find(|n| n.parse::<T>().ok().as_ref() == Some(&value)).unwrap_or_default()
}

/// Writes an action as a script line reads it back (numbers in Rust's shortest round-trip form,
/// so a recorded value is replayed bit for bit).
impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Action::Click(x, y) => write!(f, "click {x:?} {y:?}"),
            Action::Drag(x0, y0, x1, y1, n) => write!(f, "drag {x0:?} {y0:?} {x1:?} {y1:?} {n}"),
            Action::Press(x, y) => write!(f, "press {x:?} {y:?}"),
            Action::Move(x, y) => write!(f, "move {x:?} {y:?}"),
            Action::Release => f.write_str("release"),
            Action::Key(k) => write!(f, "key {}", k.name()),
            Action::Tool(t) => write!(f, "tool {}", t.name()),
            Action::Set(setting, values) => {
                write!(f, "set {}", setting.name())?;
                values.iter().try_for_each(|v| write!(f, " {v:?}"))
            }
            Action::Engine(b) => write!(f, "engine {}", name_of(springcut::Backend::NAMES, *b)),
            Action::Integrator(i) => write!(f, "integrator {}", i.map_or("auto", Integrator::name)),
            Action::Mode(m) => write!(f, "mode {}", name_of(CutMode::NAMES, *m)),
            Action::Camera(c) => {
                f.write_str("camera")?;
                c.iter().try_for_each(|v| write!(f, " {v:?}"))
            }
            Action::Window(w, h) => write!(f, "window {w} {h}"),
            Action::Path(p) => write!(f, "path {p}"),
            Action::Recover(yes) => write!(f, "recover {}", if *yes { "yes" } else { "no" }),
            Action::Mesh(scale, path) => write!(f, "mesh {scale:?} {path}"),
            Action::ExportDir(dir) => write!(f, "export-dir {dir}"),
        }
    }
}

/// The actions a line may start with, for messages.
const ACTIONS: &str = "click, drag, press, move, release, key, tool, set, engine, integrator, mode, camera, window, path, recover, mesh or export-dir";

/// Actions by frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Script {
    /// The events in file order.
    pub events: Vec<Event>,
}

impl Script {
    /// Parses a script; an error names the line, what is wrong and what is accepted.
    pub fn parse(text: &str) -> Result<Self, Error> {
        let mut events = Vec::new();
        for (n, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let event = parse_line(line).map_err(|why| Error::InvalidField {
                field: format!("script line {}", n + 1),
                message: format!("{why}: `{line}`"),
            })?;
            events.push(Event { line: n + 1, ..event });
        }
        Ok(Self { events })
    }

    /// The events that run at the start of `frame`, in file order.
    pub fn at(&self, frame: u64) -> impl Iterator<Item = &Event> {
        self.events.iter().filter(move |e| e.frame == frame)
    }
}

/// One non-empty line without its comment; the error says what is wrong.
fn parse_line(line: &str) -> Result<Event, String> {
    let mut words: Vec<&str> = line.split_whitespace().collect();
    let frame: u64 = words[0].parse().map_err(|_| "starts with a frame number (a whole number >= 0)".to_string())?;
    words.remove(0);
    let mut step = None;
    if let Some(stamp) = words.first().and_then(|w| w.strip_prefix('@')) {
        step = Some(stamp.parse::<u64>().map_err(|_| "`@STEP` takes a whole number of steps".to_string())?);
        words.remove(0);
    }
    let Some((&name, args)) = words.split_first() else {
        return Err(format!("needs an action after the frame: {ACTIONS}"));
    };
    let arity = |n: usize, usage: &str| -> Result<(), String> {
        if args.len() == n { Ok(()) } else { Err(format!("`{name}` takes {usage}, got {} argument(s)", args.len())) }
    };
    let num = |i: usize| -> Result<f32, String> {
        let w = args[i];
        match w.parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(format!("argument {} of `{name}` must be a finite number, got `{w}`", i + 1)),
        }
    };
    let whole = |i: usize, min: u64| -> Result<u64, String> {
        match args[i].parse::<u64>() {
            Ok(v) if v >= min => Ok(v),
            _ => Err(format!("argument {} of `{name}` must be a whole number >= {min}, got `{}`", i + 1, args[i])),
        }
    };
    let action = match name {
        "click" => {
            arity(2, "X Y (pixels)")?;
            Action::Click(num(0)?, num(1)?)
        }
        "press" => {
            arity(2, "X Y (pixels)")?;
            Action::Press(num(0)?, num(1)?)
        }
        "move" => {
            arity(2, "X Y (pixels)")?;
            Action::Move(num(0)?, num(1)?)
        }
        "release" => {
            arity(0, "no arguments")?;
            Action::Release
        }
        "drag" => {
            arity(5, "X0 Y0 X1 Y1 FRAMES")?;
            Action::Drag(num(0)?, num(1)?, num(2)?, num(3)?, whole(4, 1)?)
        }
        "key" => {
            arity(1, "a key name")?;
            let Some(key) = Key::named(args[0]) else {
                let names: Vec<&str> = Key::ALL.iter().map(|k| k.name()).collect();
                return Err(format!("unknown key `{}`; keys: {}", args[0], names.join(" ")));
            };
            Action::Key(key)
        }
        "tool" => {
            arity(1, format!("a tool: {}", Tool::NAMES.join(", ")).as_str())?;
            Action::Tool(args[0].parse().map_err(|e: springcut::ParseNameError| e.to_string())?)
        }
        "engine" => {
            arity(1, format!("an engine: {}", springcut::Backend::NAMES.join(", ")).as_str())?;
            Action::Engine(args[0].parse().map_err(|e: springcut::ParseNameError| e.to_string())?)
        }
        "integrator" => {
            arity(1, format!("an integrator: auto, {}", Integrator::NAMES.join(", ")).as_str())?;
            match args[0] {
                "auto" => Action::Integrator(None),
                name => Action::Integrator(Some(name.parse().map_err(|e: springcut::ParseNameError| e.to_string())?)),
            }
        }
        "mode" => {
            arity(1, format!("a cut mode: {}", CutMode::NAMES.join(", ")).as_str())?;
            Action::Mode(args[0].parse().map_err(|e: springcut::ParseNameError| e.to_string())?)
        }
        "camera" => {
            arity(6, "TARGET_X TARGET_Y TARGET_Z YAW PITCH DISTANCE")?;
            let c = [num(0)?, num(1)?, num(2)?, num(3)?, num(4)?, num(5)?];
            if c[5] <= 0.0 {
                return Err(format!("the camera's distance (6th number) must be > 0, got {}", c[5]));
            }
            Action::Camera(c)
        }
        "window" => {
            arity(2, "WIDTH HEIGHT (pixels)")?;
            let (w, h) = (whole(0, 1)?, whole(1, 1)?);
            let fit = |v: u64| u32::try_from(v).map_err(|_| format!("window size {v} does not fit 32 bits"));
            Action::Window(fit(w)?, fit(h)?)
        }
        "path" => {
            // The rest of the line, spaces included.
            let rest = line.split_once("path").map_or("", |(_, rest)| rest).trim();
            if rest.is_empty() {
                return Err("`path` takes a file path (the rest of the line)".into());
            }
            Action::Path(rest.to_string())
        }
        "export-dir" => {
            let rest = line.split_once("export-dir").map_or("", |(_, rest)| rest).trim();
            if rest.is_empty() {
                return Err("`export-dir` takes a directory (the rest of the line)".into());
            }
            Action::ExportDir(rest.to_string())
        }
        "mesh" => {
            // The scale, then the rest of the line (spaces included) is the file.
            if args.len() < 2 {
                return Err(format!(
                    "`mesh` takes SCALE PATH (a factor > 0, then the mesh file), got {} argument(s)",
                    args.len()
                ));
            }
            let scale = num(0)?;
            if scale <= 0.0 {
                return Err(format!("the mesh's scale (1st number) must be > 0, got {scale}"));
            }
            let rest = line.split_once(" mesh ").map_or("", |(_, rest)| rest).trim_start();
            let path = rest.split_once(char::is_whitespace).map_or("", |(_, p)| p).trim();
            Action::Mesh(scale, path.to_string())
        }
        "recover" => {
            arity(1, "yes or no")?;
            match args[0] {
                "yes" => Action::Recover(true),
                "no" => Action::Recover(false),
                w => return Err(format!("`recover` takes yes or no, got `{w}`")),
            }
        }
        "set" => {
            let Some((&field, values)) = args.split_first() else {
                return Err(format!("`set` needs a field: {}", Setting::names()));
            };
            let setting: Setting = field.parse().map_err(|e: Error| e.to_string())?;
            let values: Vec<f32> = values
                .iter()
                .map(|w| w.parse::<f32>().map_err(|_| format!("`set {field}` takes numbers, got `{w}`")))
                .collect::<Result<_, _>>()?;
            setting.check(&values).map_err(|e| e.to_string())?;
            Action::Set(setting, values)
        }
        _ => return Err(format!("unknown action `{name}`; a line is FRAME [@STEP] then {ACTIONS}")),
    };
    Ok(Event { frame, step, line: 0, action })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_action_and_names_bad_lines() {
        let text = "# demo\n1 tool blade\n10 click 400 300\n20 drag 1 2 3 4 5\n30 key space\n31 set blade_a 1 2 3\n";
        let s = Script::parse(text).unwrap();
        assert_eq!(s.events.len(), 5);
        assert_eq!((s.events[1].frame, &s.events[1].action), (10, &Action::Click(400.0, 300.0)));
        assert_eq!(s.events[1].line, 3);
        assert_eq!(s.events[2].action, Action::Drag(1.0, 2.0, 3.0, 4.0, 5));
        assert_eq!(s.events[4].action, Action::Set(Setting::BladeA, vec![1.0, 2.0, 3.0]));
        let e = Script::parse("1 click 4\n").unwrap_err().to_string();
        assert!(e.contains("script line 1"), "{e}");
        let e = Script::parse("\n2 set colour 1\n").unwrap_err().to_string();
        assert!(e.contains("script line 2") && e.contains("spacing"), "{e}");
        let e = Script::parse("3 set size 1 2\n").unwrap_err().to_string();
        assert!(e.contains("takes 3"), "{e}");
    }

    /// Each line the app once took silently (defect 8): an unknown tool became Select, an
    /// unknown key did nothing, extra words were dropped, and nan, a negative drag spring or a
    /// billion substeps went into the panel.
    #[test]
    fn script_nonsense_is_an_error_naming_the_line_and_the_accepted_values() {
        let cases: &[(&str, &[&str])] = &[
            ("1 tool laser", &["tool", "laser", "select, drag, blade, cut"]),
            ("1 key q", &["unknown key `q`", "space"]),
            ("1 key space space", &["takes a key name", "2 argument"]),
            ("1 click 1 2 3", &["takes X Y", "3 argument"]),
            ("1 release now", &["no arguments"]),
            ("1 set blade_step nan", &["set blade_step", "> 0", "NaN"]),
            ("1 set drag_strength -1e6", &["set drag_strength", ">= 0", "-1000000"]),
            ("1 set substeps 1e9", &["set substeps", "from 1 to 1000"]),
            ("1 set substeps 2.5", &["whole number"]),
            ("1 set spacing 0", &["set spacing", "> 0"]),
            ("1 set gravity 0 inf 0", &["finite"]),
            ("1 set dt", &["takes 1 number"]),
            ("1 engine fast", &["gpu, cpu, auto"]),
            ("1 drag 1 2 3 4 0", &["whole number >= 1"]),
            ("1 camera 0 0 0 0 0 0", &["distance"]),
            ("1 @x key c", &["@STEP"]),
            ("x key c", &["frame number"]),
            ("1 jump", &["unknown action `jump`", "click"]),
            ("1 mesh meshes/blob.obj", &["SCALE PATH", "1 argument"]),
            ("1 mesh 0 meshes/blob.obj", &["scale", "> 0"]),
            ("1 mesh x meshes/blob.obj", &["finite number", "`x`"]),
        ];
        for (line, expected) in cases {
            let text = format!("# header\n{line}\n");
            let e = Script::parse(&text).expect_err(line).to_string();
            assert!(e.contains("script line 2"), "{line}: {e}");
            for part in *expected {
                assert!(e.contains(part), "{line}: `{part}` not in: {e}");
            }
        }
    }

    /// `set elastic` once took any four numbers (ν = 0.5, a negative density) and the body failed
    /// only at the next rebuild; now each number meets its own rule and the error names it.
    #[test]
    fn set_elastic_checks_each_number_and_names_it() {
        let ok = Script::parse("1 set elastic 2e6 0.45 1100 40\n2 set elastic 5e5 0.25 1000 0\n").unwrap();
        assert_eq!(ok.events[0].action, Action::Set(Setting::Elastic, vec![2e6, 0.45, 1100.0, 40.0]));
        let cases: &[(&str, &[&str])] = &[
            ("1 set elastic 0 0.3 1000 0", &["youngs_modulus", "number 1", "> 0", "Pa"]),
            ("1 set elastic 1e5 0.5 1000 0", &["poisson_ratio", "number 2", "from 0.25 to 0.45", "0.5"]),
            ("1 set elastic 1e5 0.2 1000 0", &["poisson_ratio", "from 0.25 to 0.45"]),
            ("1 set elastic 1e5 0.3 -1 0", &["density", "number 3", "kg/m³"]),
            ("1 set elastic 1e5 0.3 1000 -2", &["viscosity", "number 4", ">= 0", "Pa·s"]),
            ("1 set elastic 1e5 0.3 nan 0", &["density", "NaN"]),
            ("1 set elastic 1e5 0.3 1000", &["takes 4 number", "Young's modulus"]),
        ];
        for (line, expected) in cases {
            let e = Script::parse(line).expect_err(line).to_string();
            assert!(e.contains("script line 1") && e.contains("set elastic"), "{line}: {e}");
            for part in *expected {
                assert!(e.contains(part), "{line}: `{part}` not in: {e}");
            }
        }
        // The same check the app applies to a panel value.
        assert!(Setting::Elastic.check(&[1e5, 0.46, 1000.0, 0.0]).is_err());
        assert!(Setting::Elastic.check(&[1e5, 0.45, 1000.0, 0.0]).is_ok());
    }

    /// What the recorder writes reads back as the same actions, bit for bit.
    #[test]
    fn recorded_lines_read_back_bit_for_bit() {
        let actions = vec![
            Action::Press(640.123_5, 0.1),
            Action::Move(1.0e-7, 799.5),
            Action::Release,
            Action::Key(Key::Space),
            Action::Tool(Tool::Blade),
            Action::Set(Setting::Blade, vec![0.1, 0.2, 0.3, 1.1, 1.2, 1.3, 0.7, 0.8, 0.9, 0.2]),
            Action::Set(Setting::Gravity, vec![0.0, -9.81, std::f32::consts::PI]),
            Action::Set(Setting::Elastic, vec![1.234_567e6, 0.45, 1070.3, 0.1]),
            Action::Engine(springcut::Backend::Cpu),
            Action::Integrator(Some(Integrator::VelocityVerlet)),
            Action::Integrator(None),
            Action::Mode(CutMode::Discrete),
            Action::Camera([1.0, 0.5, 1.0, 0.5, 0.3, 3.333_333_3]),
            Action::Window(1280, 800),
            Action::Path("/tmp/a dir/s.snapshot".into()),
            Action::Recover(true),
            Action::Key(Key::CtrlS),
            Action::Mesh(0.123_456_79, "meshes/a blob.obj".into()),
            Action::ExportDir("/tmp/an export".into()),
        ];
        let text: String = actions.iter().enumerate().map(|(n, a)| format!("{n} @{} {a}\n", 10 * n)).collect();
        let s = Script::parse(&text).unwrap();
        for (n, (e, a)) in s.events.iter().zip(&actions).enumerate() {
            assert_eq!((e.frame, e.step), (n as u64, Some(10 * n as u64)));
            assert_eq!(&e.action, a, "line {}", n + 1);
            if let (Action::Set(_, x), Action::Set(_, y)) = (&e.action, a) {
                assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
            }
        }
    }
}
