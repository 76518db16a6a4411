//! The window's mouse and keyboard as actions: the left button and the cursor as `Press`,
//! `Move` and `Release`, the wheel as a `Camera` (zoomed), keys as `Key`. The right and middle
//! buttons and Ctrl are held state that the cursor's moves and the keys read.

use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::keyboard::{Key as WinitKey, NamedKey};

use super::App;
use super::actions::{Action, Key};

impl App {
    /// Handles one input event the UI did not take. While a script replays it is the input:
    /// the window's own pointer and keys would make the replay differ from what was recorded.
    pub(crate) fn input(&mut self, event: &WindowEvent) {
        let scripted = self.options.script.is_some();
        match event {
            WindowEvent::ModifiersChanged(m) => {
                self.ctrl = m.state().control_key() || m.state().super_key();
            }
            WindowEvent::CursorMoved { .. }
            | WindowEvent::MouseInput { .. }
            | WindowEvent::MouseWheel { .. }
            | WindowEvent::KeyboardInput { .. }
                if scripted => {}
            WindowEvent::CursorMoved { position, .. } => {
                self.apply(Action::Move(position.x as f32, position.y as f32));
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let down = *state == ElementState::Pressed;
                match button {
                    MouseButton::Left if down => self.apply(Action::Press(self.cursor.x, self.cursor.y)),
                    MouseButton::Left => self.apply(Action::Release),
                    MouseButton::Right => self.orbiting = down,
                    MouseButton::Middle => self.panning = down,
                    _ => {}
                }
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => *y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                let mut c = self.camera;
                c.zoom(0.9f32.powf(lines));
                self.apply(Action::Camera([c.target.x, c.target.y, c.target.z, c.yaw, c.pitch, c.distance]));
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                if let Some(key) = self.key_of(&event.logical_key) {
                    self.apply(Action::Key(key));
                }
            }
            _ => {}
        }
    }

    /// The app's key for a pressed key, with Ctrl as it is held; `None` for keys it ignores.
    fn key_of(&self, key: &WinitKey) -> Option<Key> {
        match key {
            WinitKey::Named(NamedKey::Space) => Some(Key::Space),
            WinitKey::Named(NamedKey::Enter) => Some(Key::Enter),
            WinitKey::Named(NamedKey::Backspace) => Some(Key::Backspace),
            WinitKey::Named(NamedKey::Delete) => Some(Key::Delete),
            WinitKey::Named(NamedKey::F1) => Some(Key::F1),
            WinitKey::Character(c) if self.ctrl => Key::named(&format!("ctrl+{}", c.to_lowercase())),
            WinitKey::Character(c) => Key::named(&c.to_lowercase()),
            _ => None,
        }
    }
}
