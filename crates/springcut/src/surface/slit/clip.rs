//! A cap face clipped to the window (Sutherland–Hodgman against its four edge lines), its
//! points keyed by what they lie on so that neighbouring faces make the same vertex.

use glam::DVec3;

use super::Window;

/// A point of a cap being clipped: a plane point of the below side, or one the clip made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) enum Point {
    /// Below-side vertex `0`.
    Input(u32),
    /// Where window line `2` crosses the below side's edge `0`–`1` (lower index first).
    OnEdge(u32, u32, u8),
    /// Where window lines `0` and `1` meet (lower first).
    Corner(u8, u8),
    /// The middle of the part of the below side's edge `0`–`1` inside the window, where the
    /// edge enters and leaves it between its ends, or runs inside it between two points on its
    /// edge: each side has its own copy, so the slit's two lips along the edge are two edges.
    Mid(u32, u32),
}

/// How near a window's edge line a point may be and count as on it: the rounding of f32
/// positions and blades, a millionth of the window's size and distance from the origin. (Ten
/// times that was tried: it ends fewer slivers at sharp section corners but lays more section
/// edges along a window line, where four faces would meet.)
pub(super) fn tolerance(window: &Window) -> f64 {
    1e-6 * (window.length + (window.v.1 - window.v.0) + window.origin.abs().max_element())
}

/// What a clipped polygon's edge runs along.
#[derive(Debug, Clone, Copy)]
enum Carrier {
    /// The below side's edge between these vertices (lower index first).
    Edge(u32, u32),
    /// A window line.
    Line(u8),
}

/// The polygon of cap triangle `tri` inside the window, as points.
pub(super) fn clip(tri: &[u32; 3], window: &Window, position: &impl Fn(Point) -> DVec3) -> Vec<Point> {
    // Most of a section lies outside a blade's window: a triangle with every corner outside
    // one edge line has nothing inside.
    let tolerance = tolerance(window);
    let corners = tri.map(|v| window.lines(position(Point::Input(v))));
    if (0..4).any(|k| corners.iter().all(|l| l[k] < -tolerance)) {
        return Vec::new();
    }
    let sorted = |a: u32, b: u32| Carrier::Edge(a.min(b), a.max(b));
    let mut polygon: Vec<(Point, Carrier)> =
        (0..3).map(|k| (Point::Input(tri[k]), sorted(tri[k], tri[(k + 1) % 3]))).collect();
    for line in 0..4u8 {
        if polygon.is_empty() {
            break;
        }
        // Within rounding of the line is on it (f32 positions and blade: a vertex on the
        // blade's edge is off it by a few steps of its coordinates).
        let s: Vec<f64> = (polygon.iter())
            .map(|&(p, _)| window.lines(position(p))[line as usize])
            .map(|s| if s.abs() <= tolerance { 0.0 } else { s })
            .collect();
        let crossing = |c: Carrier| match c {
            Carrier::Edge(lo, hi) => Point::OnEdge(lo, hi, line),
            Carrier::Line(m) => Point::Corner(m.min(line), m.max(line)),
        };
        // A point inside on the line (or within rounding of it) is where its edge leaves or enters
        // the window: no point of its own at the same place (a zero-area face). Neighbouring faces
        // decide the same, as they compute the same point's lines.
        let on_line = |s: f64| s == 0.0;
        let mut next = Vec::with_capacity(polygon.len() + 1);
        for e in 0..polygon.len() {
            let (p, carrier) = polygon[e];
            let (sp, sq) = (s[e], s[(e + 1) % polygon.len()]);
            if sp >= 0.0 {
                if sq >= 0.0 {
                    next.push((p, carrier));
                } else if on_line(sp) {
                    next.push((p, Carrier::Line(line)));
                } else {
                    next.push((p, carrier));
                    next.push((crossing(carrier), Carrier::Line(line)));
                }
            } else if sq >= 0.0 && !on_line(sq) {
                next.push((crossing(carrier), carrier));
            }
        }
        polygon = next;
    }
    // Repeated points dropped (each keeps the carrier of the edge leaving its last copy).
    let mut points: Vec<(Point, Carrier)> = Vec::with_capacity(polygon.len());
    for (p, carrier) in polygon {
        match points.last_mut() {
            Some(last) if last.0 == p => last.1 = carrier,
            _ => points.push((p, carrier)),
        }
    }
    while points.len() > 1 && points.first().map(|f| f.0) == points.last().map(|l| l.0) {
        points.pop(); // the first copy's carrier leaves it
    }
    // Between two points on the window's edge joined by an edge of the below side that runs
    // inside the window (where it enters and leaves between its ends, or cuts across a corner
    // of the window), that edge's middle: the two points are each one vertex for both sides
    // (the slit is closed there), the edge between them is not, or four faces would share it.
    let strictly_inside = |p: Point| window.lines(position(p)).iter().all(|&s| s > tolerance);
    let n = points.len();
    let mut out = Vec::with_capacity(n + 1);
    for k in 0..n {
        let ((p, carrier), q) = (points[k], points[(k + 1) % n].0);
        out.push(p);
        match (p, q, carrier) {
            (Point::OnEdge(lo, hi, _), Point::OnEdge(lo2, hi2, _), _) if (lo, hi) == (lo2, hi2) => {
                out.push(Point::Mid(lo, hi));
            }
            (_, _, Carrier::Edge(lo, hi))
                if n >= 3
                    && !strictly_inside(p)
                    && !strictly_inside(q)
                    && window.lines((position(p) + position(q)) / 2.0).iter().all(|&s| s > tolerance) =>
            {
                out.push(Point::Mid(lo, hi));
            }
            _ => {}
        }
    }
    out
}
