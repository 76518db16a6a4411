//! Every way a user can get a scene wrong returns an error naming the field, never a panic.

use crate::common;

use glam::Vec3;
use springcut::{Backend, Blade, BodyDesc, CutMode, Error, IoOperation, Scene, Simulation};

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
        // Regions (issue 15): one beside the body holds nothing, one inside out is refused.
        ("pinned = [{ min = [0, 0, 0], max = [0.5, 0.5, 0.5] }]", "body[0].pinned[0]"),
        ("pinned = [\"top\", { min = [2, 2, 2], max = [1, 1, 1] }]", "body[0].pinned[1]"),
        ("scale = 2.0", "body[0].scale"),
        ("mesh = \"ball.obj\"", "body[0].mesh"),
    ] {
        let (field, message) = invalid_field(&format!("{GOOD}{to}\n"));
        assert_eq!(field, expected, "{to}: {message}");
    }
}

#[test]
fn physical_and_lattice_forms_together_name_a_field_of_each() {
    for (to, field, lattice) in [
        (
            "youngs_modulus = 1e5\npoisson_ratio = 0.3\ndensity = 1000.0\nmass = 1.0",
            "body[0].density",
            "`mass`/`total_mass`",
        ),
        ("density = 1000.0\ntotal_mass = 5.0", "body[0].density", "`mass`/`total_mass`"),
        (
            "material = \"soft\"\nstiffness = { structural = 1.0, shear = 1.0, bend = 1.0 }",
            "body[0].material",
            "`stiffness`",
        ),
        ("material = \"rigid\"\nmass = 1.0", "body[0].material", "`mass`/`total_mass`"),
        ("viscosity = 10.0\ndamping = 1.0", "body[0].viscosity", "`damping`"),
        (
            "youngs_modulus = 1e5\nstiffness = { structural = 1.0, shear = 1.0, bend = 1.0 }",
            "body[0].youngs_modulus",
            "`stiffness`",
        ),
    ] {
        let (got, message) = invalid_field(&format!("{GOOD}{to}\n"));
        assert_eq!(got, field, "{to}: {message}");
        let physical = field.trim_start_matches("body[0].");
        assert!(
            message.contains(&format!("`{physical}`")) && message.contains(lattice) && message.contains("not both"),
            "{to}: {message}"
        );
    }
}

#[test]
fn a_partial_physical_form_names_the_missing_field() {
    for (to, missing) in [
        ("youngs_modulus = 1e5", "body[0].poisson_ratio"),
        ("youngs_modulus = 1e5\npoisson_ratio = 0.3", "body[0].density"),
        ("poisson_ratio = 0.3\ndensity = 1000.0", "body[0].youngs_modulus"),
        ("viscosity = 5.0", "body[0].youngs_modulus"),
    ] {
        let (field, message) = invalid_field(&format!("{GOOD}{to}\n"));
        assert_eq!(field, missing, "{to}: {message}");
        assert!(message.contains("missing") && message.contains("preset"), "{to}: {message}");
    }
}

#[test]
fn bad_physical_values_name_the_field_and_the_range() {
    for (value, field, range) in [
        ("youngs_modulus = 0.0", "youngs_modulus", "positive"),
        ("youngs_modulus = -1e5", "youngs_modulus", "positive"),
        ("youngs_modulus = nan", "youngs_modulus", "positive"),
        ("youngs_modulus = inf", "youngs_modulus", "positive"),
        ("poisson_ratio = 0.2", "poisson_ratio", "0.25 ..= 0.45"),
        ("poisson_ratio = 0.49", "poisson_ratio", "0.25 ..= 0.45"),
        ("poisson_ratio = -0.5", "poisson_ratio", "0.25 ..= 0.45"),
        ("poisson_ratio = nan", "poisson_ratio", "0.25 ..= 0.45"),
        ("density = 0.0", "density", "positive"),
        ("density = -1000.0", "density", "positive"),
        ("density = inf", "density", "positive"),
        ("viscosity = -1.0", "viscosity", ">= 0"),
        ("viscosity = nan", "viscosity", ">= 0"),
    ] {
        // As an override of a preset and in a complete physical form alike.
        for base in ["material = \"soft\"", "youngs_modulus = 1e5\npoisson_ratio = 0.3\ndensity = 1000.0"] {
            let text = format!("{GOOD}{}\n", merge(base, value));
            let (got, message) = invalid_field(&text);
            assert_eq!(got, format!("body[0].{field}"), "{value}: {message}");
            assert!(message.contains(range), "{value}: {message}");
        }
    }
}

/// `base`'s lines with `value`'s field replaced by (or added as) `value`.
fn merge(base: &str, value: &str) -> String {
    let key = value.split(" =").next().unwrap();
    let mut lines: Vec<String> =
        base.lines().filter(|l| !l.starts_with(&format!("{key} ="))).map(String::from).collect();
    lines.push(value.to_string());
    lines.join("\n")
}

#[test]
fn each_material_form_loads_as_written() {
    use springcut::{Mass, Material};
    let body = |extra: &str| Scene::from_toml_str(&format!("{GOOD}{extra}\n")).unwrap().body().clone();
    // Nothing: the `soft` preset, masses from its density.
    let none = body("");
    assert_eq!((none.material, none.mass), (Material::soft(), Mass::FromDensity));
    // A preset with overrides: the preset's other values stay.
    let silicone = body("material = \"silicone\"\nyoungs_modulus = 2e6");
    let (e, preset) = (*silicone.material.as_elastic().unwrap(), *Material::silicone().as_elastic().unwrap());
    assert_eq!(e.youngs_modulus, 2e6);
    assert_eq!((e.poisson_ratio, e.density, e.viscosity), (preset.poisson_ratio, preset.density, preset.viscosity));
    // The physical form alone; viscosity defaults to 0.
    let physical = body("youngs_modulus = 3e5\npoisson_ratio = 0.4\ndensity = 950.0");
    assert_eq!(physical.material, Material::elastic(3e5, 0.4, 950.0));
    assert_eq!(physical.mass, Mass::FromDensity);
    // Any lattice field: the lattice form, the rest at its defaults (the old `soft` springs).
    let lattice = body("mass = 2.0");
    assert_eq!(lattice.mass, Mass::PerParticle(2.0));
    assert!(matches!(lattice.material, Material::Lattice { damping, .. } if damping == 10.0));
    // Unknown presets list the known ones.
    let (_, message) = invalid_field(&format!("{GOOD}material = \"jelly\"\n"));
    for name in Material::PRESETS {
        assert!(message.contains(&format!("\"{name}\"")), "{message}");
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
    assert!(matches!(e, Error::Io { operation: IoOperation::ReadScene, .. }), "{e}");
    assert!(e.to_string().contains("no/such/scene.toml") && e.to_string().contains("check the path"), "{e}");
}

/// A PNG into a directory that does not exist was "cannot read scene file".
#[cfg(feature = "gpu")]
#[test]
fn image_into_a_missing_directory_is_a_write_error_with_the_fix() {
    let image = springcut::render::Image { width: 1, height: 1, rgba: vec![0; 4] };
    let e = image.save_png("no/such/dir/x.png").unwrap_err();
    assert!(matches!(e, Error::Io { operation: IoOperation::WriteImage, .. }), "{e}");
    assert!(e.to_string().contains("create the directory `no/such/dir`"), "{e}");
}

/// Width 1e6 was reported as "D lies on the line AB" and 1e10 as "B equals A": the
/// degeneracy tolerance grew with the width.
#[test]
fn absurd_blade_widths_have_their_own_message_and_big_coordinates_are_no_degeneracy() {
    let (a, b, d) = (Vec3::new(1.4, 1.2, 1.4), Vec3::new(2.6, 1.2, 2.6), Vec3::new(2.0, 2.0, 2.0));
    for width in [1e6, 1e10, f32::MAX] {
        match Blade::new(a, b, d, width) {
            Err(Error::InvalidField { field, message }) => {
                assert_eq!(field, "blade.width");
                assert!(message.contains("at most"), "{message}");
            }
            other => panic!("width {width}: {other:?}"),
        }
    }
    assert!(Blade::new(a, b, d, Blade::MAX_WIDTH).is_ok());
    // The tolerance follows the coordinates' own rounding: 1 km out, a 1 cm edge with D 1 cm
    // off it is a blade (150 f32 steps long); at the origin, so is a 0.1 µm one (it used to be
    // "B equals A"). Coincident points are not.
    let far = Vec3::splat(1000.0);
    assert!(Blade::new(far, far + Vec3::X * 1e-2, far + Vec3::Y * 1e-2, 0.1).is_ok());
    assert!(Blade::new(Vec3::ZERO, Vec3::X * 1e-7, Vec3::Y * 1e-7, 1e-7).is_ok());
    assert!(Blade::new(far, far, far + Vec3::Y, 0.1).is_err());
    assert!(Blade::new(far, far + Vec3::X, far + Vec3::X * 3.0, 0.1).is_err(), "D on the line AB");
}

/// `cut --step 1e8` cut nothing on the demo: the moved blade's f32 coordinates were 8 m apart,
/// so the swept plane missed the body. One step of any length cuts what small steps cut.
#[test]
fn a_blade_step_of_any_length_cuts_what_small_steps_cut() {
    let scene = common::scene("cut-demo.toml");
    let blade = scene.blades[0];
    let mut fine = Simulation::new(&scene, Backend::Cpu).unwrap();
    let (small, _) = springcut::experiment::sweep_blade(&mut fine, &mut blade.clone(), CutMode::Swept, None).unwrap();
    assert_eq!(small.pieces, 2);
    for step in [1e7, 1e8, 1e20] {
        let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
        let mut b = blade;
        b.set_step(step).unwrap();
        let r = sim.advance_blade(&mut b, CutMode::Swept).unwrap();
        assert_eq!(r.links_cut, small.links_cut, "Δs = {step}");
        assert_eq!(r.pieces, 2, "Δs = {step}");
    }
}

/// A 0.65 m sweep in steps of 0.1 m went to 0.7 m: the last step is the rest.
#[test]
fn a_sweep_stops_at_the_distance_asked() {
    let scene = common::scene("cut-demo.toml");
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let mut blade = scene.blades[0];
    blade.set_step(0.1).unwrap();
    let start = blade.a();
    let (_, steps) = springcut::experiment::sweep_blade(&mut sim, &mut blade, CutMode::Swept, Some(0.65)).unwrap();
    assert_eq!(steps, 7);
    let travel = (start - blade.a()).dot(blade.direction());
    assert!((travel - 0.65).abs() < 1e-5, "{travel}");
    assert_eq!(blade.step_length(), 0.1, "the blade keeps its Δs");
}

/// `bench` refused a size only after seconds of measurements; options are checked first.
#[test]
fn bench_options_are_checked_before_anything_is_measured() {
    use springcut_cli::bench::{BenchOptions, run};
    let base = common::scene("cube-drop.toml");
    let field = |options: BenchOptions| {
        let mut lines = 0;
        let e = run(&base, &options, &mut |_| lines += 1).unwrap_err();
        assert_eq!(lines, 0, "measured before refusing: {e}");
        match e {
            Error::InvalidField { field, .. } => field,
            other => panic!("{other:?}"),
        }
    };
    let cpu = || BenchOptions { backends: vec![Backend::Cpu], sizes: vec![4], seconds: 0.01, ..Default::default() };
    assert_eq!(field(BenchOptions { sizes: vec![8, 0], ..cpu() }), "bench.sizes");
    assert_eq!(field(BenchOptions { sizes: vec![8, 100_000], ..cpu() }), "bench.sizes");
    assert_eq!(field(BenchOptions { sizes: vec![], ..cpu() }), "bench.sizes");
    assert_eq!(field(BenchOptions { backends: vec![], ..cpu() }), "bench.backends");
    for seconds in [f64::NAN, 0.0, -1.0, 1e-9, f64::INFINITY] {
        assert_eq!(field(BenchOptions { seconds, ..cpu() }), "bench.seconds", "{seconds}");
    }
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
    let ctx = require_gpu!();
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
