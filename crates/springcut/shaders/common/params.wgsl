// Shared by every kernel: the uniform, the watchdog status, flag bits and integrator codes.
// Mirrored field for field in Rust by `KernelParams`, `BodyParams`, `StepStatus`, ... (one
// struct of the same name each, src/uniforms.rs); a test compares the layouts by field name.
// A `vec3` followed by a scalar shares one 16-byte row; `_pad*` fields fill the rest of a row.

// One body's lattice and material: bodies own consecutive index ranges, so slot k's neighbour
// inside a full box is i + its slot offset k; inside a mesh body (a sparse lattice,
// `first_segment` != NOT_SPARSE) i + the offset k of i's segment (`Segment`, `common/slots.wgsl`).
struct BodyParams {
    dims: vec3<u32>,               // particles along x, y, z
    base: u32,                     // index of the body's first particle
    rest: vec3<f32>,               // rest length per family (structural, shear, bend)
    inverse_mass: f32,             // of a free particle with all 8 of its cells
    stiffness: vec3<f32>,          // per family, of a link with all the cells it borders
    volume_stiffness: f32,         // κ·V₀ of a cell (0: no volume term)
    damping: vec3<f32>,            // axial damping per family, of a link with all its cells
    volume_damping: f32,           // the volume term's damping
    slot_offsets: array<vec4<i32>, 6>, // index offset of slot k at [k / 4][k % 4]
    collision_radius: f32,         // of its particles
    weighted: u32,                 // 1: links and masses weighed by the cells they border (elastic materials)
    first_segment: u32,            // a mesh body's first row of the segment table; NOT_SPARSE for a box
    _pad2: f32,
}

const MAX_BODIES: u32 = 16u;

const NOT_SPARSE: u32 = 0xffffffffu;

// A run of a mesh body's particles, consecutive along x in one lattice row, whose neighbours sit
// at one index offset per slot (`SegmentRecord` in Rust, 112 bytes): particle i of it is at the
// body's lattice coordinates start + (i − first, 0, 0), its slot k neighbour i + offsets[k / 4][k % 4].
struct Segment {
    offsets: array<vec4<i32>, 6>,
    start: vec3<i32>,
    first: u32,                    // global index of its first particle
}

struct KernelParams {
    particle_count: u32,
    body_count: u32,
    volume_on: u32,                // a body has a volume term (1): `volume_forces` runs
    _pad1: u32,
    gravity: vec3<f32>,
    dt: f32,
    wind: vec3<f32>,               // wind velocity
    drag: f32,                     // linear drag (1/s)
    room_min: vec3<f32>,
    wall_restitution: f32,
    room_max: vec3<f32>,
    wall_friction: f32,
    integrator: u32,               // INTEGRATOR_*
    external_force_count: u32,
    iterations: u32,               // solver iterations
    _pad2: u32,
    speed_limit: f32,              // the watchdog calls a faster particle exploded
    tolerance: f32,                // CG: the residual's fall that ends the iterations
    sleep_speed: f32,              // 0: nothing sleeps
    sleep_steps: u32,              // steps of quiet before a sleep bin sleeps
    inverse_cell_size: f32,        // of the contact grid
    contact_distance: f32,         // largest contact distance (sum of two radii)
    contact_restitution: f32,
    contact_friction: f32,
    grid_table_size: u32,          // a power of two, a multiple of 256
    contacts_on: u32,              // particles collide (1) or not (0)
    _pad3: u32,
    _pad4: u32,
    bodies: array<BodyParams, MAX_BODIES>,
}

// The neighbour of particle i at a slot's index offset (`BodyParams.slot_offsets`). Only for
// alive slots: a slot's bit is set only where the neighbour exists (the lattice's full masks;
// cuts only clear bits), so the index is in range.
fn neighbour_at(i: u32, offset: i32) -> u32 {
    return u32(i32(i) + offset);
}

struct StepStatus {
    clock: u32,                    // steps completed
    first_bad_step: atomic<u32>,   // u32::MAX while healthy
    bad_kind: atomic<u32>,         // 1 exploded, 2 non-finite
    asleep: u32,                   // sleep bins asleep during this step (`advance_clock`)
    last_moved: array<atomic<u32>, 32>, // per sleep bin, the last step in which a particle moved
}

// `StepStatus` for kernels that only read it.
struct StepStatusView {
    clock: u32,
    first_bad_step: u32,
    bad_kind: u32,
    asleep: u32,
    last_moved: array<u32, 32>,
}

// Sleeping: pieces are hashed by label into 32 bins (`sleep_bin`). A particle that moves
// faster than the sleep speed stamps its bin with the step (`mark_moving`); at the start of
// each step `advance_clock` puts the bins unstamped for `sleep steps` to sleep, and every
// kernel of the step leaves their particles alone. The decision is made on the device, step
// by step, so it does not depend on how the host batches steps. Labels name whole pieces (a
// stale label a union of today's pieces: cuts only split), so a bin is a union of whole pieces,
// which no alive link joins to another: freezing it changes nothing for the rest, and waking
// it (the host) resumes exactly where it stopped.
fn sleep_bin(label: u32) -> u32 {
    return 1u << (label % 32u);
}

fn in_sleeping_bin(asleep: u32, label: u32) -> bool {
    return asleep != 0u && (asleep & sleep_bin(label)) != 0u;
}

// One blade position or step: the rectangle origin + u·edge + v·along, u in [0, length],
// v in [0, depth], in the plane with unit normal `normal`.
struct CutParams {
    origin: vec3<f32>,
    length: f32,
    edge: vec3<f32>,               // unit
    depth: f32,
    along: vec3<f32>,              // unit
    _pad0: f32,
    normal: vec3<f32>,             // unit
    tolerance: f32,                // absolute tolerance of the culling tests
    box_min: vec3<f32>,            // bounding box of the rectangle (not inflated)
    _pad1: f32,
    box_max: vec3<f32>,
    _pad2: f32,
    culling: u32,                  // culling on (1) or off (0)
    _pad3: u32,
    _pad4: u32,
    _pad5: u32,
}

struct CutStats {
    particles_tested: atomic<u32>,
    links_tested: atomic<u32>,
    links_cut: atomic<u32>,
    labels_changed: atomic<u32>,
}

const NO_LABEL: u32 = 0xffffffffu;

// The contacts of the last step, reset by `grid_scan_sums`.
struct ContactStats {
    pairs: atomic<u32>,            // contact pairs, each once
    max_penetration: atomic<u32>,  // bits of the deepest overlap (non-negative f32s order as u32s)
    responders: atomic<u32>,       // slots listed for `collide_respond`
    _pad: u32,
}

// `collide_respond`'s workgroups, an indirect dispatch: written by `collide_particles`, reset
// by `grid_scan_sums`.
struct IndirectDispatch {
    x: atomic<u32>,
    y: u32,
    z: u32,
    _pad: u32,
}

// A picking ray: origin and sphere radius, unit direction.
struct PickParams {
    origin: vec3<f32>,
    radius: f32,
    direction: vec3<f32>,
    _pad0: f32,
}

struct PickResult {
    distance_bits: atomic<u32>,    // u32::MAX when nothing was hit
    index: atomic<u32>,
}

// Distance along the ray to the sphere around `centre`, 0 when the origin is inside, -1 for a
// miss. The same operations as `Ray::hit_sphere`.
fn sphere_hit(centre: vec3<f32>, origin: vec3<f32>, d: vec3<f32>, radius: f32) -> f32 {
    let oc = origin - centre;
    let b = oc.x * d.x + oc.y * d.y + oc.z * d.z;
    let c = oc.x * oc.x + oc.y * oc.y + oc.z * oc.z - radius * radius;
    if c <= 0.0 {
        return 0.0;
    }
    let disc = b * b - c;
    if disc < 0.0 || b > 0.0 {
        return -1.0;
    }
    return -b - sqrt(disc);
}

// A user force on one particle: constant `force` plus a spring of `stiffness` towards `anchor`
// (dragging), so F = force + stiffness · (anchor − x).
struct ExternalForce {
    force: vec3<f32>,
    index: u32,
    anchor: vec3<f32>,
    stiffness: f32,
}

// The state is three 16-byte records per particle (48 bytes; `StateBuffers` in
// src/gpu/buffers.rs: `particles`, `motions`, `forces`): each vec3 shares its record with one 32-bit field. Kernels read and
// write the members, never the whole record, so a thread that writes its own `bits`, `reach`
// or `label` never races with a neighbour reading its `x`, `v` or `a` (disjoint bytes).
struct ParticleRecord {
    x: vec3<f32>,
    bits: u32,                     // alive-link mask (bits 0..23), FLAG_* (24..27), body (28..31)
}

struct MotionRecord {
    v: vec3<f32>,
    reach: f32,                    // longest alive link (for the blade's culling)
}

struct ForceRecord {
    a: vec3<f32>,
    label: u32,                    // piece label (an atomic word 4i + 3 for the labelling)
}

const MASK_BITS: u32 = 0x00ffffffu;
const FLAG_ACTIVE: u32 = 0x01000000u;
const FLAG_SELECTED: u32 = 0x02000000u;
const FLAG_PINNED: u32 = 0x04000000u;
const BODY_SHIFT: u32 = 28u;

// The body a particle belongs to, from the top four bits of its topology word: always below
// MAX_BODIES, so indexing `params.bodies` with it is in bounds.
fn body_of(bits: u32) -> u32 {
    return bits >> BODY_SHIFT;
}

// A particle's inverse mass: `particle_inverse_mass` in `common/mass.wgsl`.

// Active and free to move.
fn moves(bits: u32) -> bool {
    return (bits & (FLAG_ACTIVE | FLAG_PINNED)) == FLAG_ACTIVE;
}

const INTEGRATOR_SEED_VERLET: u32 = 0u;
const INTEGRATOR_SYMPLECTIC_EULER: u32 = 1u;
const INTEGRATOR_EXPLICIT_EULER: u32 = 2u;
const INTEGRATOR_VELOCITY_VERLET: u32 = 3u;
const INTEGRATOR_XPBD: u32 = 4u;
const INTEGRATOR_IMPLICIT_EULER: u32 = 5u;

const WORKGROUP: u32 = 64u;
// The most workgroups of a dispatch along one axis (`MAX_GROUPS_PER_DIM` in Rust).
const MAX_GROUPS: u32 = 65535u;

// Kernels dispatch a 2D grid of 1D workgroups so that more than 65535 · 64 particles fit.
fn thread_index(gid: vec3<u32>, groups: vec3<u32>) -> u32 {
    return gid.x + gid.y * groups.x * WORKGROUP;
}

// Which colour one XPBD dispatch projects (one uniform per colour): 0..24 the link colours of
// `xpbd_project`, 24..32 the cell colours of `xpbd_volume` (cell colour = colour − 24).
struct XpbdSweep {
    colour: u32,                   // 0..32
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// XPBD's multipliers per particle: its 12 links' (the even slots), then that of the cell whose
// minimum corner it is (`MULTIPLIERS` in `src/cpu/xpbd.rs`).
const XPBD_LINKS: u32 = 12u;
const XPBD_MULTIPLIERS: u32 = 13u;
// The link colours: the sweep uniforms before the cell colours (`XPBD_LINK_COLOURS` in
// `src/gpu/step.rs`).
const XPBD_LINK_COLOURS: u32 = 24u;

// Which stage one `cg_reduce` dispatch finishes (one uniform per stage): 0 the setup, 1 p·Ap,
// 2 r·r.
struct CgReduction {
    stage: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// Implicit Euler's conjugate-gradient scalars (one per engine; see `cg_reduce.wgsl`).
struct CgScalars {
    rr: f32,          // r·z now (z = D⁻¹·r, the Jacobi-preconditioned residual; `jacobi`)
    rr0: f32,         // r·z at the start of the step
    pap: f32,         // p·Ap
    alpha: f32,
    beta: f32,
    done: u32,        // 1 once rr <= tolerance²·rr0 (or nothing to solve)
    iterations: u32,  // CG iterations that changed the solution this step
    _pad: u32,
}

// A link's unit direction u from xᵢ towards xⱼ (e = xⱼ − xᵢ) and its geometric factor
// g = max(0, 1 − L0/L) for `implicit_link`; w < 0 for a zero-length link, which is skipped.
fn implicit_axis(e: vec3<f32>, rest: f32) -> vec4<f32> {
    let len = sqrt(e.x * e.x + e.y * e.y + e.z * e.z);
    if len == 0.0 {
        return vec4(0.0, 0.0, 0.0, -1.0);
    }
    return vec4(e * (1.0 / len), max(0.0, 1.0 - rest / len));
}

// Implicit Euler's matrix applied to one link's share: dt·c·(u·d)u + dt²·k·((u·d)u + g·(d − (u·d)u))
// with d the difference of the two ends' vectors and g = max(0, 1 − L0/L) (the geometric
// stiffness, dropped for compressed links so the matrix stays positive definite).
fn implicit_link(d: vec3<f32>, u: vec3<f32>, g: f32, k: f32, c: f32, dt: f32) -> vec3<f32> {
    let ud = u.x * d.x + u.y * d.y + u.z * d.z;
    let along = ud * u;
    return (dt * c) * along + (dt * dt * k) * (along + g * (d - along));
}
