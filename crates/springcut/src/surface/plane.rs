//! The cutting plane: where a point lies relative to it, in f64.

use crate::error::Error;
use glam::Vec3;

/// The points x with `normal · x = offset`, `normal` of unit length. *Below* is
/// `normal · x < offset`, *above* the rest (a point exactly on the plane counts as above).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal, pointing from below to above.
    pub normal: Vec3,
    /// `normal · x` for every point x of the plane.
    pub offset: f32,
}

impl Plane {
    /// The plane through `point` with normal `normal`, normalized here. A zero or non-finite
    /// normal gives a plane [`super::split_by_plane`] refuses.
    pub fn through(point: Vec3, normal: Vec3) -> Plane {
        let normal = normal.as_dvec3().normalize_or_zero().as_vec3();
        // The offset from the stored (f32) normal, so `point` is on the plane to f64 rounding.
        Plane { normal, offset: normal.as_dvec3().dot(point.as_dvec3()) as f32 }
    }

    /// `normal · x − offset` in f64: negative below, positive above, the distance when the
    /// normal is unit.
    pub fn signed_distance(&self, x: Vec3) -> f64 {
        self.normal.as_dvec3().dot(x.as_dvec3()) - self.offset as f64
    }

    /// A finite plane with a unit normal, or an error naming what is wrong.
    pub(super) fn check(&self) -> Result<(), Error> {
        let field = |message: String| Err(Error::InvalidField { field: "plane".into(), message });
        if !self.normal.is_finite() || !self.offset.is_finite() {
            return field(format!(
                "has a non-finite normal {} or offset {}; give finite values",
                self.normal, self.offset
            ));
        }
        let length = self.normal.as_dvec3().length();
        if (length - 1.0).abs() > 1e-4 {
            return field(format!(
                "normal {} has length {length:.6}, not 1; build the plane with Plane::through, which normalizes it, \
                 from a non-zero normal",
                self.normal
            ));
        }
        Ok(())
    }
}
