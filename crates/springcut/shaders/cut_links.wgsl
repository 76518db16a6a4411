// Breaks every alive link whose segment crosses the blade's rectangle. One thread per
// particle; a thread clears only its own mask bits. Both ends of a link decide identically:
// they evaluate the crossing with the lower-index end first, the same floating-point
// operations on the same positions. Cuts always clear both bits, so a link is alive exactly
// when its own bit is set and no thread reads another particle's mask: there is no race.
//
// Culling (mode.x == 1) skips work that provably cannot cut anything, so the result is
// identical to the brute-force test (mode.x == 0):
// - A particle outside the rectangle's bounding box inflated by its own longest alive link
//   (its `MotionRecord.reach`, from `spring_forces` on the current positions; a cut only removes links, so it
//   stays an upper bound until the next step) is skipped. If a link crosses the rectangle at X,
//   each end lies within the link's length of X, which is at most that end's reach, and X is
//   inside the rectangle, so both ends pass this test. (This bounds each particle by its own
//   links: no body-wide maximum, no reduction.)
// - A particle farther from the plane than its reach is skipped. A crossing link has its ends
//   on opposite sides, so |s_i| <= |s_i - s_j| <= |x_i - x_j| <= reach[i].
// Both bounds are widened by a relative 1e-5 plus `tolerance`, the host's absolute 1e-5 of
// the coordinates' magnitude, which exceeds the f32 rounding of the plane distances, the
// lengths and the crossing point (a few ulps of the coordinates each, < 1e-6 relative).
//
// Index safety: `i` is checked against the particle count, the length of every per-particle
// buffer; neighbour indices are only formed for alive slots (`slot_neighbour`), below the count.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<uniform> cut: CutParams;
// A thread rewrites only its own `bits` while its neighbours read its `x`: disjoint bytes.
@group(0) @binding(2) var<storage, read_write> particles: array<ParticleRecord>;
@group(0) @binding(3) var<storage, read> motions: array<MotionRecord>;
@group(0) @binding(4) var<storage, read_write> stats: CutStats;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(5) var<storage, read> segments: array<Segment>;
@group(0) @binding(6) var<storage, read> segment_of: array<u32>;

fn plane_side(x: vec3<f32>) -> f32 {
    let r = x - cut.origin;
    let n = cut.normal;
    return r.x * n.x + r.y * n.y + r.z * n.z;
}

// The segment lo–hi (lower particle index first) crosses the plane inside the rectangle; a
// point on the plane counts as the positive side. Same operations as `Region::crosses`.
fn crosses(lo: vec3<f32>, hi: vec3<f32>) -> bool {
    let sa = plane_side(lo);
    let sb = plane_side(hi);
    if (sa >= 0.0) == (sb >= 0.0) {
        return false;
    }
    let t = sa / (sa - sb);
    let x = lo + (hi - lo) * t;
    let r = x - cut.origin;
    let e = cut.edge;
    let d = cut.along;
    let u = r.x * e.x + r.y * e.y + r.z * e.z;
    let v = r.x * d.x + r.y * d.y + r.z * d.z;
    return u >= 0.0 && u <= cut.length && v >= 0.0 && v <= cut.depth;
}

@compute @workgroup_size(64)
fn cut_links(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    let mask = particles[i].bits;
    let body = body_of(mask);
    if (mask & FLAG_ACTIVE) == 0u {
        return;
    }
    let xi = particles[i].x;
    let tolerance = cut.tolerance;
    if cut.culling == 1u {
        let margin = motions[i].reach * (1.0 + 1e-5) + tolerance;
        if any(xi < cut.box_min - margin) || any(xi > cut.box_max + margin) {
            return;
        }
        if abs(plane_side(xi)) > margin {
            return;
        }
    }
    var kept = mask;
    var tested = 0u;
    var broken = 0u;
    for (var k = 0u; k < SLOTS; k++) {
        if ((mask >> k) & 1u) == 0u {
            continue;
        }
        let j = slot_neighbour(i, body, k);
        let xj = particles[j].x;
        tested += 1u;
        var hit = false;
        if i < j {
            hit = crosses(xi, xj);
        } else {
            hit = crosses(xj, xi);
        }
        if hit {
            kept &= ~(1u << k);
            if i < j {
                broken += 1u;
            }
        }
    }
    particles[i].bits = kept;
    atomicAdd(&stats.particles_tested, 1u);
    atomicAdd(&stats.links_tested, tested);
    atomicAdd(&stats.links_cut, broken);
}
