//! A body's lattice and the checks of its values: the spacing and size (Eq. 1, 32-bit
//! indices), mass and material, origin and velocity, pins; errors name the field under the
//! body's path (`body[0].size.x`).

use std::sync::Arc;

use glam::IVec3;

use super::{BodyDesc, Mass, MeshShape, Pin, voxels};
use crate::error::Error;
use crate::lattice::Lattice;
use crate::material::Material;
use crate::mesh::Voxelization;

/// Relative tolerance for a size to count as a whole multiple of the spacing.
pub(super) const MULTIPLE_TOLERANCE: f32 = 1e-6;

impl BodyDesc {
    /// The lattice (Eq. 1; a mesh body's, its voxelization's), or an error naming the field
    /// under `path` (e.g. `body[0]`).
    pub(crate) fn lattice_in(&self, path: &str) -> Result<Lattice, Error> {
        if let Some(shape) = &self.mesh {
            return Ok(self.voxels_in(shape, path)?.lattice.clone());
        }
        let p = self.spacing_in(path)?;
        let mut dims = [0u32; 3];
        let mut per_axis = [0.0f64; 3];
        for (axis, name) in ["x", "y", "z"].iter().enumerate() {
            let s = self.size[axis];
            let field = format!("{path}.size.{name}");
            if !(s.is_finite() && s >= 0.0) {
                return Err(Error::field(field, format!("must be a finite extent >= 0 in metres, got {s}")));
            }
            let cells = s as f64 / p as f64;
            let whole = cells.round();
            if (cells - whole).abs() * p as f64 > MULTIPLE_TOLERANCE as f64 * (s as f64).max(p as f64) {
                let (lo, hi) = (cells.floor() * p as f64, cells.ceil() * p as f64);
                return Err(Error::field(
                    field,
                    format!(
                        "= {s} is not a whole multiple of the spacing {p}; the nearest valid \
                         sizes are {lo:.6} and {hi:.6}"
                    ),
                ));
            }
            per_axis[axis] = whole + 1.0;
        }
        // Counted in f64: a count past 2^64 is said as such, never saturated.
        let total: f64 = per_axis.iter().product();
        let particles = if total < u64::MAX as f64 { total as u64 } else { u64::MAX };
        if let Some(axis) = per_axis.iter().position(|&n| n > u32::MAX as f64) {
            return Err(Error::TooLarge {
                particles,
                message: format!(
                    "`{path}.size.{}` gives {:.3e} particles along one axis, more than 2^32; increase `{path}.spacing` \
                     or reduce `{path}.size`",
                    ["x", "y", "z"][axis],
                    per_axis[axis]
                ),
            });
        }
        for (d, n) in dims.iter_mut().zip(per_axis) {
            *d = n as u32;
        }
        if total > (u32::MAX / 2) as f64 {
            return Err(Error::TooLarge {
                particles,
                message: format!("particle indices are 32-bit; increase `{path}.spacing` or reduce `{path}.size`"),
            });
        }
        Ok(Lattice::cuboid(dims))
    }

    /// The spacing, a positive finite length.
    fn spacing_in(&self, path: &str) -> Result<f32, Error> {
        let p = self.spacing;
        if !(p.is_finite() && p > 0.0) {
            return Err(Error::field(
                format!("{path}.spacing"),
                format!("must be a positive finite length in metres, got {p}"),
            ));
        }
        Ok(p)
    }

    /// A mesh body's voxelization at its spacing, whose bounding box of lattice points stays
    /// within 32-bit indices.
    pub(super) fn voxels_in(&self, shape: &Arc<MeshShape>, path: &str) -> Result<Arc<Voxelization>, Error> {
        let p = self.spacing_in(path)?;
        let size = shape.size();
        // (A flat mesh, of no thickness, encloses no point: the voxelizer says so.)
        if size.min_element() > 0.0 && p > size.min_element() {
            // One layer of particles at most along the thinnest axis, each weighing a whole
            // spacing cubed: neither its shape nor its mass is the mesh's.
            return Err(Error::field(
                format!("{path}.spacing"),
                format!(
                    "= {p} m is larger than mesh `{}` is thick: it measures {:.4} × {:.4} × {:.4} m (scaled), so its \
                     lattice would be at most one layer of particles, and its mass and shape not the mesh's; use a smaller \
                     spacing, at most {:.4} m (two layers across its thinnest side), or a larger `{path}.scale`",
                    shape.name,
                    size.x,
                    size.y,
                    size.z,
                    size.min_element() / 2.0
                ),
            ));
        }
        let box_points = (0..3).map(|a| (self.size[a] as f64 / p as f64).ceil().max(1.0)).product::<f64>();
        if box_points > (u32::MAX / 2) as f64 {
            return Err(Error::TooLarge {
                particles: box_points as u64,
                message: format!(
                    "mesh `{}` at spacing {p} m spans {box_points:.3e} lattice points, past 32-bit indices; \
                     increase `{path}.spacing` or lower `{path}.scale`",
                    shape.name
                ),
            });
        }
        // The voxelizer's refusals (no point inside, a box too fine to voxelize) are the
        // spacing's to fix.
        voxels::voxelized(shape, p).map_err(|e| match e {
            Error::Mesh { mesh, message } => {
                Error::field(format!("{path}.spacing"), format!("mesh `{mesh}` {message}"))
            }
            other => other,
        })
    }

    /// Checks mass, material and velocity; `path` prefixes field names in errors.
    pub fn validate(&self, path: &str) -> Result<Lattice, Error> {
        let lattice = self.lattice_in(path)?;
        let positive = |v: f32, field: &str, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::field(format!("{path}.{field}"), format!("must be {what}, got {v}")))
            }
        };
        match (&self.material, self.mass) {
            (Material::Elastic(e), mass) => {
                e.validate(path)?;
                if let Some(field) = match mass {
                    Mass::PerParticle(_) => Some("mass"),
                    Mass::Total(_) => Some("total_mass"),
                    Mass::FromDensity => None,
                } {
                    return Err(Error::field(
                        format!("{path}.{field}"),
                        "an elastic material's mass is its density times the body's volume; give `density` or \
                         `mass`/`total_mass` with spring constants (the lattice form), not both",
                    ));
                }
                if let Some(axis) = (0..3).find(|&a| lattice.dims[a] < 2).filter(|_| self.mesh.is_none()) {
                    return Err(Error::field(
                        format!("{path}.size.{}", ["x", "y", "z"][axis]),
                        format!(
                            "is 0: an elastic material needs a volume, at least one spacing ({}) on every axis; \
                             give the body a thickness or use spring constants (the lattice form)",
                            self.spacing
                        ),
                    ));
                }
            }
            (Material::Lattice { stiffness: s, damping: c }, mass) => {
                match mass {
                    Mass::PerParticle(m) => positive(m, "mass", "a positive mass in kg")?,
                    Mass::Total(m) => positive(m, "total_mass", "a positive mass in kg")?,
                    Mass::FromDensity => {
                        return Err(Error::field(
                            format!("{path}.mass"),
                            "spring constants (the lattice form) have no density; give `mass` or `total_mass`",
                        ));
                    }
                }
                for (v, name) in [(s.structural, "structural"), (s.shear, "shear"), (s.bend, "bend")] {
                    if !(v.is_finite() && v >= 0.0) {
                        return Err(Error::field(
                            format!("{path}.stiffness.{name}"),
                            format!("must be a finite stiffness >= 0 in N/m, got {v}"),
                        ));
                    }
                }
                if !(c.is_finite() && *c >= 0.0) {
                    return Err(Error::field(
                        format!("{path}.damping"),
                        format!("must be a finite damping >= 0 in N·s/m, got {c}"),
                    ));
                }
            }
        }
        let field = match self.mass {
            Mass::PerParticle(_) => "mass",
            Mass::Total(_) => "total_mass",
            Mass::FromDensity => "density",
        };
        // The kernels multiply by the inverse mass: it must be a normal f32, neither zero,
        // infinite nor subnormal (whose sums and quotients lose all precision), for the lightest
        // (a corner's) and the heaviest particle alike.
        let m = self.particle_mass(&lattice);
        let lightest = if self.constants(&lattice).weighted { m / 8.0 } else { m };
        if !(m.is_normal() && lightest.is_normal() && (1.0 / lightest).is_normal()) {
            return Err(Error::field(
                format!("{path}.{field}"),
                format!(
                    "gives {m:e} kg per particle, outside {:e} .. {:e} kg, where its inverse (what the kernels \
                     multiply by) is a normal float; use a mass in that range",
                    8.0 * f32::MIN_POSITIVE,
                    1.0 / f32::MIN_POSITIVE
                ),
            ));
        }
        for (v, field) in [(self.origin, "origin"), (self.velocity, "velocity")] {
            if !v.is_finite() {
                return Err(Error::field(format!("{path}.{field}"), format!("must be finite, got {v}")));
            }
        }
        for (n, pin) in self.pinned.iter().enumerate() {
            match *pin {
                Pin::Particle(c) if (0..3).any(|a| c[a] >= lattice.dims[a]) => {
                    return Err(Error::field(
                        format!("{path}.pinned[{n}]"),
                        format!(
                            "{c:?} is outside the lattice, whose coordinates run to {:?}",
                            lattice.dims.map(|d| d - 1)
                        ),
                    ));
                }
                Pin::Particle(c) if !lattice.contains(IVec3::from_array(c.map(|v| v as i32))) => {
                    return Err(Error::field(
                        format!("{path}.pinned[{n}]"),
                        format!("{c:?} is outside the mesh: no particle there; pin a region instead"),
                    ));
                }
                Pin::Region { min, max } if !(min.is_finite() && max.is_finite() && min.cmple(max).all()) => {
                    return Err(Error::field(
                        format!("{path}.pinned[{n}]"),
                        format!("region min {min} .. max {max} must be finite with min <= max on every axis"),
                    ));
                }
                Pin::Region { min, max } if !(0..lattice.len()).any(|i| self.pins_region(&lattice, i, min, max)) => {
                    return Err(Error::field(
                        format!("{path}.pinned[{n}]"),
                        format!(
                            "region {min} .. {max} holds no particle of the body (its particles lie in {} .. {}); \
                             move or grow the region",
                            self.lattice_origin(),
                            self.lattice_origin()
                                + (IVec3::from_array(lattice.dims.map(|d| d as i32)) - 1).as_vec3() * self.spacing
                        ),
                    ));
                }
                _ => {}
            }
        }
        Ok(lattice)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq1_particle_counts() {
        for (size, p, n) in [
            ([0.9, 0.9, 0.9], 0.1, 1000u64),
            ([1.0, 0.5, 0.25], 0.25, 5 * 3 * 2),
            ([0.0, 0.0, 0.0], 0.1, 1),
            ([3.1, 0.0, 0.0], 0.1, 32),
            ([6.3, 6.3, 6.3], 0.1, 64 * 64 * 64),
        ] {
            assert_eq!(BodyDesc::cuboid(size, p).unwrap().particle_count().unwrap(), n, "{size:?} / {p}");
        }
    }

    #[test]
    fn size_off_the_lattice_names_the_two_nearest_sizes() {
        let err = BodyDesc::cuboid([0.95, 0.9, 0.9], 0.1).unwrap_err().to_string();
        assert!(err.contains("body.size.x"), "{err}");
        assert!(err.contains("0.900000") && err.contains("1.000000"), "{err}");
    }

    #[test]
    fn bad_spacing_is_rejected() {
        for p in [0.0, -0.1, f32::NAN, f32::INFINITY] {
            let err = BodyDesc::cuboid([1.0; 3], p).unwrap_err();
            assert!(matches!(&err, Error::InvalidField { field, .. } if field == "body.spacing"), "{err}");
        }
    }

    #[test]
    fn a_lattice_beyond_32_bit_indices_is_too_large() {
        let err = BodyDesc::cuboid([2000.0; 3], 1.0).unwrap_err();
        assert!(matches!(err, Error::TooLarge { .. }), "{err}");
    }
}
