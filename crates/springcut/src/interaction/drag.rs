//! Grab and drag: a spring pulls the grabbed particle towards the cursor's point on the plane
//! through the grab point facing the camera, so the body follows physically instead of the
//! particle being teleported.

use glam::{Vec2, Vec3};

use super::{Camera, Ray};
use crate::error::Error;
use crate::simulation::Simulation;

/// A drag in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drag {
    /// The grabbed particle.
    pub particle: u32,
    /// A point of the drag plane (the grab point).
    pub plane_point: Vec3,
    /// The drag plane's normal (the camera's forward direction at the grab).
    pub plane_normal: Vec3,
    /// Spring stiffness in N/m.
    pub strength: f32,
}

impl Drag {
    /// Grabs the particle under `pixel`, if any.
    pub fn begin(
        sim: &Simulation,
        camera: &Camera,
        pixel: Vec2,
        viewport: Vec2,
        strength: f32,
    ) -> Result<Option<Self>, Error> {
        let ray = camera.ray(pixel, viewport);
        let Some(hit) = sim.pick(&ray)? else { return Ok(None) };
        Ok(Some(Self {
            particle: hit.particle,
            plane_point: ray.at(hit.distance),
            plane_normal: camera.forward(),
            strength,
        }))
    }

    /// Where the cursor at `pixel` wants the particle: its ray's point on the drag plane (the
    /// grab point when the ray runs parallel to the plane).
    pub fn target(&self, ray: &Ray) -> Vec3 {
        ray.hit_plane(self.plane_point, self.plane_normal).map_or(self.plane_point, |t| ray.at(t))
    }

    /// Pulls the particle towards the cursor at `pixel`.
    pub fn update(&self, sim: &mut Simulation, camera: &Camera, pixel: Vec2, viewport: Vec2) -> Result<Vec3, Error> {
        let target = self.target(&camera.ray(pixel, viewport));
        sim.set_drag(self.particle, target, self.strength)?;
        Ok(target)
    }

    /// Lets go: the spring is removed.
    pub fn end(self, sim: &mut Simulation) -> Result<(), Error> {
        sim.set_drag(self.particle, Vec3::ZERO, 0.0)
    }
}
