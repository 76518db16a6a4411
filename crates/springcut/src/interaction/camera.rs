//! An orbit camera: yaw and pitch about a target at a distance, perspective projection, and the
//! ray through a pixel.

use glam::{Mat4, Vec2, Vec3, Vec4Swizzles};

use crate::geometry::Ray;

/// Orbit camera. Yaw turns about +y, pitch lifts the eye above the target's horizontal plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// The point the camera looks at and orbits.
    pub target: Vec3,
    /// Angle about +y, radians; 0 puts the eye on the +z side of the target.
    pub yaw: f32,
    /// Elevation, radians, kept inside (−89°, 89°).
    pub pitch: f32,
    /// Eye-to-target distance, metres.
    pub distance: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    /// Near clipping distance.
    pub near: f32,
    /// Far clipping distance.
    pub far: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            target: Vec3::ZERO,
            yaw: 0.6,
            pitch: 0.45,
            distance: 5.0,
            fov_y: 45f32.to_radians(),
            near: 0.01,
            far: 200.0,
        }
    }
}

const PITCH_LIMIT: f32 = 89.0 * std::f32::consts::PI / 180.0;

impl Camera {
    /// A camera looking at `target` from `distance`.
    pub fn looking_at(target: Vec3, distance: f32) -> Self {
        Self { target, distance, ..Self::default() }
    }

    /// Eye position.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(cp * sy, sp, cp * cy)
    }

    /// Unit vector from the eye towards the target.
    pub fn forward(&self) -> Vec3 {
        (self.target - self.eye()).normalize()
    }

    /// World → view.
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.eye(), self.target, Vec3::Y)
    }

    /// View → clip (depth 0..1, as wgpu expects).
    pub fn projection(&self, viewport: Vec2) -> Mat4 {
        Mat4::perspective_rh(self.fov_y, viewport.x / viewport.y.max(1.0), self.near, self.far)
    }

    /// World → clip.
    pub fn view_projection(&self, viewport: Vec2) -> Mat4 {
        self.projection(viewport) * self.view()
    }

    /// The ray from the eye through `pixel` (origin top left, y down) of a `viewport`-sized image.
    pub fn ray(&self, pixel: Vec2, viewport: Vec2) -> Ray {
        let ndc = Vec2::new(2.0 * pixel.x / viewport.x - 1.0, 1.0 - 2.0 * pixel.y / viewport.y);
        let inverse = self.view_projection(viewport).inverse();
        let near = inverse * ndc.extend(0.0).extend(1.0);
        let far = inverse * ndc.extend(1.0).extend(1.0);
        let (near, far) = (near.xyz() / near.w, far.xyz() / far.w);
        Ray::new(self.eye(), far - near)
    }

    /// Pixel of a world point, or `None` behind the camera.
    pub fn project(&self, point: Vec3, viewport: Vec2) -> Option<Vec2> {
        let clip = self.view_projection(viewport) * point.extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.xyz() / clip.w;
        Some(Vec2::new((ndc.x + 1.0) * 0.5 * viewport.x, (1.0 - ndc.y) * 0.5 * viewport.y))
    }

    /// Turns the camera about its target.
    pub fn orbit(&mut self, d_yaw: f32, d_pitch: f32) {
        self.yaw += d_yaw;
        self.pitch = (self.pitch + d_pitch).clamp(-PITCH_LIMIT, PITCH_LIMIT);
    }

    /// Moves the target in the view plane by a fraction of the distance.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let right = self.forward().cross(Vec3::Y).normalize();
        let up = right.cross(self.forward());
        self.target += (right * dx + up * dy) * self.distance;
    }

    /// Scales the distance (factor < 1 zooms in).
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(self.near * 10.0, self.far * 0.5);
    }

    /// Aims at the centre of a box and backs off until it fits the view.
    pub fn frame(&mut self, min: Vec3, max: Vec3) {
        self.target = (min + max) / 2.0;
        let radius = ((max - min).length() / 2.0).max(1e-3);
        self.distance = radius / (self.fov_y / 2.0).sin() * 1.1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_centre_pixel_looks_at_the_target() {
        let cam = Camera::looking_at(Vec3::new(1.0, 2.0, 3.0), 4.0);
        let viewport = Vec2::new(800.0, 600.0);
        let ray = cam.ray(viewport / 2.0, viewport);
        assert!(ray.origin.distance(cam.eye()) < 1e-5);
        assert!(ray.direction.dot(cam.forward()) > 0.99999);
        let p = cam.project(cam.target, viewport).unwrap();
        assert!(p.distance(viewport / 2.0) < 1e-2);
    }

    #[test]
    fn project_and_ray_are_inverse() {
        let cam = Camera { yaw: -1.1, pitch: 0.3, ..Camera::looking_at(Vec3::ZERO, 6.0) };
        let viewport = Vec2::new(640.0, 480.0);
        let point = Vec3::new(0.7, -0.4, 0.9);
        let pixel = cam.project(point, viewport).unwrap();
        let ray = cam.ray(pixel, viewport);
        let closest = ray.at((point - ray.origin).dot(ray.direction));
        // f32 through an inverted perspective with a 2e4 far/near ratio: ~1e-4 m at 6 m.
        assert!(closest.distance(point) < 1e-3, "{closest} vs {point}");
    }

    #[test]
    fn pixels_to_the_right_look_right_and_up_looks_up() {
        let cam = Camera { yaw: 0.0, pitch: 0.0, ..Camera::looking_at(Vec3::ZERO, 5.0) }; // eye on +z
        let viewport = Vec2::new(100.0, 100.0);
        assert!(cam.ray(Vec2::new(90.0, 50.0), viewport).direction.x > 0.0);
        assert!(cam.ray(Vec2::new(50.0, 10.0), viewport).direction.y > 0.0);
    }

    #[test]
    fn pitch_is_clamped_and_frame_fits_the_box() {
        let mut cam = Camera::default();
        cam.orbit(0.0, 10.0);
        assert!(cam.pitch < 1.56);
        cam.frame(Vec3::ZERO, Vec3::ONE);
        assert!((cam.target - Vec3::splat(0.5)).length() < 1e-6);
        let viewport = Vec2::new(500.0, 500.0);
        for corner in [Vec3::ZERO, Vec3::ONE, Vec3::X, Vec3::Y + Vec3::Z] {
            let p = cam.project(corner, viewport).unwrap();
            assert!(p.cmpge(Vec2::ZERO).all() && p.cmple(viewport).all(), "{corner} → {p}");
        }
    }
}
