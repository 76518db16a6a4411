//! The blade editor: three clicks place A, B and D; any point can be moved later.

use glam::{Vec2, Vec3};

use super::Camera;
use crate::blade::Blade;
use crate::error::Error;

/// One of the blade's defining points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BladePoint {
    /// Edge start.
    A,
    /// Edge end.
    B,
    /// Direction point.
    D,
}

/// Collects A, B and D from clicks, in that order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BladeEditor {
    points: Vec<Vec3>,
}

impl BladeEditor {
    /// An editor waiting for A.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes the next click; once A, B and D are known, further clicks start a new blade.
    pub fn click(&mut self, point: Vec3) {
        if self.points.len() == 3 {
            self.points.clear();
        }
        self.points.push(point);
    }

    /// Which point the next click places, `None` when all three are placed.
    pub fn next(&self) -> Option<BladePoint> {
        [BladePoint::A, BladePoint::B, BladePoint::D].get(self.points.len()).copied()
    }

    /// The points placed so far (for the live preview).
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    /// An editor holding an existing blade's A, B and D, so they can be grabbed and moved.
    pub fn from_blade(blade: &Blade) -> Self {
        Self { points: vec![blade.a(), blade.b(), blade.direction_point()] }
    }

    /// The placed point whose projection lies within `tolerance` pixels of `pixel`, nearest
    /// first.
    pub fn grab(&self, camera: &Camera, pixel: Vec2, viewport: Vec2, tolerance: f32) -> Option<BladePoint> {
        let names = [BladePoint::A, BladePoint::B, BladePoint::D];
        self.points
            .iter()
            .zip(names)
            .filter_map(|(p, name)| camera.project(*p, viewport).map(|q| (q.distance(pixel), name)))
            .filter(|(d, _)| *d <= tolerance)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, name)| name)
    }

    /// Moves a grabbed point to where the cursor's ray meets the plane through the point facing
    /// the camera; returns the new position.
    pub fn drag_point(&mut self, which: BladePoint, camera: &Camera, pixel: Vec2, viewport: Vec2) -> Option<Vec3> {
        let at = *self.points.get(which as usize)?;
        let ray = camera.ray(pixel, viewport);
        let to = ray.at(ray.hit_plane(at, camera.forward())?);
        self.move_point(which, to);
        Some(to)
    }

    /// Moves a placed point (grabbed in the view or edited in the panel).
    pub fn move_point(&mut self, which: BladePoint, to: Vec3) {
        let k = which as usize;
        if k < self.points.len() {
            self.points[k] = to;
        }
    }

    /// The blade, once all three points are placed: an error when they do not make one
    /// (A = B, D on the line AB).
    pub fn blade(&self, width: f32) -> Option<Result<Blade, Error>> {
        match self.points.as_slice() {
            [a, b, d] => Some(Blade::new(*a, *b, *d, width)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_clicks_make_the_blade_and_moving_d_turns_it() {
        let mut editor = BladeEditor::new();
        assert!(editor.blade(0.2).is_none());
        editor.click(Vec3::new(0.0, 1.0, 0.0));
        editor.click(Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(editor.next(), Some(BladePoint::D));
        editor.click(Vec3::new(0.5, 2.0, 0.0));
        let blade = editor.blade(0.2).unwrap().unwrap();
        assert!((blade.direction() - Vec3::Y).length() < 1e-6);
        editor.move_point(BladePoint::D, Vec3::new(0.5, 1.0, 1.0));
        let turned = editor.blade(0.2).unwrap().unwrap();
        assert!((turned.direction() - Vec3::Z).length() < 1e-6);
        editor.move_point(BladePoint::B, Vec3::new(0.0, 1.0, 0.0));
        assert!(editor.blade(0.2).unwrap().is_err(), "A = B is an error, not a blade");
    }
}
