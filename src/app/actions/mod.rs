//! Commands as values: everything the user does to the app is an [`Action`]. The mouse and the
//! keys (`input.rs`), the panels (`panels.rs`), a replayed script (`script.rs`) all make
//! actions, and one path, `App::apply` (`apply.rs`), changes the state and hands each action it
//! took to the recorder, which writes it as the script line that replays it.

mod apply;
mod setting;

pub(super) use apply::{elastic_body, lattice_body};
pub use setting::{ELASTIC_PARTS, MAX_STEPS_PER_FRAME, Part, Rule, Setting, Spec};

use springcut::CutMode;
use springcut::Integrator;

/// The tool the left mouse button uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tool {
    /// Click toggles a particle's selection.
    Select,
    /// Press and move pulls a particle.
    Drag,
    /// Three clicks place A, B and D.
    Blade,
    /// Keys and buttons advance the blade.
    Cut,
}

impl Tool {
    /// Every tool, in the order of keys 1–4.
    pub const ALL: [Tool; 4] = [Tool::Select, Tool::Drag, Tool::Blade, Tool::Cut];

    /// The names `tool` takes, in the order of keys 1–4.
    pub const NAMES: &'static [&'static str] = &["select", "drag", "blade", "cut"];

    /// The tool's name in scripts.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The key that picks it.
    pub fn key(self) -> Key {
        [Key::One, Key::Two, Key::Three, Key::Four][self as usize]
    }
}

impl std::str::FromStr for Tool {
    type Err = springcut::ParseNameError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        let at = Self::NAMES.iter().position(|n| *n == name);
        at.map(|i| Self::ALL[i]).ok_or_else(|| springcut::ParseNameError::new("tool", name, Self::NAMES))
    }
}

/// A key the app answers (`key NAME` in a script). Several keys may do one thing (C and Enter
/// advance the blade); each keeps its own name so that a recording says which was pressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Key {
    /// Play / pause.
    Space,
    /// One step.
    N,
    /// Reset: rebuild from the panel's scene.
    R,
    /// Frame the body.
    F,
    /// Advance the blade by Δs.
    C,
    /// As C.
    Enter,
    /// Back the blade up.
    B,
    /// As B.
    Backspace,
    /// Δs × 1.5.
    Plus,
    /// As +.
    Equals,
    /// Δs / 1.5.
    Minus,
    /// The Select tool.
    One,
    /// The Drag tool.
    Two,
    /// The Blade tool.
    Three,
    /// The Cut tool.
    Four,
    /// Help.
    H,
    /// As H.
    F1,
    /// Continuous blade motion on or off.
    V,
    /// Remove the piece under the cursor.
    X,
    /// As X.
    Delete,
    /// Save a snapshot.
    CtrlS,
    /// Open the snapshot.
    CtrlO,
    /// Export every piece.
    E,
}

impl Key {
    /// Every key, in the order the docs list them.
    pub const ALL: &'static [Key] = &[
        Key::Space,
        Key::N,
        Key::R,
        Key::F,
        Key::C,
        Key::Enter,
        Key::B,
        Key::Backspace,
        Key::Plus,
        Key::Equals,
        Key::Minus,
        Key::One,
        Key::Two,
        Key::Three,
        Key::Four,
        Key::H,
        Key::F1,
        Key::V,
        Key::X,
        Key::Delete,
        Key::CtrlS,
        Key::CtrlO,
        Key::E,
    ];

    /// The key's name in scripts (and what the window's keyboard names it).
    pub const fn name(self) -> &'static str {
        match self {
            Key::Space => "space",
            Key::N => "n",
            Key::R => "r",
            Key::F => "f",
            Key::C => "c",
            Key::Enter => "enter",
            Key::B => "b",
            Key::Backspace => "backspace",
            Key::Plus => "+",
            Key::Equals => "=",
            Key::Minus => "-",
            Key::One => "1",
            Key::Two => "2",
            Key::Three => "3",
            Key::Four => "4",
            Key::H => "h",
            Key::F1 => "f1",
            Key::V => "v",
            Key::X => "x",
            Key::Delete => "delete",
            Key::CtrlS => "ctrl+s",
            Key::CtrlO => "ctrl+o",
            Key::E => "e",
        }
    }

    /// The key called `name`, if the app answers it.
    pub fn named(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|k| k.name() == name)
    }
}

/// One thing the user does: a script line, a key, a mouse event or a panel edit.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Left click at a pixel.
    Click(f32, f32),
    /// Left-button drag from one pixel to another over a number of frames.
    Drag(f32, f32, f32, f32, u64),
    /// Left button pressed at a pixel (the cursor moves there first).
    Press(f32, f32),
    /// The cursor moves to a pixel.
    Move(f32, f32),
    /// Left button released.
    Release,
    /// A key.
    Key(Key),
    /// Switch tool.
    Tool(Tool),
    /// Enter values into a panel field (checked against [`Setting::check`]).
    Set(Setting, Vec<f32>),
    /// Pick the engine in the Simulation panel: `auto`, `gpu` or `cpu`.
    Engine(springcut::Backend),
    /// Pick the integrator in the Simulation panel, or `None` for `auto` (the scene's cheapest
    /// at its accuracy, `Scene::choose_integrator`); takes effect on Reset.
    Integrator(Option<Integrator>),
    /// Pick the blade's cut mode in the Blade panel.
    Mode(CutMode),
    /// Put the camera here: target x y z, yaw, pitch (radians), distance (m).
    Camera([f32; 6]),
    /// The window's inner size in pixels.
    Window(u32, u32),
    /// The Snapshot panel's path field: where Save (Ctrl+S) writes and Open (Ctrl+O) reads.
    Path(String),
    /// The answer to the recovery prompt after a crash: `yes` restores the autosaved state,
    /// `no` discards it.
    Recover(bool),
    /// The Body panel's Load: the edited body becomes the mesh file (the path, the rest of the
    /// line) scaled by the number, at the body's spacing.
    Mesh(f32, String),
    /// The Snapshot panel's export directory: where Export pieces (E) writes.
    ExportDir(String),
}
