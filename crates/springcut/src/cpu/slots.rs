//! CPU twin of `shaders/common/slots.wgsl`: where a particle's slot neighbours are. In a full
//! box slot `k`'s neighbour is `i + offset_k` (the box's offsets, or its coordinates); in a mesh
//! body (a sparse lattice) `i + ` the offset of `i`'s [`Segment`], a run of particles along x
//! whose neighbours all sit at one offset per slot.

use std::ops::Range;

use glam::IVec3;

use crate::lattice::{OFFSETS, SLOTS, Segment, Span};

/// The segment of particle `i` (a global index) of `span`, when the body is a mesh body.
pub(crate) fn segment(span: &Span, i: usize) -> Option<&Segment> {
    let sparse = span.lattice.as_sparse()?;
    Some(&sparse.segments()[sparse.segment_of()[i - span.base] as usize])
}

/// Slot `k`'s neighbour of particle `i` (global, at lattice coordinates `c` of `span`), for a
/// slot whose bit `i` has set: a full box's from the coordinates (`None` outside the box), a
/// mesh body's from the segment (a set bit means the neighbour exists).
pub(crate) fn neighbour(span: &Span, i: usize, c: IVec3, k: usize) -> Option<usize> {
    match segment(span, i) {
        Some(s) => Some((i as isize + s.offsets[k] as isize) as usize),
        None => {
            let n = c + IVec3::from_array(OFFSETS[k]);
            span.lattice.contains(n).then(|| span.base + span.lattice.index(n))
        }
    }
}

/// The slot offsets of particle `i` of `span` (global index): its segment's, or `boxed` (the
/// box's, `BodyParams.slot_offsets`) for a full box.
pub(crate) fn offsets<'a>(span: &'a Span, i: usize, boxed: &'a [i32; SLOTS]) -> &'a [i32; SLOTS] {
    segment(span, i).map_or(boxed, |s| &s.offsets)
}

/// Calls `f` for each run of `span`'s particles inside `range` (global indices) whose slot
/// neighbours sit at one index offset each, in index order: the whole share for a full box (with
/// `boxed`, its offsets), each segment's share for a mesh body.
pub(crate) fn runs(
    span: &Span,
    range: Range<usize>,
    boxed: &[isize; SLOTS],
    mut f: impl FnMut(Range<usize>, &[isize; SLOTS]),
) {
    let (start, end) = (range.start.max(span.base), range.end.min(span.base + span.lattice.len()));
    if start >= end {
        return;
    }
    let Some(sparse) = span.lattice.as_sparse() else {
        f(start..end, boxed);
        return;
    };
    let segments = sparse.segments();
    let local = start - span.base;
    let first = segments.partition_point(|s| s.first as usize + s.len as usize <= local);
    for s in &segments[first..] {
        let a = span.base + s.first as usize;
        if a >= end {
            break;
        }
        let b = (a + s.len as usize).min(end);
        f(a.max(start)..b, &s.offsets.map(|o| o as isize));
    }
}
