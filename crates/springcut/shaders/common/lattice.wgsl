// The 24 link slots of the lattice; the same table as `OFFSETS` in src/lattice.rs (a test
// compares them). Opposite slots are adjacent: the slot pointing back is k ^ 1.

const SLOTS: u32 = 24u;

const OFFSETS = array<vec3<i32>, 24>(
    vec3(1, 0, 0), vec3(-1, 0, 0), vec3(0, 1, 0), vec3(0, -1, 0), vec3(0, 0, 1), vec3(0, 0, -1),
    vec3(1, 1, 0), vec3(-1, -1, 0), vec3(1, -1, 0), vec3(-1, 1, 0),
    vec3(1, 0, 1), vec3(-1, 0, -1), vec3(1, 0, -1), vec3(-1, 0, 1),
    vec3(0, 1, 1), vec3(0, -1, -1), vec3(0, 1, -1), vec3(0, -1, 1),
    vec3(2, 0, 0), vec3(-2, 0, 0), vec3(0, 2, 0), vec3(0, -2, 0), vec3(0, 0, 2), vec3(0, 0, -2),
);

// 0 structural, 1 shear, 2 bend.
fn slot_family(k: u32) -> u32 {
    return select(select(2u, 1u, k < 18u), 0u, k < 6u);
}

fn lattice_coord(i: u32, dims: vec3<u32>) -> vec3<i32> {
    return vec3<i32>(vec3(i % dims.x, (i / dims.x) % dims.y, i / (dims.x * dims.y)));
}

fn lattice_index(c: vec3<i32>, dims: vec3<u32>) -> u32 {
    let u = vec3<u32>(c);
    return u.x + dims.x * (u.y + dims.y * u.z);
}

fn lattice_contains(c: vec3<i32>, dims: vec3<u32>) -> bool {
    return all(c >= vec3(0)) && all(vec3<u32>(c) < dims);
}

// Infinite or NaN, from the bits: WGSL lets compilers assume NaN never occurs, so `x != x`
// may be folded away.
fn non_finite(v: vec3<f32>) -> bool {
    let e = bitcast<vec3<u32>>(v) & vec3(0x7f800000u);
    return any(e == vec3(0x7f800000u));
}

// OFFSETS[k], computed instead of looked up (a dynamically indexed constant array is copied
// into every invocation's private memory by some compilers).
fn slot_offset(k: u32) -> vec3<i32> {
    let sign = 1 - 2 * i32(k & 1u);
    if k < 6u {
        return vec3<i32>(vec3(k / 2u) == vec3(0u, 1u, 2u)) * sign;
    }
    if k >= 18u {
        return vec3<i32>(vec3((k - 18u) / 2u) == vec3(0u, 1u, 2u)) * (2 * sign);
    }
    let plane = (k - 6u) / 4u;        // 0: xy, 1: xz, 2: yz
    let q = (k - 6u) % 4u;            // (+,+), (−,−), (+,−), (−,+)
    let first = select(-1, 1, q == 0u || q == 2u);
    let second = select(-1, 1, q == 0u || q == 3u);
    let a = select(select(vec3(0, 1, 0), vec3(1, 0, 0), plane < 2u), vec3(0, 1, 0), plane == 2u);
    let b = select(select(vec3(0, 0, 1), vec3(0, 1, 0), plane == 0u), vec3(0, 0, 1), plane == 2u);
    return a * first + b * second;
}

// XPBD link colours: 24, two per direction (even slot 2·(colour / 2)). A link belongs to the
// colour of its parity along the direction's first non-zero axis (of the coordinate divided by
// the step, 1 or 2), so two links of one colour never share a particle.
const XPBD_COLOURS: u32 = 24u;

fn xpbd_colour_of(c: vec3<i32>, k: u32) -> u32 {
    let o = slot_offset(k);
    var axis = 0u;
    if o.x == 0 {
        axis = select(2u, 1u, o.y != 0);
    }
    let step = abs(o[axis]);
    let parity = u32(c[axis] / step) & 1u;
    return k + parity; // k is even
}
