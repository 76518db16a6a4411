//! App scripts: well-formed lines from the grammar of `Script::parse`, the same with a non-finite
//! number (refused), then mutated (words dropped, duplicated, replaced by weird tokens, lines
//! truncated), parsed.

use springcut::{Backend, CutMode, Integrator};
use springcut_cli::app::script::Script;
use springcut_cli::app::{Action, Key, Rule, Setting, Tool};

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

fn finite(rng: &mut Rng) -> String {
    format!("{}", rng.range(0.0, 1000.0))
}

/// A value the rule accepts.
fn accepted(rng: &mut Rng, rule: Rule) -> String {
    match rule {
        Rule::Finite => format!("{}", rng.range(-10.0, 10.0)),
        Rule::Positive => format!("{}", rng.range(0.001, 10.0)),
        Rule::NonNegative => format!("{}", rng.range(0.0, 10.0)),
        Rule::Count(lo, hi) => format!("{}", lo as u64 + rng.below((hi - lo) as u64 + 1)),
        Rule::Between(lo, hi) => format!("{}", lo + (hi - lo) * rng.range(0.01, 0.99)),
        Rule::Within(lo, hi) => format!("{}", lo + (hi - lo) * rng.range(0.001, 0.999)),
        Rule::OffOrPositive => {
            if rng.chance(0.3) {
                "0".into()
            } else {
                format!("{}", rng.range(0.001, 1.0))
            }
        }
    }
}

/// A line the grammar accepts, its action word, and the positions of its numeric arguments.
fn good_line(rng: &mut Rng) -> (String, &'static str, Vec<usize>) {
    let frame = rng.below(1000);
    let stamp = if rng.chance(0.2) { format!(" @{}", rng.below(100_000)) } else { String::new() };
    let (word, args, numeric): (&str, Vec<String>, Vec<usize>) = match rng.below(12) {
        0 => ("click", vec![finite(rng), finite(rng)], vec![0, 1]),
        1 => ("press", vec![finite(rng), finite(rng)], vec![0, 1]),
        2 => ("move", vec![finite(rng), finite(rng)], vec![0, 1]),
        3 => ("release", vec![], vec![]),
        4 => (
            "drag",
            vec![finite(rng), finite(rng), finite(rng), finite(rng), format!("{}", 1 + rng.below(60))],
            vec![0, 1, 2, 3, 4],
        ),
        5 => ("key", vec![rng.pick(Key::ALL).name().to_string()], vec![]),
        6 => ("tool", vec![rng.pick(Tool::NAMES).to_string()], vec![]),
        7 => ("engine", vec![rng.pick(Backend::NAMES).to_string()], vec![]),
        8 => ("integrator", vec![rng.pick(Integrator::NAMES).to_string()], vec![]),
        9 => ("mode", vec![rng.pick(CutMode::NAMES).to_string()], vec![]),
        10 => {
            let mut c: Vec<String> = (0..5).map(|_| finite(rng)).collect();
            c.push(format!("{}", rng.range(0.1, 10.0)));
            ("camera", c, vec![0, 1, 2, 3, 4, 5])
        }
        _ => {
            let setting = rng.pick(Setting::ALL);
            let mut args = vec![setting.name().to_string()];
            args.extend((0..setting.count()).map(|i| accepted(rng, setting.rule_of(i).0)));
            if setting.name() == "blade" {
                // The whole blade: its width, the 10th number, is a positive length.
                args[10] = accepted(rng, Rule::Positive);
            }
            ("set", args, (1..=setting.count()).collect())
        }
    };
    let line = format!("{frame}{stamp} {word}{}{}", if args.is_empty() { "" } else { " " }, args.join(" "));
    // Numeric positions as word indices of the whole line.
    let offset = 2 + usize::from(!stamp.is_empty());
    (line, word, numeric.into_iter().map(|i| i + offset).collect())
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

/// Parses a well-formed script (one event per line, in order, each its line's action and
/// line number); the same script with a NaN, an infinity or 1e39 in one numeric argument (it
/// must be refused, naming that line); and a mutated one (no panic; an error names a line that
/// exists and is not blank).
pub(crate) fn run(seed: u64) {
    let mut rng = Rng::new(seed);
    let lines: Vec<(String, &str, Vec<usize>)> = (0..1 + rng.below(12)).map(|_| good_line(&mut rng)).collect();
    let text = lines.iter().map(|l| l.0.as_str()).collect::<Vec<_>>().join("\n");
    let script = Script::parse(&text).unwrap_or_else(|e| panic!("a well-formed script fails: {e}\n{text}"));
    assert_eq!(script.events.len(), lines.len(), "{text}");
    for (n, (event, (line, word, _))) in script.events.iter().zip(&lines).enumerate() {
        assert_eq!(event.frame.to_string(), line.split(' ').next().unwrap(), "{line}");
        assert_eq!(event.line, n + 1, "{line}");
        let kind = match &event.action {
            Action::Click(..) => "click",
            Action::Press(..) => "press",
            Action::Move(..) => "move",
            Action::Release => "release",
            Action::Drag(..) => "drag",
            Action::Key(_) => "key",
            Action::Tool(_) => "tool",
            Action::Set(..) => "set",
            Action::Engine(_) => "engine",
            Action::Integrator(_) => "integrator",
            Action::Mode(_) => "mode",
            Action::Camera(_) => "camera",
            _ => "other",
        };
        assert_eq!(kind, *word, "{line}");
    }
    // A non-finite or overflowing number where a number belongs is refused, naming its line.
    let with_numbers: Vec<usize> = (0..lines.len()).filter(|&i| !lines[i].2.is_empty()).collect();
    if !with_numbers.is_empty() {
        let i = *rng.pick(&with_numbers);
        let mut words: Vec<String> = lines[i].0.split(' ').map(String::from).collect();
        let at = *rng.pick(&lines[i].2);
        words[at] = rng.pick(&["nan", "inf", "-inf", "1e39", "NaN"]).to_string();
        let mut bad: Vec<String> = lines.iter().map(|l| l.0.clone()).collect();
        bad[i] = words.join(" ");
        let text = bad.join("\n");
        match Script::parse(&text) {
            Ok(_) => panic!("a script with `{}` on line {} was accepted", bad[i], i + 1),
            Err(e) => assert!(e.to_string().contains(&format!("script line {}", i + 1)), "{e}"),
        }
    }
    // Its own stream: the other lines draw what they drew before `set elastic` existed.
    elastic_line_refused(&mut Rng::new(seed ^ 0x656C_6173_7469_6321));
    let mut mutated: Vec<String> = lines.iter().map(|l| l.0.clone()).collect();
    for _ in 0..1 + rng.below(3) {
        let i = rng.below(mutated.len() as u64) as usize;
        mutated[i] = mutate(&mut rng, &mutated[i]);
    }
    let text = mutated.join("\n");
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

/// A `set elastic E ν ρ η` line with one number out of its range (E or ρ ≤ 0, ν outside
/// [0.25, 0.45], η < 0) is refused, the error naming that number's field; in range it parses.
fn elastic_line_refused(rng: &mut Rng) {
    let setting = Setting::ALL.iter().find(|s| s.name() == "elastic").expect("`set elastic` is a setting");
    let mut values: Vec<String> = (0..setting.count()).map(|i| accepted(rng, setting.rule_of(i).0)).collect();
    let good = format!("1 set elastic {}", values.join(" "));
    Script::parse(&good).unwrap_or_else(|e| panic!("`{good}` is refused: {e}"));
    let i = rng.below(setting.count() as u64) as usize;
    let (_, part) = setting.rule_of(i);
    let part = part.expect("each number of `set elastic` is named");
    values[i] = match part.name {
        "poisson_ratio" => rng.pick(&["0.2", "0.2499", "0.4501", "0.5", "-0.25"]),
        "viscosity" => rng.pick(&["-1", "-1e-30"]),
        _ => rng.pick(&["0", "-1", "-0"]),
    }
    .to_string();
    let bad = format!("1 set elastic {}", values.join(" "));
    match Script::parse(&bad) {
        Ok(_) => panic!("`{bad}` was accepted"),
        Err(e) => {
            let text = e.to_string();
            assert!(text.contains("script line 1") && text.contains(part.name), "`{bad}`: {text}");
            tally::add(&tally::SCRIPT_REFUSED_MATERIALS, 1);
        }
    }
}
