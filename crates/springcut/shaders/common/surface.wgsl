// A drawn surface point as `surface_positions.wgsl` writes it for the normals pass and the
// surface shader.

struct SurfacePoint {
    x: vec3<f32>,
    // Bits 0..11: its piece label modulo 4096 (all `piece_colour` uses); CUT_FACE_POINT: on a
    // cut face; ACTIVE_POINT: its heaviest particle is not removed.
    word: u32,
}

const CUT_FACE_POINT: u32 = 0x40000000u;
const ACTIVE_POINT: u32 = 0x80000000u;
