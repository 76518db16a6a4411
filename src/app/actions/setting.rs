//! The panel fields a script (`set NAME VALUES…`) and the panels change, one [`Setting`] each:
//! its script name, how many numbers it takes and what each may be are spelled once, in
//! [`Setting::spec`]; the parser, the recorder, the panels' ranges and `apply` all read them there.

use springcut::Elastic;
use springcut::Error;

/// The most integration steps (or solver iterations) per frame a panel or a script may ask
/// for: beyond it one frame takes minutes and the window stops answering.
pub const MAX_STEPS_PER_FRAME: u32 = 1000;

/// What values a panel field takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// Any finite number.
    Finite,
    /// Finite and > 0.
    Positive,
    /// Finite and >= 0.
    NonNegative,
    /// A whole number in this range.
    Count(u32, u32),
    /// Finite, strictly between the two.
    Between(f32, f32),
    /// Finite, from the first to the second, both included.
    Within(f32, f32),
    /// 0 (off) or a positive finite number.
    OffOrPositive,
}

impl Rule {
    fn accepts(self, v: f32) -> bool {
        match self {
            Rule::Finite => v.is_finite(),
            Rule::Positive => v.is_finite() && v > 0.0,
            Rule::NonNegative => v.is_finite() && v >= 0.0,
            Rule::Count(lo, hi) => v.fract() == 0.0 && v >= lo as f32 && v <= hi as f32,
            Rule::Between(lo, hi) => v.is_finite() && v > lo && v < hi,
            Rule::Within(lo, hi) => v.is_finite() && v >= lo && v <= hi,
            Rule::OffOrPositive => v.is_finite() && v >= 0.0,
        }
    }

    fn describe(self) -> String {
        match self {
            Rule::Finite => "finite numbers".into(),
            Rule::Positive => "finite numbers > 0".into(),
            Rule::NonNegative => "finite numbers >= 0".into(),
            Rule::Count(lo, hi) => format!("a whole number from {lo} to {hi}"),
            Rule::Between(lo, hi) => format!("a number strictly between {lo} and {hi}"),
            Rule::Within(lo, hi) => format!("a number from {lo} to {hi}"),
            Rule::OffOrPositive => "0 (off) or a finite number > 0".into(),
        }
    }
}

/// One number of a [`Setting`] whose numbers each have their own rule.
#[derive(Debug, Clone, Copy)]
pub struct Part {
    /// The number's name, as the scene file calls it (`poisson_ratio`).
    pub name: &'static str,
    /// Its unit, for messages and the panel ("" for none).
    pub unit: &'static str,
    /// What it may be.
    pub rule: Rule,
}

/// The numbers of `set elastic`, in order: the body's physical material (the scene file's field
/// names; ν's range is the one [`Elastic::POISSON_RANGE`] supports).
pub const ELASTIC_PARTS: &[Part] = &[
    Part { name: "youngs_modulus", unit: "Pa", rule: Rule::Positive },
    Part {
        name: "poisson_ratio",
        unit: "",
        rule: Rule::Within(*Elastic::POISSON_RANGE.start(), *Elastic::POISSON_RANGE.end()),
    },
    Part { name: "density", unit: "kg/m³", rule: Rule::Positive },
    Part { name: "viscosity", unit: "Pa·s", rule: Rule::NonNegative },
];

/// A panel field a script can set (`set NAME VALUES…`). Body fields take effect on the next
/// rebuild (R or the Rebuild button), forces rebuild at once, blade fields re-make the blade.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Setting {
    /// The body the Body panel edits.
    Body,
    /// A cuboid body's size.
    Size,
    /// The body's particle spacing.
    Spacing,
    /// The lattice form's three spring constants.
    Stiffness,
    /// The lattice form's damping.
    Damping,
    /// The physical material: E, ν, ρ, η.
    Elastic,
    /// The lattice form's mass per particle.
    Mass,
    /// The time step.
    Dt,
    /// Integration steps per frame.
    Substeps,
    /// dt from the physics, at this phase error per step.
    Accuracy,
    /// Solver sweeps or CG iterations.
    Iterations,
    /// Implicit Euler's residual reduction.
    Tolerance,
    /// Gravity.
    Gravity,
    /// Wind.
    Wind,
    /// Air drag.
    Drag,
    /// The whole blade: A, B, D and the width.
    Blade,
    /// The blade's edge start.
    BladeA,
    /// The blade's edge end.
    BladeB,
    /// The blade's direction point.
    BladeD,
    /// The blade's width.
    BladeWidth,
    /// The blade's step Δs.
    BladeStep,
    /// The continuous blade's speed.
    BladeSpeed,
    /// The Drag tool's spring.
    DragStrength,
}

/// What [`Setting::spec`] says of a setting.
#[derive(Debug, Clone, Copy)]
pub struct Spec {
    /// The name after `set`.
    pub name: &'static str,
    /// How many numbers follow it.
    pub count: usize,
    /// What each number may be (when `parts` is empty).
    pub rule: Rule,
    /// What the field is, for messages and the docs.
    pub what: &'static str,
    /// For a field whose numbers differ in kind (`elastic`), each number's name, unit and rule.
    pub parts: &'static [Part],
}

const fn spec(name: &'static str, count: usize, rule: Rule, what: &'static str) -> Spec {
    Spec { name, count, rule, what, parts: &[] }
}

impl Setting {
    /// Every setting, in the order the docs list them.
    pub const ALL: &'static [Setting] = &[
        Setting::Body,
        Setting::Size,
        Setting::Spacing,
        Setting::Stiffness,
        Setting::Damping,
        Setting::Elastic,
        Setting::Mass,
        Setting::Dt,
        Setting::Substeps,
        Setting::Accuracy,
        Setting::Iterations,
        Setting::Tolerance,
        Setting::Gravity,
        Setting::Wind,
        Setting::Drag,
        Setting::Blade,
        Setting::BladeA,
        Setting::BladeB,
        Setting::BladeD,
        Setting::BladeWidth,
        Setting::BladeStep,
        Setting::BladeSpeed,
        Setting::DragStrength,
    ];

    /// The setting's name, count, rules and description: the one place each is spelled (the
    /// library's rules: finite, positive where a length or time, whole numbers for counts,
    /// steps per frame bounded).
    pub const fn spec(self) -> Spec {
        use Rule::*;
        match self {
            Setting::Body => {
                spec("body", 1, Count(0, springcut::MAX_BODIES as u32 - 1), "the body the Body panel edits (0-based)")
            }
            Setting::Size => spec("size", 3, Positive, "the body's size in metres"),
            Setting::Spacing => spec("spacing", 1, Positive, "the body's particle spacing in metres"),
            Setting::Stiffness => spec(
                "stiffness",
                3,
                NonNegative,
                "the lattice form: structural, shear and bend stiffness in N/m (an elastic body switches to it)",
            ),
            Setting::Damping => spec(
                "damping",
                1,
                NonNegative,
                "the lattice form: link damping in N·s/m (an elastic body switches to it)",
            ),
            Setting::Elastic => Spec {
                name: "elastic",
                count: ELASTIC_PARTS.len(),
                rule: Finite,
                what: "the physical material: Young's modulus E in Pa, Poisson's ratio ν, density ρ in kg/m³, viscosity η in Pa·s",
                parts: ELASTIC_PARTS,
            },
            Setting::Mass => spec("mass", 1, Positive, "mass per particle in kg (the lattice form)"),
            Setting::Dt => spec("dt", 1, Positive, "time step in seconds (turns dt from the physics off)"),
            Setting::Substeps => spec("substeps", 1, Count(1, MAX_STEPS_PER_FRAME), "integration steps per frame"),
            Setting::Accuracy => {
                spec("accuracy", 1, OffOrPositive, "dt from the physics: phase error per step in radians, 0 = off")
            }
            Setting::Iterations => {
                spec("iterations", 1, Count(1, MAX_STEPS_PER_FRAME), "solver sweeps or CG iterations per step")
            }
            Setting::Tolerance => spec("tolerance", 1, Between(0.0, 1.0), "implicit Euler's residual reduction"),
            Setting::Gravity => spec("gravity", 3, Finite, "gravity in m/s² (rebuilds at once)"),
            Setting::Wind => spec("wind", 3, Finite, "wind in m/s (rebuilds at once)"),
            Setting::Drag => spec("drag", 1, NonNegative, "air drag in 1/s (rebuilds at once)"),
            Setting::Blade => spec("blade", 10, Finite, "the whole blade: A, B, D (3 numbers each) and the width"),
            Setting::BladeA => spec("blade_a", 3, Finite, "the blade's edge start A"),
            Setting::BladeB => spec("blade_b", 3, Finite, "the blade's edge end B"),
            Setting::BladeD => spec("blade_d", 3, Finite, "the blade's direction point D"),
            Setting::BladeWidth => spec("blade_width", 1, Positive, "the blade's width in metres"),
            Setting::BladeStep => spec("blade_step", 1, Positive, "the blade's step Δs in metres"),
            Setting::BladeSpeed => spec("blade_speed", 1, Positive, "the continuous blade's speed in m/s"),
            Setting::DragStrength => spec("drag_strength", 1, NonNegative, "the Drag tool's spring in N/m"),
        }
    }

    /// The name after `set`.
    pub const fn name(self) -> &'static str {
        self.spec().name
    }

    /// How many numbers it takes.
    pub const fn count(self) -> usize {
        self.spec().count
    }

    /// The rule number `i` (0-based) must meet, and its name if it has one.
    pub fn rule_of(self, i: usize) -> (Rule, Option<&'static Part>) {
        let s = self.spec();
        match s.parts.get(i) {
            Some(part) => (part.rule, Some(part)),
            None => (s.rule, None),
        }
    }

    /// Checks `values` for this field: the number of values and each against its rule. The
    /// error names the field and what it takes. The script reader and `apply` both check so.
    pub fn check(self, values: &[f32]) -> Result<(), Error> {
        let s = self.spec();
        let field = || format!("set {}", s.name);
        if values.len() != s.count {
            return Err(Error::field(
                field(),
                format!("takes {} number(s) ({}), got {}", s.count, s.what, values.len()),
            ));
        }
        for (i, &v) in values.iter().enumerate() {
            match self.rule_of(i) {
                (rule, _) if rule.accepts(v) => {}
                (rule, Some(part)) => {
                    let unit = if part.unit.is_empty() { String::new() } else { format!(" in {}", part.unit) };
                    return Err(Error::field(
                        field(),
                        format!("{} (number {}) takes {}{unit}, got {v}", part.name, i + 1, rule.describe()),
                    ));
                }
                (rule, None) => {
                    return Err(Error::field(field(), format!("takes {} ({}), got {v}", rule.describe(), s.what)));
                }
            }
        }
        if self == Setting::Blade && values[9] <= 0.0 {
            return Err(Error::field(field(), format!("the width (10th number) must be > 0, got {}", values[9])));
        }
        Ok(())
    }

    /// The names, for messages.
    pub(crate) fn names() -> String {
        Self::ALL.iter().map(|s| s.name()).collect::<Vec<_>>().join(", ")
    }
}

impl std::str::FromStr for Setting {
    type Err = Error;

    /// The setting called `name`, or an error listing the names.
    fn from_str(name: &str) -> Result<Self, Error> {
        Self::ALL
            .iter()
            .copied()
            .find(|s| s.name() == name)
            .ok_or_else(|| Error::field("set", format!("has no field `{name}`; it sets one of {}", Self::names())))
    }
}

impl std::fmt::Display for Setting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every setting reads back from its name, and no two share one.
    #[test]
    fn every_setting_parses_from_its_one_name() {
        for &s in Setting::ALL {
            assert_eq!(s.name().parse::<Setting>().unwrap(), s);
        }
        let mut names: Vec<&str> = Setting::ALL.iter().map(|s| s.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Setting::ALL.len());
        let e = "colour".parse::<Setting>().unwrap_err().to_string();
        assert!(e.contains("colour") && e.contains("spacing"), "{e}");
    }
}
