//! The blade: pure geometry, shared by cutting and (later) the editor.
//!
//! The cutting edge is the segment A→B; the direction point D fixes the blade's direction
//! d = unit(D − C), C the foot of the perpendicular from D onto the line AB. The blade body is
//! the rectangle A, B, B′ = B + w·d, A′ = A + w·d. It moves edge first, from D towards C (along
//! −d), in steps Δs; only that motion cuts. Every position it sweeps lies in the plane through
//! A spanned by AB and d, so what a step sweeps is one longer rectangle in that plane
//! ([`Region`]).

use glam::Vec3;

use crate::error::Error;

/// How a blade step decides which links it breaks.
/// (The default first: the order `springcut cut --help` lists them in.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum CutMode {
    /// The rectangle swept since the previous position: nothing is missed for any Δs > 0.
    #[default]
    Swept,
    /// The original paper's rule: only the rectangle at the new position is tested. Misses links between
    /// consecutive positions unless 0 < Δs < w, so larger steps are refused.
    Discrete,
}

impl CutMode {
    /// The names [`CutMode::from_str`](std::str::FromStr) accepts, the default first (the order
    /// `springcut cut --help` lists them in).
    pub const NAMES: &'static [&'static str] = &["swept", "discrete"];
}

impl std::str::FromStr for CutMode {
    type Err = crate::error::ParseNameError;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        match name {
            "discrete" => Ok(CutMode::Discrete),
            "swept" => Ok(CutMode::Swept),
            _ => Err(crate::error::ParseNameError::new("cut mode", name, Self::NAMES)),
        }
    }
}

/// A blade: edge A→B, direction point D, width w and step Δs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blade {
    a: Vec3,
    b: Vec3,
    d: Vec3,
    width: f32,
    step: f32,
    /// How far the last [`Blade::step`] moved it (0 after placing or backing up).
    advanced: f32,
}

/// A rectangle in the blade's plane: `origin + u·edge + v·along`, u ∈ [0, length],
/// v ∈ [0, depth]. What a blade position or a blade step covers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Corner on the cutting edge (A).
    pub origin: Vec3,
    /// Unit vector A→B.
    pub edge: Vec3,
    /// Unit blade direction d (from the edge into the blade body).
    pub along: Vec3,
    /// Unit normal of the plane, edge × along.
    pub normal: Vec3,
    /// |AB|.
    pub length: f32,
    /// Extent along d: w for one position, w + Δs for a swept step.
    pub depth: f32,
}

fn finite(field: &str, v: Vec3) -> Result<(), Error> {
    if v.is_finite() { Ok(()) } else { Err(Error::field(field, format!("must be finite, got {v}"))) }
}

fn positive(field: &str, v: f32, what: &str) -> Result<(), Error> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::field(field, format!("must be a positive finite {what}, got {v}")))
    }
}

/// Distance below which two points count as one: a few f32 roundings of the largest coordinate
/// involved (at least enough that the squared length of the difference stays a normal number).
/// The blade's width is no coordinate and does not enter.
fn tolerance(points: &[Vec3]) -> f32 {
    let scale = points.iter().map(|p| p.abs().max_element()).fold(0.0, f32::max);
    (16.0 * f32::EPSILON * scale).max(f32::MIN_POSITIVE.sqrt())
}

impl Blade {
    /// The widest blade accepted, metres. f32 positions 10 km from the edge still resolve about
    /// a millimetre; a wider blade is a typing slip (1e6 for 1e-6), not a blade.
    pub const MAX_WIDTH: f32 = 1.0e4;

    /// A blade with edge `a`→`b`, direction point `d` and width `width`; its step Δs starts at
    /// half the width (valid in both modes).
    pub fn new(a: Vec3, b: Vec3, d: Vec3, width: f32) -> Result<Self, Error> {
        Self::new_in("blade", a, b, d, width)
    }

    /// As [`Blade::new`], naming fields under `path` (e.g. `blade[0]`) in errors.
    pub fn new_in(path: &str, a: Vec3, b: Vec3, d: Vec3, width: f32) -> Result<Self, Error> {
        finite(&format!("{path}.a"), a)?;
        finite(&format!("{path}.b"), b)?;
        finite(&format!("{path}.d"), d)?;
        positive(&format!("{path}.width"), width, "width in metres")?;
        if width > Self::MAX_WIDTH {
            return Err(Error::field(
                format!("{path}.width"),
                format!(
                    "= {width} m is wider than any scene: a blade may be at most {} m wide; give it about the \
                     body's size",
                    Self::MAX_WIDTH
                ),
            ));
        }
        let blade = Self { a, b, d, width, step: width / 2.0, advanced: 0.0 };
        blade.check_edge(path)?;
        blade.check_direction(path, d)?;
        Ok(blade)
    }

    /// A, B, D, width, step Δs and the last advance: what a snapshot keeps of a blade.
    pub(crate) fn parts(&self) -> (Vec3, Vec3, Vec3, f32, f32, f32) {
        (self.a, self.b, self.d, self.width, self.step, self.advanced)
    }

    /// The blade [`Blade::parts`] gave, checked as [`Blade::new_in`] and [`Blade::set_step`]
    /// check.
    pub(crate) fn from_parts(path: &str, parts: (Vec3, Vec3, Vec3, f32, f32, f32)) -> Result<Self, Error> {
        let (a, b, d, width, step, advanced) = parts;
        let mut blade = Self::new_in(path, a, b, d, width)?;
        positive(&format!("{path}.step"), step, "step in metres")?;
        if !(advanced.is_finite() && advanced >= 0.0) {
            return Err(Error::field(
                format!("{path}.advanced"),
                format!("must be a finite length >= 0, got {advanced}"),
            ));
        }
        blade.step = step;
        blade.advanced = advanced;
        Ok(blade)
    }

    fn check_edge(&self, path: &str) -> Result<(), Error> {
        if self.a.distance(self.b) <= tolerance(&[self.a, self.b]) {
            return Err(Error::field(
                format!("{path}.b"),
                format!("equals A ({}): the cutting edge A→B needs two distinct points", self.a),
            ));
        }
        Ok(())
    }

    fn check_direction(&self, path: &str, d: Vec3) -> Result<(), Error> {
        if (d - foot(self.a, self.b, d)).length() <= tolerance(&[self.a, self.b, d]) {
            return Err(Error::field(
                format!("{path}.d"),
                format!("{d} lies on the line AB, so it gives no direction; move it off the edge's line"),
            ));
        }
        Ok(())
    }

    /// Edge start A.
    pub fn a(&self) -> Vec3 {
        self.a
    }

    /// Edge end B.
    pub fn b(&self) -> Vec3 {
        self.b
    }

    /// Direction point D.
    pub fn direction_point(&self) -> Vec3 {
        self.d
    }

    /// Blade width w.
    pub fn width(&self) -> f32 {
        self.width
    }

    /// Step Δs.
    pub fn step_length(&self) -> f32 {
        self.step
    }

    /// C: the foot of the perpendicular from D onto the line AB.
    pub fn foot(&self) -> Vec3 {
        foot(self.a, self.b, self.d)
    }

    /// d: the unit vector from C towards D.
    pub fn direction(&self) -> Vec3 {
        (self.d - self.foot()).normalize()
    }

    /// The corners A, B, B′, A′ of the blade body.
    pub fn corners(&self) -> [Vec3; 4] {
        let d = self.direction() * self.width;
        [self.a, self.b, self.b + d, self.a + d]
    }

    /// Unit normal of the blade's plane, (B − A) × d.
    pub fn normal(&self) -> Vec3 {
        (self.b - self.a).normalize().cross(self.direction()).normalize()
    }

    /// Sets a new direction point (the blade turns about its edge).
    pub fn set_direction_point(&mut self, d: Vec3) -> Result<(), Error> {
        finite("blade.d", d)?;
        self.check_direction("blade", d)?;
        self.d = d;
        self.advanced = 0.0;
        Ok(())
    }

    /// Sets the step Δs (> 0; [`Blade::step`] in discrete mode also needs Δs < w).
    pub fn set_step(&mut self, step: f32) -> Result<(), Error> {
        positive("blade.step", step, "step in metres")?;
        self.step = step;
        Ok(())
    }

    /// Moves the blade Δs edge first (along −d) and returns what the move covers for `mode`.
    pub fn step(&mut self, mode: CutMode) -> Result<Region, Error> {
        self.step_within(mode, None)
    }

    /// As [`Blade::step`], the region cut down to the part inside the box `bounds` (min, max
    /// corner) where the particles are. The region is computed from the blade before the move,
    /// whose coordinates are exact: after a step of 10⁸ m the moved edge's f32 coordinates are
    /// 8 m apart, and a plane through them would miss the whole body. Trimmed to the box, the
    /// region's origin lies next to the particles whatever Δs is, so no link is missed.
    pub fn step_within(&mut self, mode: CutMode, bounds: Option<(Vec3, Vec3)>) -> Result<Region, Error> {
        if mode == CutMode::Discrete && self.step >= self.width {
            return Err(Error::field(
                "blade.step",
                format!(
                    "Δs = {} is not below the blade width {}: discrete cutting tests only the rectangle at \
                     each position, so links between positions would never be tested; use a step below \
                     the width or the swept mode",
                    self.step, self.width
                ),
            ));
        }
        let before = *self;
        let shift = -self.direction() * self.step;
        self.a += shift;
        self.b += shift;
        self.d += shift;
        self.advanced = self.step;
        // Along d from the edge before the move: the new edge is at −Δs, the blade's back at
        // w − Δs, and what the step swept reaches back to the old back at w.
        let along = before.direction();
        let mut v = [-self.step, if mode == CutMode::Swept { before.width } else { before.width - self.step }];
        if let Some((lo, hi)) = bounds.filter(|(lo, hi)| lo.is_finite() && hi.is_finite()) {
            let corners = (0..8).map(|k| {
                Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                )
            });
            let (near, far) = corners
                .map(|c| (c - before.a).dot(along))
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(n, f), p| (n.min(p), f.max(p)));
            let margin = 1e-3 * (hi - lo).max_element();
            v[0] = v[0].max(near - margin);
            v[1] = v[1].min(far + margin).max(v[0]);
        }
        let edge = before.b - before.a;
        Ok(Region {
            origin: before.a + along * v[0],
            edge: edge.normalize(),
            along,
            normal: before.normal(),
            length: edge.length(),
            depth: v[1] - v[0],
        })
    }

    /// Moves the blade Δs backwards (along +d) without cutting.
    pub fn back_up(&mut self) {
        let shift = self.direction() * self.step;
        self.a += shift;
        self.b += shift;
        self.d += shift;
        self.advanced = 0.0;
    }

    /// The rectangle to test at the current position: the blade body for `Discrete`, the body
    /// plus what the last step swept for `Swept`.
    pub fn region(&self, mode: CutMode) -> Region {
        let edge = self.b - self.a;
        let along = self.direction();
        let extra = if mode == CutMode::Swept { self.advanced } else { 0.0 };
        Region {
            origin: self.a,
            edge: edge.normalize(),
            along,
            normal: self.normal(),
            length: edge.length(),
            depth: self.width + extra,
        }
    }
}

fn foot(a: Vec3, b: Vec3, d: Vec3) -> Vec3 {
    let e = b - a;
    a + e * ((d - a).dot(e) / e.dot(e))
}

impl Region {
    /// Corners of the rectangle.
    pub fn corners(&self) -> [Vec3; 4] {
        let (u, v) = (self.edge * self.length, self.along * self.depth);
        [self.origin, self.origin + u, self.origin + u + v, self.origin + v]
    }

    /// The same rectangle moved `distance` against its normal.
    pub fn shifted_back(mut self, distance: f32) -> Self {
        self.origin -= self.normal * distance;
        self
    }

    /// Axis-aligned bounding box of the rectangle.
    pub fn aabb(&self) -> (Vec3, Vec3) {
        let c = self.corners();
        (c.iter().fold(Vec3::INFINITY, |m, p| m.min(*p)), c.iter().fold(Vec3::NEG_INFINITY, |m, p| m.max(*p)))
    }

    /// Signed distance of `x` from the plane (positive on the normal's side).
    pub fn side(&self, x: Vec3) -> f32 {
        let r = x - self.origin;
        r.x * self.normal.x + r.y * self.normal.y + r.z * self.normal.z
    }

    /// Whether the segment `lo`–`hi` crosses the plane inside the rectangle. Callers pass the
    /// end with the lower particle index first, so that both ends of a link compute exactly
    /// the same floating-point result (`shaders/cut_links.wgsl` does the same operations).
    /// A point on the plane counts as being on the positive side (and `Simulation` moves the
    /// plane it decides with slightly behind the blade, so that points on the blade's own plane
    /// stay there however rounding moves them).
    pub fn crosses(&self, lo: Vec3, hi: Vec3) -> bool {
        let (sa, sb) = (self.side(lo), self.side(hi));
        if (sa >= 0.0) == (sb >= 0.0) {
            return false;
        }
        let t = sa / (sa - sb);
        let x = lo + (hi - lo) * t;
        let r = x - self.origin;
        let u = r.x * self.edge.x + r.y * self.edge.y + r.z * self.edge.z;
        let v = r.x * self.along.x + r.y * self.along.y + r.z * self.along.z;
        u >= 0.0 && u <= self.length && v >= 0.0 && v <= self.depth
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        a.distance(b) < 1e-6
    }

    #[test]
    fn foot_direction_and_corners_by_hand() {
        // Edge along x at height 1, D above and behind: C = (0.5, 1, 0), d = (0, 0.6, 0.8).
        let blade =
            Blade::new(Vec3::new(0.0, 1.0, 0.0), Vec3::new(2.0, 1.0, 0.0), Vec3::new(0.5, 1.3, 0.4), 0.5).unwrap();
        assert!(close(blade.foot(), Vec3::new(0.5, 1.0, 0.0)));
        assert!(close(blade.direction(), Vec3::new(0.0, 0.6, 0.8)));
        let [a, b, b2, a2] = blade.corners();
        assert!(close(a, Vec3::new(0.0, 1.0, 0.0)) && close(b, Vec3::new(2.0, 1.0, 0.0)));
        assert!(close(b2, Vec3::new(2.0, 1.3, 0.4)) && close(a2, Vec3::new(0.0, 1.3, 0.4)));
        // normal = x × d = (0, −0.8, 0.6)
        assert!(close(blade.normal(), Vec3::new(0.0, -0.8, 0.6)));
    }

    #[test]
    fn d_beyond_the_segment_still_projects_onto_the_line() {
        let blade = Blade::new(Vec3::ZERO, Vec3::X, Vec3::new(3.0, 0.0, 2.0), 1.0).unwrap();
        assert!(close(blade.foot(), Vec3::new(3.0, 0.0, 0.0)));
        assert!(close(blade.direction(), Vec3::Z));
    }

    #[test]
    fn degenerate_blades_are_errors_naming_the_field() {
        let field = |r: Result<Blade, Error>| match r {
            Err(Error::InvalidField { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(Blade::new(Vec3::ONE, Vec3::ONE, Vec3::ZERO, 0.1)), "blade.b");
        assert_eq!(field(Blade::new(Vec3::ZERO, Vec3::X, Vec3::X * 5.0, 0.1)), "blade.d");
        assert_eq!(field(Blade::new(Vec3::ZERO, Vec3::X, Vec3::Y, 0.0)), "blade.width");
        assert_eq!(field(Blade::new(Vec3::ZERO, Vec3::X, Vec3::Y, -1.0)), "blade.width");
        assert_eq!(field(Blade::new(Vec3::NAN, Vec3::X, Vec3::Y, 1.0)), "blade.a");
        let mut blade = Blade::new(Vec3::ZERO, Vec3::X, Vec3::Y, 1.0).unwrap();
        assert!(blade.set_step(0.0).is_err());
        assert!(blade.set_direction_point(Vec3::X * 0.5).is_err());
    }

    #[test]
    fn steps_move_edge_first_and_back_up_without_sweeping() {
        let mut blade =
            Blade::new(Vec3::new(0.0, 2.0, 0.0), Vec3::new(1.0, 2.0, 0.0), Vec3::new(0.0, 3.0, 0.0), 0.4).unwrap();
        blade.set_step(0.1).unwrap();
        let r = blade.step(CutMode::Swept).unwrap();
        assert!(close(blade.a(), Vec3::new(0.0, 1.9, 0.0)), "moves from D towards C");
        assert!((r.depth - 0.5).abs() < 1e-6, "swept: width + Δs");
        assert!((blade.region(CutMode::Discrete).depth - 0.4).abs() < 1e-6);
        blade.back_up();
        assert!(close(blade.a(), Vec3::new(0.0, 2.0, 0.0)));
        assert!((blade.region(CutMode::Swept).depth - 0.4).abs() < 1e-6, "backing up sweeps nothing");
    }

    #[test]
    fn discrete_mode_refuses_steps_of_a_width_or_more() {
        let mut blade = Blade::new(Vec3::ZERO, Vec3::X, Vec3::Y, 0.2).unwrap();
        blade.set_step(0.2).unwrap();
        let e = blade.step(CutMode::Discrete).unwrap_err().to_string();
        assert!(e.contains("blade.step") && e.contains("width"), "{e}");
        assert!(blade.step(CutMode::Swept).is_ok());
    }

    #[test]
    fn crossing_is_decided_the_same_whichever_way_the_blade_faces() {
        let blade =
            Blade::new(Vec3::new(-1.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0), 1.0).unwrap();
        let r = blade.region(CutMode::Discrete); // the plane z = 0, rectangle x ∈ [−1, 1], y ∈ [0, 1]
        assert!(r.crosses(Vec3::new(0.0, 0.5, -0.1), Vec3::new(0.0, 0.5, 0.1)));
        assert!(!r.crosses(Vec3::new(0.0, 1.5, -0.1), Vec3::new(0.0, 1.5, 0.1)), "above the rectangle");
        assert!(!r.crosses(Vec3::new(0.0, 0.5, 0.1), Vec3::new(0.0, 0.5, 0.2)), "same side");
        // A particle exactly on the plane is on the positive side: a link to the negative side
        // is cut, a link to the positive side is not.
        let on = Vec3::new(0.0, 0.5, 0.0);
        let s = r.side(Vec3::new(0.0, 0.5, 0.1)).signum();
        assert!(r.crosses(on, Vec3::new(0.0, 0.5, -0.1 * s)));
        assert!(!r.crosses(on, Vec3::new(0.0, 0.5, 0.1 * s)));
    }
}
