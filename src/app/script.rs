//! Scripted input for window tests: one event per line, `FRAME ACTION ARGS`, e.g.
//! `10 click 400 300`, `20 drag 400 300 480 300 30` (press, move over 30 frames, release),
//! `5 key space`, `1 tool select`, `30 engine cpu` (the Simulation panel's engine), and `8 set spacing 0.0001` (what typing a value into a panel
//! field does; see [`SETTINGS`]). `#` starts a comment.

use crate::error::Error;

/// One scripted action.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Left click at a pixel.
    Click(f32, f32),
    /// Left-button drag from one pixel to another over a number of frames.
    Drag(f32, f32, f32, f32, u64),
    /// A key by name (see `App::key`).
    Key(String),
    /// Switch tool: select, drag, blade, cut.
    Tool(String),
    /// Enter values into a panel field, by name (one of [`SETTINGS`]).
    Set(String, Vec<f32>),
    /// Pick the engine in the Simulation panel: `auto`, `gpu` or `cpu`.
    Engine(crate::Backend),
}

/// Panel fields a script can set, with how many numbers each takes.
pub const SETTINGS: &[(&str, usize)] = &[
    ("size", 3),
    ("spacing", 1),
    ("dt", 1),
    ("substeps", 1),
    ("gravity", 3),
    ("blade_a", 3),
    ("blade_b", 3),
    ("blade_d", 3),
    ("blade_width", 1),
    ("blade_step", 1),
    ("drag_strength", 1),
];

/// Actions by frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Script {
    /// (frame, action), in file order.
    pub events: Vec<(u64, Action)>,
}

impl Script {
    /// Parses a script; errors name the line.
    pub fn parse(text: &str) -> Result<Self, Error> {
        let mut events = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let bad = |why: &str| Error::InvalidField {
                field: format!("script line {}", n + 1),
                message: format!("{why}: `{line}`"),
            };
            let words: Vec<&str> = line.split_whitespace().collect();
            let frame: u64 = words[0].parse().map_err(|_| bad("starts with a frame number"))?;
            let num = |i: usize| -> Result<f32, Error> {
                words.get(i).and_then(|w| w.parse().ok()).ok_or_else(|| bad("needs numbers"))
            };
            let action = match words.get(1).copied() {
                Some("click") => Action::Click(num(2)?, num(3)?),
                Some("drag") => Action::Drag(num(2)?, num(3)?, num(4)?, num(5)?, num(6)?.max(1.0) as u64),
                Some("key") => Action::Key(words.get(2).ok_or_else(|| bad("needs a key name"))?.to_string()),
                Some("engine") => {
                    let name = words.get(2).copied().unwrap_or("");
                    Action::Engine(name.parse().map_err(|e: crate::ParseNameError| bad(&e.to_string()))?)
                }
                Some("tool") => Action::Tool(words.get(2).ok_or_else(|| bad("needs a tool name"))?.to_string()),
                Some("set") => {
                    let name = words.get(2).copied().unwrap_or("");
                    let Some(&(_, count)) = SETTINGS.iter().find(|(n, _)| *n == name) else {
                        let names: Vec<&str> = SETTINGS.iter().map(|(n, _)| *n).collect();
                        return Err(bad(&format!("sets one of {}", names.join(", "))));
                    };
                    if words.len() != 3 + count {
                        return Err(bad(&format!("`set {name}` takes {count} number(s)")));
                    }
                    Action::Set(name.to_string(), (3..3 + count).map(num).collect::<Result<_, _>>()?)
                }
                _ => return Err(bad("expects click, drag, key, tool, set or engine")),
            };
            events.push((frame, action));
        }
        Ok(Self { events })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_action_and_names_bad_lines() {
        let text = "# demo\n1 tool blade\n10 click 400 300\n20 drag 1 2 3 4 5\n30 key space\n31 set blade_a 1 2 3\n";
        let s = Script::parse(text).unwrap();
        assert_eq!(s.events.len(), 5);
        assert_eq!(s.events[1], (10, Action::Click(400.0, 300.0)));
        assert_eq!(s.events[2], (20, Action::Drag(1.0, 2.0, 3.0, 4.0, 5)));
        assert_eq!(s.events[4], (31, Action::Set("blade_a".into(), vec![1.0, 2.0, 3.0])));
        let e = Script::parse("1 click 4\n").unwrap_err().to_string();
        assert!(e.contains("script line 1"), "{e}");
        let e = Script::parse("\n2 set colour 1\n").unwrap_err().to_string();
        assert!(e.contains("script line 2") && e.contains("spacing"), "{e}");
        let e = Script::parse("3 set size 1 2\n").unwrap_err().to_string();
        assert!(e.contains("takes 3"), "{e}");
    }
}
