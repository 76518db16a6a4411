//! WGSL sources. WGSL has no `#include`, so each kernel is compiled as the shared prelude
//! (`shaders/common/*.wgsl`) followed by its own file: `kernel!` puts them together. The
//! compute kernels are declared, source and bindings, in `src/gpu/kernels/mod.rs`; the render
//! shaders here, their pipelines and bindings in `src/render/pipelines.rs`. The tests compare
//! the prelude's structs with their Rust mirrors.

/// One shader: its name (a compute kernel's entry point, and its file name) and full source.
#[derive(Debug, Clone, Copy)]
pub(crate) struct KernelSource {
    /// Entry point and file stem.
    pub(crate) name: &'static str,
    /// Prelude plus the kernel's own file.
    pub(crate) source: &'static str,
}

/// `kernel!("name")`: the prelude, then `shaders/name.wgsl`; `kernel!("name", "extra")` also
/// puts `shaders/common/extra.wgsl` between them.
macro_rules! kernel {
    ($name:literal $(, $common:literal)*) => {
        $crate::shaders::KernelSource {
            name: $name,
            source: concat!(
                include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/common/params.wgsl")),
                "\n",
                include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/common/lattice.wgsl")),
                "\n",
                $(include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/common/", $common, ".wgsl")), "\n",)*
                include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/", $name, ".wgsl")),
            ),
        }
    };
}
pub(crate) use kernel;

/// `shaders/render_particles.wgsl` (entry points `vs_particle`, `fs_particle`, `vs_spring`,
/// `fs_spring`), after the prelude and `shaders/common/frame.wgsl`.
pub(crate) const RENDER_PARTICLES: KernelSource = kernel!("render_particles", "frame", "colours");
/// `shaders/render_lines.wgsl` (entry points `vs_line`, `fs_line`).
pub(crate) const RENDER_LINES: KernelSource = kernel!("render_lines", "frame");
/// `shaders/surface_positions.wgsl` (compute entry point `surface_positions`): the surfaces'
/// points before they are drawn.
pub(crate) const SURFACE_POSITIONS: KernelSource = kernel!("surface_positions", "surface");
/// `shaders/surface_normals.wgsl` (compute entry point `surface_normals`): the placed points'
/// normals over their fans (`surface::shading`).
pub(crate) const SURFACE_NORMALS: KernelSource = kernel!("surface_normals", "surface");
/// `shaders/render_surface.wgsl` (entry points `vs_surface`, `fs_surface`).
pub(crate) const RENDER_SURFACE: KernelSource = kernel!("render_surface", "frame", "colours", "surface");

/// Only the shared prelude (the structs the Rust mirrors are checked against).
#[cfg(test)]
pub(crate) const PRELUDE: &str =
    concat!(include_str!("../shaders/common/params.wgsl"), "\n", include_str!("../shaders/common/lattice.wgsl"),);

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::uniforms::*;

    pub(crate) fn parse(source: &str) -> naga::Module {
        naga::front::wgsl::parse_str(source).unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)))
    }

    /// The module of `shader`, validated, and naga's analysis of it (which entry point uses
    /// which global).
    pub(crate) fn validated(shader: KernelSource) -> (naga::Module, naga::valid::ModuleInfo) {
        let module = parse(shader.source);
        let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}: {}", shader.name, e.emit_to_string(shader.source)));
        (module, info)
    }

    #[test]
    fn render_shaders_parse_and_validate() {
        let cases: [(KernelSource, &[&str]); 5] = [
            (RENDER_PARTICLES, &["vs_particle", "fs_particle", "vs_spring", "fs_spring"]),
            (RENDER_LINES, &["vs_line", "fs_line"]),
            (RENDER_SURFACE, &["vs_surface", "fs_surface"]),
            (SURFACE_POSITIONS, &["surface_positions"]),
            (SURFACE_NORMALS, &["surface_normals"]),
        ];
        for (k, entries) in cases {
            let (module, _) = validated(k);
            for e in entries {
                assert!(module.entry_points.iter().any(|p| p.name == *e), "{} lacks {e}", k.name);
            }
        }
    }

    /// The bound globals of `module` (`what`, for messages), by binding: each one's binding,
    /// name and access. Every one must be in group 0.
    pub(crate) fn bound_globals<'m>(
        module: &'m naga::Module,
        what: &str,
    ) -> Vec<(u32, &'m str, crate::gpu::kernels::Access)> {
        use crate::gpu::kernels::Access;
        let mut globals: Vec<(u32, &str, Access)> = module
            .global_variables
            .iter()
            .filter_map(|(_, g)| {
                let binding = g.binding.as_ref()?;
                let name = g.name.as_deref().expect("a named binding");
                assert_eq!(binding.group, 0, "{what}: {name} is not in group 0");
                let access = match g.space {
                    naga::AddressSpace::Uniform => Access::Uniform,
                    naga::AddressSpace::Storage { access } if access.contains(naga::StorageAccess::STORE) => {
                        Access::ReadWrite
                    }
                    naga::AddressSpace::Storage { .. } => Access::Read,
                    other => panic!("{what}: {name} in {other:?}"),
                };
                Some((binding.binding, name, access))
            })
            .collect();
        globals.sort_by_key(|&(binding, _, _)| binding);
        globals
    }

    /// Each member's (name, offset) and the size of the struct `name` in `source`, from naga's
    /// layouter.
    pub(crate) fn wgsl_layout_in(source: &str, name: &str) -> (Vec<(String, u32)>, u32) {
        let module = parse(source);
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        let (handle, ty) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some(name)).expect(name);
        let naga::TypeInner::Struct { members, span } = &ty.inner else { panic!("{name} is not a struct") };
        assert_eq!(layouter[handle].size, *span);
        let fields = members.iter().map(|m| (m.name.clone().expect("a named member"), m.offset)).collect();
        (fields, *span)
    }

    /// [`wgsl_layout_in`] of the prelude.
    fn wgsl_layout(name: &str) -> (Vec<(String, u32)>, u32) {
        wgsl_layout_in(PRELUDE, name)
    }

    /// `rust_layout!(Type { a, b, c })`: each field's (name, offset) and the size of a Rust
    /// mirror, in the order given. The list must name every field (a struct pattern without
    /// `..` checks it), so a field added on one side only fails the comparison.
    macro_rules! rust_layout {
        ($t:ident { $($field:ident),* $(,)? }) => {{
            let _every_field = |v: $t| {
                let $t { $($field: _),* } = v;
            };
            let fields: Vec<(String, u32)> =
                vec![$((stringify!($field).to_string(), std::mem::offset_of!($t, $field) as u32)),*];
            (fields, std::mem::size_of::<$t>() as u32)
        }};
    }
    pub(crate) use rust_layout;

    #[test]
    fn params_mirror_matches_wgsl() {
        let rust = rust_layout!(KernelParams {
            particle_count,
            body_count,
            volume_on,
            _pad1,
            gravity,
            dt,
            wind,
            drag,
            room_min,
            wall_restitution,
            room_max,
            wall_friction,
            integrator,
            external_force_count,
            iterations,
            _pad2,
            speed_limit,
            tolerance,
            sleep_speed,
            sleep_steps,
            inverse_cell_size,
            contact_distance,
            contact_restitution,
            contact_friction,
            grid_table_size,
            contacts_on,
            _pad3,
            _pad4,
            bodies,
        });
        assert_eq!(rust, wgsl_layout("KernelParams"));
        let rust = rust_layout!(BodyParams {
            dims,
            base,
            rest,
            inverse_mass,
            stiffness,
            volume_stiffness,
            damping,
            volume_damping,
            slot_offsets,
            collision_radius,
            weighted,
            first_segment,
            _pad2,
        });
        assert_eq!(rust, wgsl_layout("BodyParams"));
        let rust = rust_layout!(SegmentRecord { offsets, start, first });
        assert_eq!(rust, wgsl_layout("Segment"));
        let rust = rust_layout!(ContactStats { pairs, max_penetration, responders, _pad });
        assert_eq!(rust, wgsl_layout("ContactStats"));
        let rust = rust_layout!(IndirectDispatch { x, y, z, _pad });
        assert_eq!(rust, wgsl_layout("IndirectDispatch"));
    }

    #[test]
    fn contact_grid_constants_match_rust() {
        let module = parse(crate::gpu::kernels::Kernel::CollideParticles.source().source);
        let value = |name: &str| {
            let (_, c) = module.constants.iter().find(|(_, c)| c.name.as_deref() == Some(name)).expect(name);
            module.global_expressions[c.init].clone()
        };
        let u32_of = |name: &str| match value(name) {
            naga::Expression::Literal(naga::Literal::U32(v)) => v,
            other => panic!("{name}: {other:?}"),
        };
        assert_eq!(u32_of("SCAN_BLOCK"), crate::gpu::step::SCAN_BLOCK);
        assert_eq!(u32_of("ROW_RUN"), crate::cpu::ROW_RUN);
        assert_eq!(u32_of("MAX_GROUPS"), crate::gpu::kernels::MAX_GROUPS_PER_DIM);
        assert_eq!(u32_of("AXIS_LINKS"), crate::cpu::AXIS_LINKS);
        match value("CONTACT_CORRECTION") {
            naga::Expression::Literal(naga::Literal::F32(v)) => assert_eq!(v, crate::cpu::CONTACT_CORRECTION),
            other => panic!("CONTACT_CORRECTION: {other:?}"),
        }
        match value("CONTACT_PUSH_SPEED") {
            naga::Expression::Literal(naga::Literal::F32(v)) => assert_eq!(v, crate::cpu::CONTACT_PUSH_SPEED),
            other => panic!("CONTACT_PUSH_SPEED: {other:?}"),
        }
    }

    #[test]
    fn xpbd_constants_match_rust() {
        let module = parse(crate::gpu::kernels::Kernel::XpbdVolume.source().source);
        let u32_of = |name: &str| {
            let (_, c) = module.constants.iter().find(|(_, c)| c.name.as_deref() == Some(name)).expect(name);
            match module.global_expressions[c.init] {
                naga::Expression::Literal(naga::Literal::U32(v)) => v,
                ref other => panic!("{name}: {other:?}"),
            }
        };
        assert_eq!(u32_of("XPBD_LINKS") as usize, crate::cpu::XPBD_LINKS);
        assert_eq!(u32_of("XPBD_MULTIPLIERS") as usize, crate::cpu::XPBD_MULTIPLIERS);
        assert_eq!(u32_of("XPBD_LINK_COLOURS") as usize, crate::gpu::step::XPBD_LINK_COLOURS);
        assert_eq!(crate::gpu::step::XPBD_LINK_COLOURS, crate::cpu::XPBD_COLOURS as usize);
        assert_eq!(crate::gpu::step::XPBD_CELL_COLOURS, crate::cpu::XPBD_CELL_COLOURS as usize);
    }

    #[test]
    fn status_mirror_matches_wgsl() {
        let rust = rust_layout!(StepStatus { clock, first_bad_step, bad_kind, asleep, last_moved });
        assert_eq!(rust, wgsl_layout("StepStatus"));
        assert_eq!(rust, wgsl_layout("StepStatusView"));
    }

    #[test]
    fn state_record_mirrors_match_wgsl() {
        assert_eq!(rust_layout!(ParticleRecord { x, bits }), wgsl_layout("ParticleRecord"));
        assert_eq!(rust_layout!(MotionRecord { v, reach }), wgsl_layout("MotionRecord"));
        assert_eq!(rust_layout!(ForceRecord { a, label }), wgsl_layout("ForceRecord"));
        // 48 bytes per particle: three 16-byte records.
        let size = |name| wgsl_layout(name).1;
        assert_eq!(size("ParticleRecord") + size("MotionRecord") + size("ForceRecord"), 48);
        let module = parse(PRELUDE);
        let flag = |name: &str| {
            let (_, c) = module.constants.iter().find(|(_, c)| c.name.as_deref() == Some(name)).expect(name);
            match module.global_expressions[c.init] {
                naga::Expression::Literal(naga::Literal::U32(v)) => v,
                ref other => panic!("{name}: {other:?}"),
            }
        };
        use crate::state::flags;
        assert_eq!(flag("FLAG_ACTIVE"), crate::uniforms::topology_word(0, flags::ACTIVE, false));
        assert_eq!(flag("FLAG_SELECTED"), crate::uniforms::topology_word(0, flags::SELECTED, false));
        assert_eq!(flag("FLAG_PINNED"), crate::uniforms::topology_word(0, 0, true));
        assert_eq!(flag("MASK_BITS"), crate::lattice::FULL_MASK);
        assert_eq!(flag("BODY_SHIFT"), crate::uniforms::FLAG_SHIFT + flags::BODY_SHIFT);
        assert_eq!(flag("MAX_BODIES") as usize, crate::params::MAX_BODIES);
        // The body index fills the word's top bits, so `body_of` is below MAX_BODIES.
        assert_eq!(1u64 << (32 - flag("BODY_SHIFT")), crate::params::MAX_BODIES as u64);
    }

    #[test]
    fn cut_mirrors_match_wgsl() {
        let rust = rust_layout!(CutParams {
            origin,
            length,
            edge,
            depth,
            along,
            _pad0,
            normal,
            tolerance,
            box_min,
            _pad1,
            box_max,
            _pad2,
            culling,
            _pad3,
            _pad4,
            _pad5,
        });
        assert_eq!(rust, wgsl_layout("CutParams"));
        let rust = rust_layout!(CutStats { particles_tested, links_tested, links_cut, labels_changed });
        assert_eq!(rust, wgsl_layout("CutStats"));
    }

    #[test]
    fn pick_mirrors_match_wgsl() {
        assert_eq!(rust_layout!(PickParams { origin, radius, direction, _pad0 }), wgsl_layout("PickParams"));
    }

    #[test]
    fn cg_mirrors_match_wgsl() {
        let rust = rust_layout!(CgScalars { rr, rr0, pap, alpha, beta, done, iterations, _pad });
        assert_eq!(rust, wgsl_layout("CgScalars"));
        assert_eq!(rust_layout!(CgReduction { stage, _pad0, _pad1, _pad2 }), wgsl_layout("CgReduction"));
    }

    #[test]
    fn xpbd_sweep_mirror_matches_wgsl() {
        assert_eq!(rust_layout!(XpbdSweep { colour, _pad0, _pad1, _pad2 }), wgsl_layout("XpbdSweep"));
    }

    #[test]
    fn external_force_mirror_matches_wgsl() {
        let rust = rust_layout!(ExternalForce { force, index, anchor, stiffness });
        assert_eq!(rust, wgsl_layout("ExternalForce"));
    }

    /// Evaluates a constant `vec3<i32>` expression of the prelude.
    fn ivec3(module: &naga::Module, e: naga::Handle<naga::Expression>) -> [i32; 3] {
        let naga::Expression::Compose { components, .. } = &module.global_expressions[e] else {
            panic!("not a vector constructor: {:?}", module.global_expressions[e])
        };
        let lit = |h: &naga::Handle<naga::Expression>| match module.global_expressions[*h] {
            naga::Expression::Literal(naga::Literal::I32(v)) => v,
            naga::Expression::Literal(naga::Literal::AbstractInt(v)) => v as i32,
            ref other => panic!("not an integer literal: {other:?}"),
        };
        [lit(&components[0]), lit(&components[1]), lit(&components[2])]
    }

    #[test]
    fn wgsl_slot_table_matches_rust() {
        let module = parse(PRELUDE);
        let (_, offsets) = module.constants.iter().find(|(_, c)| c.name.as_deref() == Some("OFFSETS")).unwrap();
        let naga::Expression::Compose { components, .. } = &module.global_expressions[offsets.init] else {
            panic!("OFFSETS is not an array constructor")
        };
        let wgsl: Vec<[i32; 3]> = components.iter().map(|&c| ivec3(&module, c)).collect();
        assert_eq!(wgsl, crate::lattice::OFFSETS.to_vec());
    }
}
