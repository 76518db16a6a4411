//! CPU twin of `shaders/pick_nearest.wgsl`: the active particle
//! whose sphere the ray meets first, the smallest index among equally near ones. Chunks of the
//! struct-of-arrays positions are scanned in parallel with a branch-free inner loop (the same
//! arithmetic as `Ray::hit_sphere`), so it vectorises.

use rayon::prelude::*;

use crate::geometry::Ray;
use crate::state::{State, flags};

const CHUNK: usize = 8192;

pub(crate) fn pick_nearest(s: &State, ray: &Ray, radius: f32) -> Option<(u32, f32)> {
    let (o, d) = (ray.origin, ray.direction);
    let r2 = radius * radius;
    let n = s.len();
    let (dist, index) = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let range = c * CHUNK..((c + 1) * CHUNK).min(n);
            let (xs, ys, zs) = (&s.pos[0][range.clone()], &s.pos[1][range.clone()], &s.pos[2][range.clone()]);
            let fl = &s.flags[range.clone()];
            let mut best = (f32::INFINITY, u32::MAX);
            for t in 0..xs.len() {
                let (ox, oy, oz) = (o.x - xs[t], o.y - ys[t], o.z - zs[t]);
                let b = ox * d.x + oy * d.y + oz * d.z;
                let cc = ox * ox + oy * oy + oz * oz - r2;
                let disc = b * b - cc;
                let hit = -b - disc.max(0.0).sqrt();
                let dist = if cc <= 0.0 {
                    0.0
                } else if disc < 0.0 || b > 0.0 {
                    f32::INFINITY
                } else {
                    hit
                };
                let dist = if fl[t] & flags::ACTIVE != 0 { dist } else { f32::INFINITY };
                if dist < best.0 {
                    best = (dist, (range.start + t) as u32);
                }
            }
            best
        })
        .reduce(|| (f32::INFINITY, u32::MAX), |a, b| if b.0 < a.0 || (b.0 == a.0 && b.1 < a.1) { b } else { a });
    (index != u32::MAX).then_some((index, dist))
}
