//! The culled cut equals the brute-force cut, link for link, over random blades, deformed
//! lattices and lattices already cut.

use crate::common;

use glam::Vec3;
use proptest::prelude::*;
use springcut::{Backend, Blade, BodyDesc, CutMode, Scene, Simulation};

/// A 7³ cube in mid-air; stepping is never needed, positions are set directly.
fn cube() -> Scene {
    Scene::new(BodyDesc::cuboid([0.6; 3], 0.1).unwrap().with_origin(Vec3::new(1.7, 1.7, 1.7)))
}

const CENTRE: Vec3 = Vec3::new(2.0, 2.0, 2.0);

/// Rest positions moved by a smooth stretch (so link lengths vary, some up to 1.6×) plus
/// per-particle noise.
fn deformed(rest: &[Vec3], stretch: Vec3, noise: &[Vec3]) -> Vec<Vec3> {
    rest.iter()
        .zip(noise)
        .map(|(p, n)| CENTRE + (*p - CENTRE) * (Vec3::ONE + stretch * (*p - CENTRE).x.abs() * 3.0) + *n)
        .collect()
}

fn vec3(range: f32) -> impl Strategy<Value = Vec3> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// A blade whose edge starts near the centre, with any direction, width and last step.
fn blade() -> impl Strategy<Value = (Vec3, Vec3, Vec3, f32, f32)> {
    (vec3(0.4), vec3(1.0), vec3(1.0), 0.02f32..0.5, 0.01f32..0.6)
}

fn make_blade((a, ab, ad, width, step): (Vec3, Vec3, Vec3, f32, f32)) -> Option<Blade> {
    let a = CENTRE + a;
    let mut blade = Blade::new(a, a + ab, a + ad, width).ok()?;
    blade.set_step(step).ok()?;
    blade.step(CutMode::Swept).ok()?; // so the swept region is longer than the blade
    Some(blade)
}

/// Applies each blade to both simulations, culled and brute force; returns the links cut.
fn compare(culled: &mut Simulation, brute: &mut Simulation, blades: &[Blade]) -> u32 {
    let mut total = 0;
    for (n, blade) in blades.iter().enumerate() {
        for mode in [CutMode::Swept, CutMode::Discrete] {
            let c = culled.cut(blade, mode).unwrap();
            let b = brute.cut_brute_force(blade, mode).unwrap();
            assert_eq!(c.links_cut, b.links_cut, "blade {n} {mode:?}: {blade:?}");
            assert_eq!(culled.alive_masks(), brute.alive_masks(), "blade {n} {mode:?}: {blade:?}");
            assert!(c.particles_tested <= b.particles_tested);
            total += c.links_cut;
        }
    }
    total
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn culled_cut_equals_brute_force_on_the_cpu(
        stretch in vec3(0.2),
        noise in proptest::collection::vec(vec3(0.03), 343),
        blades in proptest::collection::vec(blade(), 1..5),
    ) {
        let scene = cube();
        let mut culled = Simulation::new(&scene, Backend::Cpu).unwrap();
        let mut brute = Simulation::new(&scene, Backend::Cpu).unwrap();
        let p = deformed(&culled.positions().unwrap(), stretch, &noise);
        culled.set_positions(&p).unwrap();
        brute.set_positions(&p).unwrap();
        let blades: Vec<Blade> = blades.into_iter().filter_map(make_blade).collect();
        compare(&mut culled, &mut brute, &blades);
    }
}

/// A small deterministic generator for the GPU cases (no proptest shrinking across devices).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }
    fn vec(&mut self, r: f32) -> Vec3 {
        Vec3::new(self.next(), self.next(), self.next()) * r
    }
}

#[test]
fn culled_cut_equals_brute_force_on_the_gpu() {
    let (Some(a), Some(b)) = (common::gpu(), common::gpu()) else { return };
    let scene = cube();
    let mut culled = Simulation::builder().context(a).build(&scene).unwrap();
    let mut brute = Simulation::builder().context(b).build(&scene).unwrap();
    let rest = culled.positions().unwrap();
    let mut rng = Lcg(7);
    let mut total = 0;
    for _ in 0..8 {
        let noise: Vec<Vec3> = (0..rest.len()).map(|_| rng.vec(0.03)).collect();
        let p = deformed(&rest, rng.vec(0.2), &noise);
        culled.set_positions(&p).unwrap();
        brute.set_positions(&p).unwrap();
        let blades: Vec<Blade> = (0..3)
            .filter_map(|_| {
                make_blade((
                    rng.vec(0.4),
                    rng.vec(1.0),
                    rng.vec(1.0),
                    0.26 + 0.24 * rng.next(),
                    0.3 + 0.29 * rng.next(),
                ))
            })
            .collect();
        total += compare(&mut culled, &mut brute, &blades);
    }
    assert!(total > 0, "the random blades never cut anything: the test would prove nothing");
}
