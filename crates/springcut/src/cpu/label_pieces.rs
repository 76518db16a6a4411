//! CPU twin of `shaders/init_labels.wgsl` and `shaders/label_pieces.wgsl`: the same rounds
//! (smallest label among alive neighbours, then a pointer jump) until no label changes. The
//! CPU runs each round in index order, updating in place, which reaches the same fixed point
//! (every piece labelled by its smallest particle index) in fewer rounds.

use crate::lattice::{Layout, SLOTS};
use crate::state::flags;

/// Label of inactive particles (`NO_LABEL` in WGSL).
pub(crate) const NO_LABEL: u32 = u32::MAX;

pub(crate) fn label_pieces(layout: &Layout, masks: &[u32], particle_flags: &[u32]) -> Vec<u32> {
    let n = particle_flags.len();
    let active = |i: usize| particle_flags[i] & flags::ACTIVE != 0;
    let mut labels: Vec<u32> = (0..n).map(|i| if active(i) { i as u32 } else { NO_LABEL }).collect();
    loop {
        let mut changed = false;
        for i in 0..n {
            if !active(i) {
                continue;
            }
            let old = labels[i];
            let mut m = old;
            for k in 0..SLOTS {
                if let Some(j) = layout.link_alive(masks, i, k)
                    && active(j)
                {
                    m = m.min(labels[j]);
                }
            }
            m = m.min(labels[m as usize]);
            if m < old {
                labels[i] = m;
                changed = true;
            }
        }
        if !changed {
            return labels;
        }
    }
}
