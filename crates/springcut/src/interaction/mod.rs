//! Interaction without a window: the orbit camera and its rays, picking, selection, dragging
//! and the three-click blade editor. The app feeds them pixels; tests feed them synthetic
//! clicks.

mod blade_editor;
mod camera;
mod drag;

pub use crate::geometry::Ray;
pub use blade_editor::{BladeEditor, BladePoint};
pub use camera::Camera;
pub use drag::Drag;

use glam::{Vec2, Vec3};

use crate::error::Error;
use crate::simulation::Simulation;

/// The 3D point a click means: where the ray meets the body (the front of the picked particle's
/// sphere), otherwise where it meets the plane through the body's centroid facing the camera.
pub fn click_point(sim: &Simulation, camera: &Camera, pixel: Vec2, viewport: Vec2) -> Result<Vec3, Error> {
    let ray = camera.ray(pixel, viewport);
    if let Some(hit) = sim.pick(&ray)? {
        return Ok(ray.at(hit.distance));
    }
    let centre = sim.centroid()?;
    let t = ray.hit_plane(centre, camera.forward()).unwrap_or((centre - ray.origin).dot(ray.direction));
    Ok(ray.at(t))
}

/// Selection by clicking: toggles the selected flag of the particle under the pixel and returns
/// it; a click in empty space changes nothing.
pub fn click_select(sim: &mut Simulation, camera: &Camera, pixel: Vec2, viewport: Vec2) -> Result<Option<u32>, Error> {
    let Some(hit) = sim.pick(&camera.ray(pixel, viewport))? else { return Ok(None) };
    sim.toggle_selected(hit.particle)?;
    Ok(Some(hit.particle))
}
