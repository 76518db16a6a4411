//! CPU twin of `shaders/pick_nearest.wgsl` and `shaders/pick_index.wgsl`: the active particle
//! whose sphere the ray meets first, the smallest index among equally near ones.

use glam::Vec3;
use rayon::prelude::*;

use crate::interaction::Ray;
use crate::state::{State, flags};

pub(crate) fn pick_nearest(s: &State, ray: &Ray, radius: f32) -> Option<(u32, f32)> {
    (0..s.len())
        .into_par_iter()
        .filter(|&i| s.flags[i] & flags::ACTIVE != 0)
        .filter_map(|i| {
            let centre = Vec3::new(s.pos[0][i], s.pos[1][i], s.pos[2][i]);
            ray.hit_sphere(centre, radius).map(|t| (i as u32, t))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
}
