//! The window a slit is open in: the rectangle of the cutting plane a blade has swept.

use glam::DVec3;

/// A rectangle of a plane: `origin + u·edge + v·along` with u ∈ [0, length], v ∈ [v.0, v.1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// A corner on the blade's edge line.
    pub origin: DVec3,
    /// Unit vector along the blade's edge.
    pub edge: DVec3,
    /// Unit vector in the plane across the edge.
    pub along: DVec3,
    /// Extent along `edge`.
    pub length: f64,
    /// Extent along `along`: from, to.
    pub v: (f64, f64),
}

impl Window {
    /// The window of a blade's rectangle (a position or a step of it); its directions made
    /// unit in f64 (a blade's f32 ones are unit to a rounding).
    pub fn of_region(region: &crate::blade::Region) -> Window {
        Window {
            origin: region.origin.as_dvec3(),
            edge: region.edge.as_dvec3().normalize(),
            along: region.along.as_dvec3().normalize(),
            length: region.length as f64,
            v: (0.0, region.depth as f64),
        }
    }

    /// The window holding both, when `other` continues this one: the same plane, edge line and
    /// length, and an overlapping or touching extent across (what a blade's successive steps
    /// sweep). `None` when it is another cut.
    pub fn merged(&self, other: &Window) -> Option<Window> {
        let scale = self.origin.abs().max_element().max(self.length).max(self.v.1 - self.v.0).max(1e-30);
        let tolerance = 1e-5 * scale;
        let d = other.origin - self.origin;
        let normal = self.edge.cross(self.along);
        let parallel = self.edge.dot(other.edge) > 1.0 - 1e-9 && self.along.dot(other.along) > 1.0 - 1e-9;
        if !parallel || d.dot(normal).abs() > tolerance || d.dot(self.edge).abs() > tolerance {
            return None;
        }
        if (other.length - self.length).abs() > tolerance {
            return None;
        }
        let shift = d.dot(self.along);
        let v = (other.v.0 + shift, other.v.1 + shift);
        if v.0 > self.v.1 + tolerance || v.1 < self.v.0 - tolerance {
            return None;
        }
        Some(Window { v: (self.v.0.min(v.0), self.v.1.max(v.1)), ..*self })
    }

    /// Per edge line, how far inside `p` is: u, length − u, v − v.0, v.1 − v (all ≥ 0 inside).
    /// Of a point off the plane, those of its projection on it.
    pub(crate) fn lines(&self, p: DVec3) -> [f64; 4] {
        let r = p - self.origin;
        let (u, v) = (r.dot(self.edge), r.dot(self.along));
        [u, self.length - u, v - self.v.0, self.v.1 - v]
    }

    /// The part of segment `a`–`b` (in the plane) inside the window, as parameters `t` of
    /// `a + t·(b − a)` from, to; empty (from > to) where it misses.
    pub(super) fn span(&self, a: DVec3, b: DVec3) -> (f64, f64) {
        let (sa, sb) = (self.lines(a), self.lines(b));
        (0..4).fold((0.0f64, 1.0f64), |(t0, t1), k| {
            let (p, q) = (sa[k], sb[k]);
            if p >= 0.0 && q >= 0.0 {
                (t0, t1)
            } else if p < 0.0 && q < 0.0 {
                (1.0, 0.0)
            } else {
                let t = p / (p - q);
                if p < 0.0 { (t0.max(t), t1) } else { (t0, t1.min(t)) }
            }
        })
    }

    /// Whether `p` (a point of the plane) is in the window, its edge included.
    pub fn contains(&self, p: DVec3) -> bool {
        self.lines(p).iter().all(|&s| s >= 0.0)
    }

    /// The corner where edge lines `k` (0 or 1) and `m` (2 or 3) meet.
    pub(super) fn corner(&self, k: u8, m: u8) -> DVec3 {
        let (a, b) = (k.min(m), k.max(m));
        let u = if a == 0 { 0.0 } else { self.length };
        let v = if b == 2 { self.v.0 } else { self.v.1 };
        self.origin + self.edge * u + self.along * v
    }
}
