//! The overlay drawn over the bodies: the room's wireframe, a blade's outline, edge, direction
//! arrow and translucent body, and the marked polyline of a blade being placed, as line and
//! triangle vertices.

use glam::Vec3;

use super::View;
use super::pipelines::LineVertex;
use super::uploads::buffer_of;
use crate::scene::Room;

/// A vertex buffer of `v` (one zeroed vertex where there are none).
pub(super) fn vertex_buffer(device: &wgpu::Device, v: &[LineVertex]) -> wgpu::Buffer {
    buffer_of(device, "overlay", v, 1, wgpu::BufferUsages::VERTEX)
}

/// Room edges and the blade outline, edge and arrow as lines; the blade body as triangles.
pub(super) fn geometry(room: &Room, view: &View) -> (Vec<LineVertex>, Vec<LineVertex>) {
    let mut lines = Vec::new();
    let mut push = |a: Vec3, b: Vec3, colour: [f32; 4]| {
        lines.push(LineVertex { position: a.to_array(), colour });
        lines.push(LineVertex { position: b.to_array(), colour });
    };
    if view.room {
        let (lo, hi) = (room.min, room.max);
        let corner = |i: u32| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        };
        for i in 0..8u32 {
            for bit in [1, 2, 4] {
                if i & bit == 0 {
                    push(corner(i), corner(i | bit), [0.45, 0.5, 0.55, 1.0]);
                }
            }
        }
    }
    let preview = [1.0, 1.0, 0.4, 1.0];
    let mark = 0.03;
    for (n, p) in view.preview.iter().enumerate() {
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            push(*p - axis * mark, *p + axis * mark, preview);
        }
        if let Some(next) = view.preview.get(n + 1) {
            push(*p, *next, preview);
        }
    }
    let mut triangles = Vec::new();
    if let Some(blade) = view.blade {
        let [a, b, b2, a2] = blade.corners();
        let edge = [1.0, 0.35, 0.1, 1.0];
        let body = [1.0, 0.75, 0.3, 1.0];
        push(a, b, edge);
        push(b, b2, body);
        push(b2, a2, body);
        push(a2, a, body);
        // The arrow shows the cutting motion: from the edge's middle along −d.
        let mid = (a + b) / 2.0;
        let tip = mid - blade.direction() * blade.width() * 0.6;
        push(mid, tip, edge);
        let side = (b - a).normalize() * blade.width() * 0.15;
        let back = blade.direction() * blade.width() * 0.2;
        push(tip, tip + back + side, edge);
        push(tip, tip + back - side, edge);
        let fill = [1.0, 0.7, 0.2, 0.25];
        for p in [a, b, b2, a, b2, a2] {
            triangles.push(LineVertex { position: p.to_array(), colour: fill });
        }
    }
    (lines, triangles)
}
