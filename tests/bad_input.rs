//! Every way a user can get a scene wrong returns an error naming the field, never a panic.

mod common;

use springcut::{Backend, BodyDesc, Error, Scene, Simulation};

const GOOD: &str = r#"
[room]
min = [0, 0, 0]
max = [4, 4, 4]
restitution = 0.5
friction = 0.0

[forces]
gravity = [0, -9.81, 0]
drag = 0.05

[sim]
dt = 5e-4
integrator = "seed-verlet"

[[body]]
size = [0.9, 0.9, 0.9]
spacing = 0.1
origin = [1.55, 0.5, 1.55]
"#;

/// The good scene with one line replaced (`from` must occur once).
fn with(from: &str, to: &str) -> String {
    assert_eq!(GOOD.matches(from).count(), 1, "{from}");
    GOOD.replace(from, to)
}

fn invalid_field(text: &str) -> (String, String) {
    match Scene::from_toml_str(text) {
        Err(Error::InvalidField { field, message }) => (field, message),
        other => panic!("expected InvalidField, got {other:?}"),
    }
}

fn toml_error(text: &str) -> String {
    match Scene::from_toml_str(text) {
        Err(e @ Error::Toml(_)) => e.to_string(),
        other => panic!("expected a TOML error, got {other:?}"),
    }
}

#[test]
fn the_good_scene_loads() {
    let scene = Scene::from_toml_str(GOOD).unwrap();
    assert_eq!(scene.body().particle_count().unwrap(), 1000);
}

#[test]
fn size_that_is_not_a_multiple_of_the_spacing_names_the_nearest_sizes() {
    let (field, message) = invalid_field(&with("size = [0.9, 0.9, 0.9]", "size = [0.9, 0.95, 0.9]"));
    assert_eq!(field, "body[0].size.y");
    assert!(message.contains("0.900000") && message.contains("1.000000"), "{message}");
}

#[test]
fn impossible_spacings_are_rejected() {
    for bad in ["0.0", "-0.1", "nan", "inf"] {
        let (field, _) = invalid_field(&with("spacing = 0.1", &format!("spacing = {bad}")));
        assert_eq!(field, "body[0].spacing", "spacing = {bad}");
    }
}

#[test]
fn unknown_fields_are_named_with_their_line() {
    let e = toml_error(&with("drag = 0.05", "drag = 0.05\ndarg = 1.0"));
    assert!(e.contains("darg") && e.contains("line 11"), "{e}");
}

#[test]
fn wrong_types_are_named_with_their_line() {
    let e = toml_error(&with("spacing = 0.1", "spacing = \"fine\""));
    assert!(e.contains("spacing") && e.contains("line 18"), "{e}");
}

#[test]
fn unknown_integrator_lists_the_known_ones() {
    let e = toml_error(&with("integrator = \"seed-verlet\"", "integrator = \"rk4\""));
    assert!(e.contains("rk4") && e.contains("seed-verlet") && e.contains("symplectic-euler"), "{e}");
}

#[test]
fn room_and_force_values_are_checked() {
    for (from, to, expected) in [
        ("max = [4, 4, 4]", "max = [4, 0, 4]", "room.max.y"),
        ("restitution = 0.5", "restitution = 1.5", "room.restitution"),
        ("friction = 0.0", "friction = -1.0", "room.friction"),
        ("drag = 0.05", "drag = -0.05", "forces.drag"),
        ("gravity = [0, -9.81, 0]", "gravity = [0, nan, 0]", "forces.gravity"),
        ("dt = 5e-4", "dt = 0.0", "sim.dt"),
        ("dt = 5e-4", "dt = inf", "sim.dt"),
        ("dt = 5e-4", "dt = 5e-4\niterations = 0", "sim.iterations"),
        ("dt = 5e-4", "dt = 5e-4\ntolerance = 1.5", "sim.tolerance"),
        ("dt = 5e-4", "dt = 5e-4\ntolerance = 0.0", "sim.tolerance"),
        ("origin = [1.55, 0.5, 1.55]", "origin = [3.55, 0.5, 1.55]", "body[0].origin"),
    ] {
        let (field, message) = invalid_field(&with(from, to));
        assert_eq!(field, expected, "{to}: {message}");
    }
}

#[test]
fn body_values_are_checked() {
    for (to, expected) in [
        ("mass = 0.0", "body[0].mass"),
        ("total_mass = -3.0", "body[0].total_mass"),
        ("mass = 1.0\ntotal_mass = 1000.0", "body[0].total_mass"),
        ("material = \"jelly\"", "body[0].material"),
        ("stiffness = { structural = -1.0, shear = 1.0, bend = 1.0 }", "body[0].stiffness.structural"),
        ("damping = nan", "body[0].damping"),
        ("pinned = [\"roof\"]", "body[0].pinned[0]"),
        ("pinned = [[10, 0, 0]]", "body[0].pinned[0]"),
    ] {
        let (field, message) = invalid_field(&format!("{GOOD}{to}\n"));
        assert_eq!(field, expected, "{to}: {message}");
    }
}

#[test]
fn scenes_without_a_body_or_with_clashing_bodies_are_explained() {
    let none = GOOD.split("[[body]]").next().unwrap();
    assert_eq!(invalid_field(none).0, "body");
    // A second body is welcome, but a bad one is named by its index...
    let bad = format!("{GOOD}\n[[body]]\nsize = [0.2, 0.2, 0.2]\nspacing = -0.1\norigin = [0.1, 0.1, 0.1]\n");
    assert!(invalid_field(&bad).0.starts_with("body[1]"), "{:?}", invalid_field(&bad));
    // ...and one in the space of the first is refused.
    let inside = format!("{GOOD}\n[[body]]\nsize = [0.2, 0.2, 0.2]\nspacing = 0.1\norigin = [1.6, 0.6, 1.6]\n");
    let (field, message) = invalid_field(&inside);
    assert_eq!(field, "body[1].origin");
    assert!(message.contains("body[0]") && message.contains("apart"), "{message}");
    let apart = format!("{GOOD}\n[[body]]\nsize = [0.2, 0.2, 0.2]\nspacing = 0.1\norigin = [0.2, 0.2, 0.2]\n");
    assert_eq!(Scene::from_toml_str(&apart).unwrap().bodies.len(), 2);
}

#[test]
fn collision_radius_must_be_positive_and_fit_the_room_and_the_lattice() {
    for (radius, hint) in [("0.0", "positive"), ("-0.05", "positive"), ("nan", "positive"), ("3.0", "room")] {
        let text = format!("{GOOD}\n[collision]\nradius = {radius}\n");
        let (field, message) = invalid_field(&text);
        assert_eq!(field, "collision.radius", "{radius}: {message}");
        assert!(message.contains(hint), "{radius}: {message}");
    }
    // Over √3/2 of the spacing the spheres of an intact lattice overlap across its diagonals.
    let (field, message) = invalid_field(&format!("{GOOD}\n[collision]\nradius = 0.09\n"));
    assert_eq!(field, "collision.radius");
    assert!(message.contains("body[0]") && message.contains("0.0866"), "{message}");
    let ok = Scene::from_toml_str(&format!("{GOOD}\n[collision]\nradius = 0.06\nrestitution = 0.5\n")).unwrap();
    assert_eq!(ok.collision.radius, Some(0.06));
    let (field, _) = invalid_field(&format!("{GOOD}\n[collision]\nrestitution = 1.5\n"));
    assert_eq!(field, "collision.restitution");
    let (field, _) = invalid_field(&format!("{GOOD}\n[collision]\nfriction = -1\n"));
    assert_eq!(field, "collision.friction");
    assert!(toml_error(&format!("{GOOD}\n[collision]\nradious = 0.05\n")).contains("radious"));
}

#[test]
fn missing_scene_file_is_an_io_error_with_the_path() {
    let e = Scene::from_file("no/such/scene.toml").unwrap_err();
    assert!(matches!(e, Error::Io { .. }) && e.to_string().contains("no/such/scene.toml"), "{e}");
}

#[test]
fn lattice_too_large_for_the_host_is_refused_before_allocating() {
    // 1001³ ≈ 1e9 particles: needs ~100 GiB.
    let body = BodyDesc::cuboid([100.0; 3], 0.1).unwrap();
    let mut scene = Scene::new(body);
    scene.room.max = glam::Vec3::splat(200.0);
    match Simulation::new(&scene, Backend::Cpu) {
        Err(Error::TooLarge { particles, message }) => {
            assert_eq!(particles, 1001u64.pow(3));
            assert!(message.contains("spacing"), "{message}");
        }
        Err(e) => panic!("expected TooLarge, got {e}"),
        Ok(_) => panic!("a billion particles were accepted"),
    }
}

#[test]
fn lattice_too_large_for_the_device_is_refused() {
    let Some(ctx) = common::gpu() else { return };
    // Ask the same adapter for a device whose storage buffers hold at most 1 MiB.
    let adapter = ctx.info.clone();
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    let adapter = adapters.into_iter().find(|a| a.get_info() == adapter).expect("adapter still there");
    let limits = wgpu::Limits { max_storage_buffer_binding_size: 1 << 20, ..wgpu::Limits::downlevel_defaults() };
    let (device, queue) = pollster::block_on(
        adapter.request_device(&wgpu::DeviceDescriptor { required_limits: limits, ..Default::default() }),
    )
    .unwrap();
    // 50³ particles × 16 bytes = 2 MB.
    let body = BodyDesc::cuboid([4.9; 3], 0.1).unwrap();
    let mut scene = Scene::new(body);
    scene.room.max = glam::Vec3::splat(5.0);
    match Simulation::with_device(&scene, device, queue, ctx.info) {
        Err(Error::TooLarge { particles, message }) => {
            assert_eq!(particles, 125_000);
            assert!(message.contains("65536 particles at most"), "{message}");
        }
        Err(e) => panic!("expected TooLarge, got {e}"),
        Ok(_) => panic!("accepted a lattice over the device limit"),
    }
}

#[test]
fn external_force_on_a_missing_particle_or_non_finite_is_an_error() {
    let mut sim = Simulation::new(&Scene::from_toml_str(GOOD).unwrap(), Backend::Cpu).unwrap();
    assert!(matches!(
        sim.set_external_force(1000, glam::Vec3::X),
        Err(Error::NoSuchParticle { index: 1000, count: 1000 })
    ));
    assert!(matches!(sim.set_external_force(0, glam::Vec3::NAN), Err(Error::InvalidField { .. })));
    assert!(matches!(sim.set_positions(&[glam::Vec3::ZERO; 3]), Err(Error::InvalidField { .. })));
}
