//! What must hold after every call on a [`Simulation`], checked from the public API against
//! independent expectations (a brute-force union-find, the lattice's slot pairing).

use springcut::lattice::{OFFSETS, SLOTS};
use springcut::{Error, Simulation};

/// A link's two bits are equal: slot `k` of `i` and slot `k ^ 1` of its neighbour; a slot
/// that points outside the lattice is never alive; an inactive particle links to nothing.
pub(crate) fn masks_symmetric(sim: &Simulation) {
    let masks = sim.alive_masks();
    let layout = sim.layout();
    assert_eq!(masks.len(), sim.particle_count(), "one mask per particle");
    for i in 0..masks.len() {
        let active = sim.is_active(i as u32).unwrap();
        for k in 0..SLOTS {
            let bit = masks[i] >> k & 1;
            match layout.neighbour(i, k) {
                None => {
                    assert_eq!(bit, 0, "particle {i} slot {k} {:?} points outside its lattice but is alive", OFFSETS[k])
                }
                Some(j) => {
                    let back = masks[j] >> (k ^ 1) & 1;
                    assert_eq!(bit, back, "link {i}-{j} (slot {k}/{}) has unequal bits {bit}/{back}", k ^ 1);
                    if !active {
                        assert_eq!(bit, 0, "inactive particle {i} keeps an alive link to {j}");
                    }
                }
            }
        }
        assert_eq!(masks[i] >> SLOTS, 0, "particle {i}: mask bits above the 24 slots");
    }
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Piece labels equal the smallest particle index of each connected component of the alive
/// links among active particles (brute-force union-find), `u32::MAX` for inactive particles;
/// the piece count is the number of components.
pub(crate) fn labels_match_links(sim: &Simulation) {
    let n = sim.particle_count();
    let masks = sim.alive_masks();
    let layout = sim.layout();
    let mut parent: Vec<usize> = (0..n).collect();
    for i in 0..n {
        for k in 0..SLOTS {
            if masks[i] >> k & 1 == 1
                && let Some(j) = layout.neighbour(i, k)
            {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                // The smaller root wins, so every root is its component's smallest index.
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let labels = sim.piece_labels().unwrap();
    assert_eq!(labels.len(), n, "one label per particle");
    let mut pieces = 0;
    for i in 0..n {
        if !sim.is_active(i as u32).unwrap() {
            assert_eq!(labels[i], u32::MAX, "inactive particle {i} has label {}", labels[i]);
            continue;
        }
        let root = find(&mut parent, i);
        pieces += usize::from(root == i);
        assert_eq!(
            labels[i] as usize, root,
            "particle {i}: label {} but its linked component starts at {root}",
            labels[i]
        );
    }
    assert_eq!(sim.piece_count(), pieces, "piece_count() against the components of the alive links");
}

/// How far outside the room a movable particle may be seen: the walls put a particle back
/// exactly on the wall, so only the rounding of that position remains.
pub(crate) fn room_tolerance(sim: &Simulation) -> f32 {
    let r = &sim.scene().room;
    4.0 * f32::EPSILON * r.min.abs().max(r.max.abs()).max_element().max(1.0)
}

/// Every position is finite; every active particle is inside the room (within
/// [`room_tolerance`]). Pinned particles count too: they are placed inside and never move.
pub(crate) fn positions_finite_and_inside(sim: &Simulation) {
    let room = sim.scene().room;
    let tol = room_tolerance(sim);
    let (x, v) = (sim.positions().unwrap(), sim.velocities().unwrap());
    for i in 0..x.len() {
        assert!(x[i].is_finite() && v[i].is_finite(), "particle {i}: position {} velocity {}", x[i], v[i]);
        if sim.is_active(i as u32).unwrap() {
            let (lo, hi) = (room.min - tol, room.max + tol);
            assert!(
                x[i].cmpge(lo).all() && x[i].cmple(hi).all(),
                "particle {i} at {} is outside the room {} .. {}",
                x[i],
                room.min,
                room.max
            );
        }
    }
}

/// All of the above.
pub(crate) fn check_state(sim: &Simulation) {
    masks_symmetric(sim);
    labels_match_links(sim);
    positions_finite_and_inside(sim);
}

/// The error names one of `names` (a field, an argument, a path), and says something beyond it.
pub(crate) fn names_one_of(e: &Error, names: &[&str]) {
    let text = e.with_causes();
    assert!(names.iter().any(|n| text.contains(n)), "error does not name any of {names:?}: {text}");
    if let Error::InvalidField { field, message } = e {
        assert!(!field.is_empty() && message.len() > 5, "field error without field or message: {text}");
    }
}
