//! The spacing a body needs: the coarsest that resolves the features a scene must (a blade's
//! width, the pick radius, the smallest piece) within a particle budget.

use super::validate::MULTIPLE_TOLERANCE;
use super::{BodyDesc, voxels};
use crate::error::Error;

/// The smallest features a scene must resolve, for [`BodyDesc::spacing_for`]. Each is
/// optional; the budget is not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resolution {
    /// Depth of the narrowest blade (its width w): a spacing above it lets a slit fall
    /// between two lattice layers and cut nothing.
    pub blade_width: Option<f32>,
    /// Radius of the picking sphere: particles farther apart than twice it leave gaps where a
    /// click on the body picks nothing.
    pub pick_radius: Option<f32>,
    /// Smallest piece a cut must be able to leave, as a length: it needs at least two
    /// spacings across to be a lattice of its own (three layers of particles).
    pub min_piece: Option<f32>,
    /// Most particles the body may have.
    pub max_particles: u64,
}

impl Resolution {
    /// No feature, a budget of `max_particles`.
    pub fn within(max_particles: u64) -> Self {
        Self { blade_width: None, pick_radius: None, min_piece: None, max_particles }
    }

    /// The largest spacing every feature allows, with the feature that sets it.
    fn finest(&self) -> Result<(f32, &'static str), Error> {
        let mut best = (f32::INFINITY, "no feature");
        for (value, name, per) in [
            (self.blade_width, "blade_width", 1.0),
            (self.pick_radius, "pick_radius", 2.0),
            (self.min_piece, "min_piece", 0.5),
        ] {
            let Some(v) = value else { continue };
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::field(format!("resolution.{name}"), format!("must be a positive length, got {v}")));
            }
            if v * per < best.0 {
                best = (v * per, name);
            }
        }
        Ok(best)
    }
}

impl BodyDesc {
    /// The coarsest spacing that resolves every feature of `needs` and keeps each extent a whole
    /// multiple of it (the longest extent divided into k cells, k growing from the fewest the
    /// features allow, until every other extent divides too), within the particle budget.
    /// Without features, the coarsest spacing whose lattice has at least two cells on the longest
    /// extent. Fails, naming the feature, when the budget cannot resolve it.
    ///
    /// For a physical material ([`Material::Elastic`](crate::Material::Elastic)) the spacing
    /// changes only the resolution: the springs, volume term and masses are derived at it, so the
    /// body keeps its mass (ρ × its volume) and, to the discretisation error, its stiffness
    /// (`tests/spacing.rs`: a hanging bar at p and p/2 sags the same within 5 %). In the lattice
    /// form the spring constants and particle mass stay as given, so a finer spacing is a
    /// different body: stiffer, and heavier unless its mass is a total.
    pub fn spacing_for(&self, needs: &Resolution) -> Result<f32, Error> {
        let (limit, feature) = needs.finest()?;
        let size = self.size;
        if !size.is_finite() || size.min_element() < 0.0 || size.max_element() <= 0.0 {
            return Err(Error::field("body.size", format!("must be finite, >= 0 and not all zero, got {size}")));
        }
        let longest = size.max_element() as f64;
        let first = ((longest / limit as f64).ceil() as u64).max(2);
        if let Some(shape) = &self.mesh {
            // A mesh body's size is its bounding box and no extent need be a whole multiple: the
            // finest spacing the features ask for, its particles counted by voxelizing.
            let p = (longest / first as f64) as f32;
            let particles = voxels::voxelized(shape, p)
                .map_err(|e| match e {
                    Error::Mesh { mesh, message } => {
                        Error::field(format!("resolution.{feature}"), format!("mesh `{mesh}` {message}"))
                    }
                    other => other,
                })?
                .lattice
                .len() as u64;
            if particles > needs.max_particles {
                return Err(Error::field(
                    format!("resolution.{feature}"),
                    format!(
                        "needs a spacing of at most {p:.4e} m, which puts {particles} particles inside mesh `{}`, \
                         over the budget of {}; raise max_particles, coarsen the feature or scale the mesh down",
                        shape.name, needs.max_particles
                    ),
                ));
            }
            return Ok(p);
        }
        // In f64: a product of three u64 counts could overflow.
        let count = |p: f64| size.to_array().iter().map(|&e| (e as f64 / p).round() + 1.0).product::<f64>();
        let mut k = first;
        loop {
            let p = longest / k as f64;
            if count(p) > needs.max_particles as f64 {
                let p_needed = longest / first as f64;
                return Err(Error::field(
                    format!("resolution.{feature}"),
                    format!(
                        "needs a spacing of at most {p_needed:.4e} m ({:.0} particles), over the budget of {}; \
                         raise max_particles, coarsen the feature or shrink the body",
                        count(p_needed),
                        needs.max_particles
                    ),
                ));
            }
            let whole = size.to_array().iter().all(|&e| {
                let cells = e as f64 / p;
                (cells - cells.round()).abs() * p <= MULTIPLE_TOLERANCE as f64 * (e as f64).max(p)
            });
            if whole {
                return Ok(p as f32);
            }
            k += 1;
        }
    }
}
