//! `BodyDesc::spacing_for` changes only the resolution of an elastic body: the same body at two
//! spacings weighs the same (ρ × its volume) and, hanging from its top face, settles to the
//! same sag within a few percent. Before physical materials a finer spacing with the same
//! spring constants was a stiffer, lighter object (k per link fixed, mass per particle fixed).

use glam::Vec3;
use springcut::{Backend, BodyDesc, Face, Integrator, Material, Pin, Resolution, Scene, Simulation};

/// A 0.1 × 0.3 × 0.1 m bar of the `very-soft` preset (E = 25 kPa, ρ = 1000) hanging from its top
/// face at spacing `p`.
fn hanging_bar(p: f32) -> BodyDesc {
    BodyDesc::cuboid([0.1, 0.3, 0.1], p)
        .unwrap()
        .with_material(Material::very_soft())
        .with_origin(Vec3::new(1.0, 1.0, 1.0))
        .with_pin(Pin::Face(Face::MaxY))
}

/// Total mass in kg, summed particle by particle.
fn total_mass(body: &BodyDesc) -> f64 {
    let l = body.lattice().unwrap();
    (0..l.len()).map(|i| body.particle_mass_at(&l, i) as f64).sum()
}

/// The mass-weighted drop of the bar's centroid once it has settled, in metres.
fn settled_sag(body: &BodyDesc) -> f64 {
    let mut scene = Scene::new(body.clone());
    scene.room.max = Vec3::splat(3.0);
    // Air drag settles it sooner and changes nothing at rest.
    scene.forces.drag = 30.0;
    scene.sim.integrator = Integrator::SymplecticEuler;
    let mut sim = Simulation::new(&scene, Backend::Cpu).unwrap();
    let l = body.lattice().unwrap();
    let drop = |sim: &Simulation| {
        let x = sim.positions().unwrap();
        let (mut sum, mut mass) = (0.0, 0.0);
        for (i, x) in x.iter().enumerate() {
            let m = body.particle_mass_at(&l, i) as f64;
            sum += m * (body.rest_position(&l, i).y - x.y) as f64;
            mass += m;
        }
        sum / mass
    };
    let dt = sim.sim_params().dt as f64;
    let steps = |seconds: f64| (seconds / dt).ceil() as u64;
    sim.step(steps(1.5)).unwrap();
    let before = drop(&sim);
    sim.step(steps(0.5)).unwrap();
    let after = drop(&sim);
    assert!((after - before).abs() < 1e-3 * after.abs(), "not settled: {before} then {after} m");
    after
}

#[test]
fn the_same_elastic_body_at_two_spacings_weighs_and_sags_the_same() {
    let (coarse, fine) = (hanging_bar(0.05), hanging_bar(0.025));
    let volume = 0.1 * 0.3 * 0.1;
    for body in [&coarse, &fine] {
        let m = total_mass(body);
        assert!(
            (m - 1000.0 * volume).abs() < 1e-4 * m,
            "p = {}: {m} kg, not ρV = {} kg",
            body.spacing,
            1000.0 * volume
        );
    }
    let (a, b) = (settled_sag(&coarse), settled_sag(&fine));
    println!("centroid sag: p = 0.05 m {a:.4e} m, p = 0.025 m {b:.4e} m");
    // The order of magnitude of a hanging bar's centroid drop ρgL²/(3E) = 1.2 mm, so neither is
    // trivially zero.
    assert!(a > 5e-4 && b > 5e-4, "{a} {b}");
    assert!((a - b).abs() < 0.05 * b, "sag at p: {a} m, at p/2: {b} m");
}

/// `spacing_for` picks the spacing; the body it resolves is the same body: same mass.
#[test]
fn spacing_for_keeps_an_elastic_bodys_mass() {
    let body = hanging_bar(0.05);
    let p = body.spacing_for(&Resolution { min_piece: Some(0.05), ..Resolution::within(10_000) }).unwrap();
    assert!(p < 0.05, "{p}");
    let resolved = BodyDesc { spacing: p, ..body.clone() };
    let (m, n) = (total_mass(&body), total_mass(&resolved));
    assert!((m - n).abs() < 1e-4 * m, "{m} kg at 0.05 m, {n} kg at {p} m");
}
