// XPBD, 2 of 4: one colour of one Gauss–Seidel sweep over the links. A thread owns the link in
// even slot k = colour − parity from its particle i to j = i + offset_k, when the link is
// alive, has this colour's parity and a non-zero stiffness; no two links of a colour share a
// particle, so the thread writes both ends without a race. Compliance α̃ = 1/(k·dt²) and the
// paper's damping γ = α̃·β̃/dt with β̃ = c·dt² (so γ = c/(k·dt)):
//   Δλ = (−C − α̃λ − γ·∇C·(x − x_prev)) / ((1 + γ)(wᵢ + wⱼ) + α̃),  x ± w·∇C·Δλ.
// λ accumulates over the step's iterations, so the stiffness reached does not depend on
// their number (only how close to it a step gets).
//
// Index safety: `i` is checked against the particle count, `j` comes from coordinates that
// `lattice_contains` accepted inside `i`'s body (whose particles are all below the count) or, in
// a mesh body, from an alive slot (`slot_neighbour`), the
// body index has four bits (`body_of`, below MAX_BODIES) and `lambda` holds XPBD_MULTIPLIERS
// entries per particle, the first XPBD_LINKS of them the links'.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<uniform> sweep: XpbdSweep;
@group(0) @binding(2) var<storage, read_write> particles: array<ParticleRecord>;
@group(0) @binding(3) var<storage, read> prev: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> lambda: array<f32>;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(5) var<storage, read> segments: array<Segment>;
@group(0) @binding(6) var<storage, read> segment_of: array<u32>;

@compute @workgroup_size(64)
fn xpbd_project(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    let bits_i = particles[i].bits;
    if (bits_i & FLAG_ACTIVE) == 0u {
        return;
    }
    let k = sweep.colour & ~1u;
    // Colours follow the body's own coordinates, so links of a colour still share no particle.
    let body = body_of(bits_i);
    let c = body_coord(i, body);
    if xpbd_colour_of(c, k) != sweep.colour || ((bits_i >> k) & 1u) == 0u {
        return;
    }
    var j = 0u;
    if params.bodies[body].first_segment != NOT_SPARSE {
        // A mesh body's set bit means its neighbour exists.
        j = slot_neighbour(i, body, k);
    } else {
        let dims = params.bodies[body].dims;
        let n = c + slot_offset(k);
        if !lattice_contains(n, dims) {
            return;
        }
        j = params.bodies[body].base + lattice_index(n, dims);
    }
    let family = slot_family(k);
    // A weighted body's link has its share of the family's stiffness and damping (compliance
    // 1 / (w·k)); w is a power of two, so w·k and w·c are exact.
    let weight = link_weight(axis_shares(i, body), k);
    let stiffness = weight * params.bodies[body].stiffness[family];
    let bits_j = particles[j].bits;
    let wi = particle_inverse_mass(i, bits_i);
    let wj = particle_inverse_mass(j, bits_j);
    let w = wi + wj;
    if stiffness <= 0.0 || w == 0.0 || (bits_j & FLAG_ACTIVE) == 0u {
        return;
    }
    let xi = particles[i].x;
    let xj = particles[j].x;
    let d = xi - xj;
    let len = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    if len == 0.0 {
        return;
    }
    let g = d * (1.0 / len);
    let dt = params.dt;
    let alpha = 1.0 / (stiffness * dt * dt);
    let gamma = (weight * params.bodies[body].damping[family]) / (stiffness * dt);
    let moved = (xi - prev[i].xyz) - (xj - prev[j].xyz);
    let rate = g.x * moved.x + g.y * moved.y + g.z * moved.z;
    let slot = i * XPBD_MULTIPLIERS + k / 2u;
    let lam = lambda[slot];
    let dl = (-(len - params.bodies[body].rest[family]) - alpha * lam - gamma * rate) / ((1.0 + gamma) * w + alpha);
    lambda[slot] = lam + dl;
    particles[i].x = xi + g * (wi * dl);
    particles[j].x = xj - g * (wj * dl);
}
