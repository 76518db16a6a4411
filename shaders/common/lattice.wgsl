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
