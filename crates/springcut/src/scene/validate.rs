//! A scene's values checked part by part (the room, the forces, the contacts, the time stepping,
//! then each body in the room and apart from the others), in that order; the first error names
//! the field and the fix.

use glam::Vec3;

use super::{Collision, Forces, Room, Scene, lattice_extent};
use crate::body::BodyDesc;
use crate::error::Error;
use crate::lattice::Lattice;
use crate::params::{MAX_BODIES, SimParams};

/// Largest gravity a scene accepts, m/s²: about 10⁵ g, beyond any centrifuge; past it a
/// single step's velocity change leaves what f32 positions can follow.
const MAX_GRAVITY: f32 = 1e6;
/// Fastest wind a scene accepts, m/s: 30 times the speed of sound in air.
const MAX_WIND: f32 = 1e4;

/// Shortest quiet time before sleeping, s: three frames at 60 fps.
const MIN_SLEEP_AFTER: f32 = 0.05;

/// Most XPBD sweeps or implicit-Euler CG iterations per step a scene may ask for: beyond it a
/// step runs for minutes (four billion, a typo's worth, never ends).
const MAX_ITERATIONS: u32 = 10_000;

impl Scene {
    /// Checks every value; the error names the field.
    pub fn validate(&self) -> Result<(), Error> {
        room(&self.room)?;
        forces(&self.forces)?;
        collision(&self.collision, &self.room)?;
        sim(&self.sim, &self.forces)?;
        match self.bodies.len() {
            0 => return Err(Error::field("body", "the scene has no [[body]]; add one")),
            n if n > MAX_BODIES => {
                return Err(Error::field(
                    "body",
                    format!(
                        "the scene has {n} bodies, more than the {MAX_BODIES} one simulation holds; merge or drop some"
                    ),
                ));
            }
            _ => {}
        }
        // Each body's box, from its origin to its far corner, for the ones after it to keep apart from.
        let mut boxes: Vec<(Vec3, Vec3)> = Vec::with_capacity(self.bodies.len());
        for (n, body) in self.bodies.iter().enumerate() {
            let path = format!("body[{n}]");
            let lattice = body.validate(&path)?;
            let far = in_room(body, &path, &lattice, &self.room)?;
            apart(self, body, &path, far, &boxes)?;
            radius_fits(&self.collision, body, &path)?;
            boxes.push((body.origin, far));
        }
        Ok(())
    }
}

/// The room: a box with its corners in order, a restitution in [0, 1] and a friction ≥ 0.
fn room(r: &Room) -> Result<(), Error> {
    if !(r.min.is_finite() && r.max.is_finite()) {
        return Err(Error::field("room", "min and max must be finite"));
    }
    for (a, name) in ["x", "y", "z"].iter().enumerate() {
        if r.min[a] >= r.max[a] {
            return Err(Error::field(
                format!("room.max.{name}"),
                format!("must be greater than room.min.{name} ({} >= {})", r.min[a], r.max[a]),
            ));
        }
    }
    if !(0.0..=1.0).contains(&r.restitution) {
        return Err(Error::field("room.restitution", format!("must lie in [0, 1], got {}", r.restitution)));
    }
    if !(r.friction.is_finite() && r.friction >= 0.0) {
        return Err(Error::field("room.friction", format!("must be finite and >= 0, got {}", r.friction)));
    }
    Ok(())
}

/// Gravity and wind within what f32 positions follow, a drag ≥ 0.
fn forces(f: &Forces) -> Result<(), Error> {
    let g = f.gravity.as_dvec3().length();
    if !(f.gravity.is_finite() && g <= MAX_GRAVITY as f64) {
        return Err(Error::field(
            "forces.gravity",
            format!(
                "must be finite and at most {MAX_GRAVITY:e} m/s² long (about 10⁵ g), got {} ({g:.3e} m/s²)",
                f.gravity
            ),
        ));
    }
    let w = f.wind.as_dvec3().length();
    if !(f.wind.is_finite() && w <= MAX_WIND as f64) {
        return Err(Error::field(
            "forces.wind",
            format!(
                "must be finite and at most {MAX_WIND:e} m/s fast (30 × the speed of sound), got {} ({w:.3e} m/s)",
                f.wind
            ),
        ));
    }
    if !(f.drag.is_finite() && f.drag >= 0.0) {
        return Err(Error::field("forces.drag", format!("must be finite and >= 0 (1/s), got {}", f.drag)));
    }
    Ok(())
}

/// Contacts: a radius (when given) that fits the room, a restitution in [0, 1], a friction ≥ 0.
fn collision(c: &Collision, r: &Room) -> Result<(), Error> {
    if let Some(radius) = c.radius {
        let room = (r.max - r.min).min_element();
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Error::field(
                "collision.radius",
                format!("must be a positive length in metres (or left out for half the spacing), got {radius}"),
            ));
        }
        if 2.0 * radius > room {
            return Err(Error::field(
                "collision.radius",
                format!(
                    "{radius} m gives spheres wider than the room's smallest side ({room} m); use a radius near half the spacing"
                ),
            ));
        }
    }
    if !(0.0..=1.0).contains(&c.restitution) {
        return Err(Error::field("collision.restitution", format!("must lie in [0, 1], got {}", c.restitution)));
    }
    if !(c.friction.is_finite() && c.friction >= 0.0) {
        return Err(Error::field("collision.friction", format!("must be finite and >= 0, got {}", c.friction)));
    }
    Ok(())
}

/// The time stepping: a positive dt, a bounded solver, sleeping that tells resting from
/// falling under `f`, a positive accuracy for `dt = "auto"`.
fn sim(s: &SimParams, f: &Forces) -> Result<(), Error> {
    if !(s.dt.is_finite() && s.dt > 0.0) {
        return Err(Error::field("sim.dt", format!("must be a positive time step in seconds, got {}", s.dt)));
    }
    if s.iterations == 0 {
        return Err(Error::field("sim.iterations", "must be at least 1"));
    }
    if s.iterations > MAX_ITERATIONS {
        return Err(Error::field(
            "sim.iterations",
            format!(
                "{} is over the limit of {MAX_ITERATIONS} solver iterations per step (each step would run them all); \
                 use a smaller dt or a few iterations",
                s.iterations
            ),
        ));
    }
    if !(s.tolerance.is_finite() && s.tolerance > 0.0 && s.tolerance < 1.0) {
        return Err(Error::field(
            "sim.tolerance",
            format!("must be a residual reduction in (0, 1), got {}", s.tolerance),
        ));
    }
    if s.substeps == 0 {
        return Err(Error::field("sim.substeps", "must be at least 1"));
    }
    sleeping(s, f)?;
    if let Some(a) = s.auto_accuracy
        && !(a.is_finite() && a > 0.0)
    {
        return Err(Error::field(
            "sim.accuracy",
            format!("must be a positive phase error per step in radians, got {a}"),
        ));
    }
    Ok(())
}

/// Sleeping: a speed ≥ 0 and a quiet time long enough that a body accelerating under `f` is not
/// taken for one at rest.
fn sleeping(s: &SimParams, f: &Forces) -> Result<(), Error> {
    if !(s.sleep_speed.is_finite() && s.sleep_speed >= 0.0) {
        return Err(Error::field(
            "sim.sleep_speed",
            format!("must be a speed >= 0 m/s (0 turns sleeping off), got {}", s.sleep_speed),
        ));
    }
    if !(s.sleep_after.is_finite() && s.sleep_after >= 0.0) {
        return Err(Error::field("sim.sleep_after", format!("must be >= 0 s, got {}", s.sleep_after)));
    }
    if s.sleep_speed > 0.0 {
        // A body accelerating from rest (or through the top of a throw) stays under the
        // sleep speed for 2·sleep_speed/a: a quiet window shorter than twice that would put
        // it to sleep in mid-air.
        let a = f.gravity.as_dvec3().length() + (f.drag as f64) * f.wind.as_dvec3().length();
        let by_forces = if a > 0.0 { 4.0 * s.sleep_speed as f64 / a } else { 0.0 };
        let least = (MIN_SLEEP_AFTER as f64).max(by_forces);
        if (s.sleep_after as f64) < least {
            return Err(Error::field(
                "sim.sleep_after",
                format!(
                    "{} s is too short to tell resting from falling: a body accelerating at {a:.3e} m/s² \
                     (forces.gravity, and forces.wind through forces.drag) stays under sleep_speed = {} m/s for \
                     {:.3e} s; use at least {least:.3e} s (never under {MIN_SLEEP_AFTER} s), or sleep_speed = 0 \
                     to turn sleeping off",
                    s.sleep_after,
                    s.sleep_speed,
                    2.0 * s.sleep_speed as f64 / a.max(f64::MIN_POSITIVE)
                ),
            ));
        }
    }
    Ok(())
}

/// A body (at `path`, its lattice already checked) inside the room, with a spacing the room can
/// hold; its far corner.
fn in_room(body: &BodyDesc, path: &str, lattice: &Lattice, r: &Room) -> Result<Vec3, Error> {
    let far = body.origin + lattice_extent(body, lattice);
    let outside = body.origin.cmplt(r.min).any() || far.cmpgt(r.max).any();
    if let Some(shape) = body.mesh.as_ref().filter(|_| outside) {
        // A mesh body's box is its scaled mesh's: too big for the room is the scale's
        // fault, in the room's size but not its place the origin's.
        let (field, fix) = if (far - body.origin).cmpgt(r.max - r.min).any() {
            ("scale", "lower the scale or grow the room")
        } else {
            ("origin", "move the origin (the mesh's bounding-box minimum) or grow the room")
        };
        return Err(Error::field(
            format!("{path}.{field}"),
            format!(
                "puts mesh `{}` (scaled by {}: {:.4} × {:.4} × {:.4} m) at {} .. {}, outside the room {} .. {}; \
                 {fix}",
                shape.name, shape.scale, body.size.x, body.size.y, body.size.z, body.origin, far, r.min, r.max
            ),
        ));
    }
    if outside {
        return Err(Error::field(
            format!("{path}.origin"),
            format!(
                "puts the body at {} .. {}, outside the room {} .. {}; move the origin or grow the room",
                body.origin, far, r.min, r.max
            ),
        ));
    }
    // A spacing beyond the body's size passes as a one-particle lattice, but everything
    // scaled by the spacing (the collision sphere of half of it, the pick radius, the cut
    // plane's offset) would then dwarf the room.
    let side = (r.max - r.min).min_element();
    if body.spacing > side {
        return Err(Error::field(
            format!("{path}.spacing"),
            format!(
                "{} m is wider than the room's smallest side ({side} m): no two particles fit along any \
                 axis and the collision sphere (half the spacing) would fill the room; use a {}",
                body.spacing,
                if body.mesh.is_some() { "smaller spacing" } else { "spacing that divides the body's size" }
            ),
        ));
    }
    Ok(far)
}

/// A body (at `path`, reaching to `far`) apart from the bodies before it (their `boxes`): not
/// touching any, and with contacts on, out of their reach.
fn apart(scene: &Scene, body: &BodyDesc, path: &str, far: Vec3, boxes: &[(Vec3, Vec3)]) -> Result<(), Error> {
    // Bodies start apart: particles of two bodies in one place would have no defined
    // response.
    if let Some(other) = boxes.iter().position(|&(lo, hi)| body.origin.cmple(hi).all() && far.cmpge(lo).all()) {
        return Err(Error::field(
            format!("{path}.origin"),
            format!(
                "puts the body at {} .. {}, overlapping or touching body[{other}] at {} .. {}; move them apart",
                body.origin, far, boxes[other].0, boxes[other].1
            ),
        ));
    }
    // Bodies start out of each other's reach: particles that start inside the contact
    // distance would be pushed apart from rest, turning the overlap into motion.
    if scene.collision.enabled {
        for (other, &(lo, hi)) in boxes.iter().enumerate() {
            let gap = (lo - far).max(body.origin - hi).max(Vec3::ZERO).length();
            let reach = scene.collision.radius_of(body) + scene.collision.radius_of(&scene.bodies[other]);
            if gap < reach {
                return Err(Error::field(
                    format!("{path}.origin"),
                    format!(
                        "puts {path} {gap:.3e} m from body[{other}], inside their contact distance of {reach} m \
                         (the sum of their collision radii): they would be pushed apart from rest; move them \
                         at least {reach} m apart or give a smaller collision.radius"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// With contacts on, a collision radius under the body's self-contact limit.
fn radius_fits(c: &Collision, body: &BodyDesc, path: &str) -> Result<(), Error> {
    // Unlinked lattice neighbours are at least a body diagonal, p·√3, apart: wider
    // spheres would make every intact body collide with itself at rest.
    let limit = 0.5 * 3f32.sqrt() * body.spacing;
    if c.enabled && c.radius_of(body) > limit {
        return Err(Error::field(
            "collision.radius",
            format!(
                "{} m is over {path}'s limit of {limit} m (√3/2 of its spacing): its particles' spheres would \
                 overlap across the lattice's body diagonals at rest; use at most {limit}",
                c.radius_of(body)
            ),
        ));
    }
    Ok(())
}
