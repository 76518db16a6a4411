// Implicit Euler, CG, before each `cg_apply`: each intact cell's Σ_r ∇_r J·p_r over its 8
// corners in order, once per cell (at its minimum corner; 0 where the cell is not intact), for
// `cg_apply` to gather ∇_q J·(coefficient·sum) from at each of its corners. ∇_r J = cof(F)·g_r
// with cof(F) the cell term `cell_terms` wrote in the last force pass, at the step's start
// positions and links (the host's changes to either refresh the forces first). The arithmetic,
// operation for operation, of `cell_sums` in `src/cpu/implicit.rs`, which does the same.
//
// Index safety: `m` is checked against the particle count, the length of every per-particle
// buffer (`cells` and `sums` included when a body has a volume term and the integrator is
// implicit Euler); the cells' corners are below it (`common/cells.wgsl`).

@group(0) @binding(0) var<uniform> params: KernelParams;
@group(0) @binding(1) var<storage, read> particles: array<ParticleRecord>;
@group(0) @binding(2) var<storage, read> cells: array<CellTerm>;
@group(0) @binding(3) var<storage, read> p: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> sums: array<f32>;
// The segment table and each particle's row in it (`common/slots.wgsl`; mesh bodies only).
@group(0) @binding(5) var<storage, read> segments: array<Segment>;
@group(0) @binding(6) var<storage, read> segment_of: array<u32>;

@compute @workgroup_size(64)
fn cg_cell_sums(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let m = thread_index(gid, groups);
    if m >= params.particle_count {
        return;
    }
    let body = body_of(particles[m].bits);
    // No particle of a body without the term reads its cells.
    if params.bodies[body].volume_stiffness <= 0.0 {
        return;
    }
    let cell = cells[m];
    if cell.intact == 0u {
        sums[m] = 0.0;
        return;
    }
    // An intact cell exists: its corners by coordinates or by links.
    var corners: array<u32, 8>;
    if params.bodies[body].first_segment == NOT_SPARSE {
        corners = box_cell_corners(body, lattice_coord(m - params.bodies[body].base, params.bodies[body].dims));
    } else {
        corners = sparse_cell_corners(body, m);
    }
    let cof = mat3x3(cell.cof0, cell.cof1, cell.cof2);
    var sum = 0.0;
    for (var r = 0u; r < 8u; r++) {
        sum += dot3(corner_gradient(body, cof, r), p[corners[r]].xyz);
    }
    sums[m] = sum;
}
