//! Rays, and where they meet spheres and planes.

use glam::Vec3;

/// A half-line from `origin` along the unit vector `direction`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start point.
    pub origin: Vec3,
    /// Unit direction.
    pub direction: Vec3,
}

impl Ray {
    /// A ray from `origin` towards `direction` (normalised here).
    pub fn new(origin: Vec3, direction: Vec3) -> Self {
        Self { origin, direction: direction.normalize() }
    }

    /// The point at distance `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.direction * t
    }

    /// Distance to the first point of the sphere in front of the origin (0 when the origin is
    /// inside). The same operations as `sphere_hit` in `shaders/pick_nearest.wgsl`.
    pub fn hit_sphere(&self, centre: Vec3, radius: f32) -> Option<f32> {
        let oc = self.origin - centre;
        let d = self.direction;
        let b = oc.x * d.x + oc.y * d.y + oc.z * d.z;
        let c = oc.x * oc.x + oc.y * oc.y + oc.z * oc.z - radius * radius;
        if c <= 0.0 {
            return Some(0.0);
        }
        let disc = b * b - c;
        if disc < 0.0 || b > 0.0 {
            return None;
        }
        Some(-b - disc.sqrt())
    }

    /// Distance to a plane, if the ray meets it in front of the origin.
    pub fn hit_plane(&self, point: Vec3, normal: Vec3) -> Option<f32> {
        let denom = self.direction.dot(normal);
        if denom.abs() < 1e-9 {
            return None;
        }
        let t = (point - self.origin).dot(normal) / denom;
        (t >= 0.0).then_some(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_hits_by_hand() {
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        assert_eq!(ray.hit_sphere(Vec3::new(5.0, 0.0, 0.0), 1.0), Some(4.0));
        assert_eq!(ray.hit_sphere(Vec3::new(5.0, 2.0, 0.0), 1.0), None, "misses");
        assert_eq!(ray.hit_sphere(Vec3::new(-5.0, 0.0, 0.0), 1.0), None, "behind");
        assert_eq!(ray.hit_sphere(Vec3::new(0.5, 0.0, 0.0), 1.0), Some(0.0), "inside");
        let t = ray.hit_sphere(Vec3::new(3.0, 0.6, 0.0), 1.0).unwrap();
        assert!((t - 2.2).abs() < 1e-6);
    }

    #[test]
    fn plane_hits_by_hand() {
        let ray = Ray::new(Vec3::new(0.0, 2.0, 0.0), Vec3::new(0.0, -1.0, 1.0));
        let t = ray.hit_plane(Vec3::ZERO, Vec3::Y).unwrap();
        assert!(ray.at(t).distance(Vec3::new(0.0, 0.0, 2.0)) < 1e-5);
        assert_eq!(ray.hit_plane(Vec3::new(0.0, 5.0, 0.0), Vec3::Y), None, "behind");
    }
}
