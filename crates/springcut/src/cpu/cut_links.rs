//! CPU twin of `shaders/cut_links.wgsl`: breaks the alive links that cross the blade's
//! rectangle, with the same culling and the same per-link arithmetic (see the WGSL file for
//! why the culling thresholds are safe). Each particle writes only its own mask.

use glam::Vec3;
use rayon::prelude::*;

use crate::blade::Region;
use crate::lattice::{Layout, SLOTS};
use crate::state::{State, flags};
use crate::uniforms::{CULL_TOLERANCE, CutParams, CutStats};

pub(crate) fn cut_links(layout: &Layout, region: &Region, cut: &CutParams, s: &mut State, reach: &[f32]) -> CutStats {
    let culling = cut.culling == 1;
    let tolerance = cut.tolerance;
    let lo = Vec3::from_array(cut.box_min);
    let hi = Vec3::from_array(cut.box_max);
    let State { pos, masks, flags: f, .. } = s;
    let position = |i: usize| Vec3::new(pos[0][i], pos[1][i], pos[2][i]);
    masks
        .par_iter_mut()
        .enumerate()
        .map(|(i, mask)| {
            let mut stats = CutStats::default();
            if f[i] & flags::ACTIVE == 0 {
                return stats;
            }
            let xi = position(i);
            if culling {
                let margin = reach[i] * (1.0 + CULL_TOLERANCE) + tolerance;
                if xi.cmplt(lo - margin).any() || xi.cmpgt(hi + margin).any() {
                    return stats;
                }
                if region.side(xi).abs() > margin {
                    return stats;
                }
            }
            let mut kept = *mask;
            for k in 0..SLOTS {
                if (*mask >> k) & 1 == 0 {
                    continue;
                }
                let Some(j) = layout.neighbour(i, k) else { continue };
                let xj = position(j);
                stats.links_tested += 1;
                let hit = if i < j { region.crosses(xi, xj) } else { region.crosses(xj, xi) };
                if hit {
                    kept &= !(1 << k);
                    if i < j {
                        stats.links_cut += 1;
                    }
                }
            }
            *mask = kept;
            stats.particles_tested = 1;
            stats
        })
        .reduce(CutStats::default, |a, b| CutStats {
            particles_tested: a.particles_tested + b.particles_tested,
            links_tested: a.links_tested + b.links_tested,
            links_cut: a.links_cut + b.links_cut,
            labels_changed: 0,
        })
}
