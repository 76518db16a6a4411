//! App scripts: well-formed lines from the grammar of `Script::parse`, then mutated (words
//! dropped, duplicated, replaced by weird tokens, lines truncated), parsed.

use springcut::app::script::{Action, SETTINGS, Script};

use super::rng::{Rng, tally};

const WORDS: &[&str] = &[
    "click",
    "drag",
    "key",
    "tool",
    "set",
    "engine",
    "space",
    "r",
    "select",
    "blade",
    "cut",
    "cpu",
    "gpu",
    "auto",
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e30",
    "1e-30",
    "18446744073709551616",
    "-0",
    "#",
    "size",
    "spacing",
    "dt",
    "",
    "é",
    "\t",
];

fn number(rng: &mut Rng) -> String {
    if rng.chance(0.8) { format!("{}", rng.range(0.0, 1000.0)) } else { format!("{}", rng.weird()) }
}

/// A line the grammar accepts, and whether it is one (a `#` comment is not an event).
fn good_line(rng: &mut Rng) -> String {
    let frame = rng.below(1000);
    let action = match rng.below(6) {
        0 => format!("click {} {}", number(rng), number(rng)),
        1 => format!("drag {} {} {} {} {}", number(rng), number(rng), number(rng), number(rng), number(rng)),
        2 => format!("key {}", rng.pick(&["space", "r", "x", "Delete", "c"])),
        3 => format!("tool {}", rng.pick(&["select", "drag", "blade", "cut"])),
        4 => format!("engine {}", rng.pick(&["auto", "gpu", "cpu"])),
        _ => {
            let (name, count) = *rng.pick(SETTINGS);
            let values: Vec<String> = (0..count).map(|_| number(rng)).collect();
            format!("set {name} {}", values.join(" "))
        }
    };
    format!("{frame} {action}")
}

fn mutate(rng: &mut Rng, line: &str) -> String {
    let mut words: Vec<String> = line.split(' ').map(String::from).collect();
    match rng.below(5) {
        0 if words.len() > 1 => {
            let i = rng.below(words.len() as u64) as usize;
            words.remove(i);
        }
        1 => {
            let i = rng.below(words.len() as u64) as usize;
            words[i] = rng.pick(WORDS).to_string();
        }
        2 => {
            let i = rng.below(words.len() as u64) as usize;
            let w = words[i].clone();
            words.insert(i, w);
        }
        3 => words.push(rng.pick(WORDS).to_string()),
        _ => {
            let s = words.join(" ");
            let cut = rng.below(s.len() as u64 + 1) as usize;
            let cut = (0..=cut).rev().find(|&c| s.is_char_boundary(c)).unwrap();
            return s[..cut].to_string();
        }
    }
    words.join(" ")
}

/// Parses a well-formed script (it must give one event per line, in order) and a mutated one
/// (no panic; an error names a line that exists and is not blank).
pub(crate) fn run(seed: u64) {
    let mut rng = Rng::new(seed);
    let lines: Vec<String> = (0..1 + rng.below(12)).map(|_| good_line(&mut rng)).collect();
    let text = lines.join("\n");
    let script = Script::parse(&text).unwrap_or_else(|e| panic!("a well-formed script fails: {e}\n{text}"));
    assert_eq!(script.events.len(), lines.len(), "{text}");
    for ((frame, action), line) in script.events.iter().zip(&lines) {
        assert_eq!(frame.to_string(), line.split(' ').next().unwrap(), "{line}");
        let word = line.split(' ').nth(1).unwrap();
        let kind = match action {
            Action::Click(..) => "click",
            Action::Drag(..) => "drag",
            Action::Key(_) => "key",
            Action::Tool(_) => "tool",
            Action::Set(..) => "set",
            Action::Engine(_) => "engine",
        };
        assert_eq!(kind, word, "{line}");
    }
    let mut mutated = lines.clone();
    for _ in 0..1 + rng.below(3) {
        let i = rng.below(mutated.len() as u64) as usize;
        mutated[i] = mutate(&mut rng, &mutated[i]);
    }
    let text = mutated.join("\n");
    // Unknown tools, nan values and extra words are accepted today (defect 8 of issue 17, being
    // fixed): only the errors that come are checked, not which lines must give one.
    if let Err(e) = Script::parse(&text) {
        tally::add(&tally::SCRIPT_REJECTED, 1);
        let message = e.to_string();
        let line = message
            .split("script line ")
            .nth(1)
            .and_then(|rest| rest.split(|c: char| !c.is_ascii_digit()).next())
            .and_then(|n| n.parse::<usize>().ok())
            .unwrap_or_else(|| panic!("error names no line: {message}\n{text}"));
        let named = text.lines().nth(line - 1).unwrap_or_else(|| panic!("line {line} does not exist: {message}"));
        assert!(!named.split('#').next().unwrap().trim().is_empty(), "line {line} is blank: {message}");
    }
}
