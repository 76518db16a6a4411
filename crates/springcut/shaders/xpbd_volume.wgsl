// XPBD, 3 of 4: one colour of one Gauss–Seidel sweep over the cells' volume constraints, after
// the link colours of the sweep (only when a body has a volume term). A cell's constraint is
// C = J − 1, J = det F at its centre (`volume_forces`: ∇_r C = cof(F)·g_r), its compliance
// α̃ = 1/(κV₀·dt²) (so its energy is the volume term's ½κV₀(J − 1)²) and its damping
// γ = c_V/(κV₀·dt), as the links' γ = c/(k·dt):
//   Δλ = (−C − α̃λ − γ·∇C·(x − x_prev)) / ((1 + γ)·Σ_r w_r|∇_r C|² + α̃),  x_r += w_r·∇_r C·Δλ.
// A thread owns the cell whose minimum corner is its particle i, when the cell exists, is
// intact (its 24 links alive, `corner_links`) and has this dispatch's colour: the parities of
// its minimum corner's coordinates in the body's own lattice (`xpbd_cell_colour`, colour =
// sweep.colour − XPBD_LINK_COLOURS). Two cells of a colour have minimum corners an even, non-zero
// distance apart on some axis, so they share no corner and the thread writes its 8 corners
// without a race. λ sits in the minimum corner's last multiplier slot; pinned and inactive
// corners have w = 0. The arithmetic of `project_cells` in `src/cpu/xpbd.rs`.
//
// Index safety: `i` is checked against the particle count, the length of every per-particle
// buffer; a full box's cell is used only when its minimum corner m has m + 1 < dims on every
// axis, so its 8 corners lie inside the particle's own body and base + lattice_index(corner) is
// below the particle count; a mesh body's corners are neighbours of alive slots
// (`slot_neighbour`), below the count; the body index has four bits (`body_of`, below
// MAX_BODIES); `lambda` holds XPBD_MULTIPLIERS entries per particle; the private corner arrays
// are indexed by loop counters below 8.

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<uniform> sweep: XpbdSweep;
@group(0) @binding(2) var<storage, read_write> particles: array<ParticleRecord>;
@group(0) @binding(3) var<storage, read> prev: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> lambda: array<f32>;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(5) var<storage, read> segments: array<Segment>;
@group(0) @binding(6) var<storage, read> segment_of: array<u32>;

// The colour of the cell with minimum corner m (`cell_colour_of` in the CPU twin).
fn xpbd_cell_colour(m: vec3<i32>) -> u32 {
    let p = vec3<u32>(m & vec3(1));
    return p.x + 2u * p.y + 4u * p.z;
}

@compute @workgroup_size(64)
fn xpbd_volume(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = thread_index(gid, groups);
    if i >= params.particle_count {
        return;
    }
    let bits_i = particles[i].bits;
    if (bits_i & FLAG_ACTIVE) == 0u {
        return;
    }
    let body = body_of(bits_i);
    let stiffness = params.bodies[body].volume_stiffness;
    if stiffness <= 0.0 {
        return;
    }
    let m = body_coord(i, body);
    if xpbd_cell_colour(m) != sweep.colour - XPBD_LINK_COLOURS {
        return;
    }
    var corners: array<u32, 8>;
    if params.bodies[body].first_segment != NOT_SPARSE {
        corners = sparse_cell_corners(body, i);
        if corners[0] == NO_PARTICLE {
            return;
        }
    } else {
        if any(m >= vec3<i32>(params.bodies[body].dims) - 1) {
            return;
        }
        corners = box_cell_corners(body, m);
    }
    var x: array<vec3<f32>, 8>;
    var w: array<f32, 8>;
    for (var r = 0u; r < 8u; r++) {
        let j = corners[r];
        let bits_j = particles[j].bits;
        let need = corner_links(r);
        if (bits_j & need) != need {
            return;
        }
        x[r] = particles[j].x;
        w[r] = select(0.0, particle_inverse_mass(j, bits_j), (bits_j & FLAG_ACTIVE) != 0u);
    }
    let inv4p = 1.0 / (4.0 * params.bodies[body].rest.x);
    let f = cell_gradient(x, inv4p);
    // The columns of cof(F): ∂J/∂F.
    let c0 = cross3(f[1], f[2]);
    let c1 = cross3(f[2], f[0]);
    let c2 = cross3(f[0], f[1]);
    let jac = dot3(f[0], c0);
    var g: array<vec3<f32>, 8>;
    var rate = 0.0;
    var wg = 0.0;
    for (var r = 0u; r < 8u; r++) {
        g[r] = corner_gradient(body, mat3x3(c0, c1, c2), r);
        rate += dot3(g[r], x[r] - prev[corners[r]].xyz);
        wg += w[r] * dot3(g[r], g[r]);
    }
    if wg == 0.0 {
        return;
    }
    let dt = params.dt;
    let alpha = 1.0 / (stiffness * dt * dt);
    let gamma = params.bodies[body].volume_damping / (stiffness * dt);
    let slot = i * XPBD_MULTIPLIERS + XPBD_LINKS;
    let lam = lambda[slot];
    let dl = (-(jac - 1.0) - alpha * lam - gamma * rate) / ((1.0 + gamma) * wg + alpha);
    lambda[slot] = lam + dl;
    for (var r = 0u; r < 8u; r++) {
        particles[corners[r]].x = x[r] + g[r] * (w[r] * dl);
    }
}
