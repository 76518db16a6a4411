//! Resting is free inside one `step(n)` call (issue 17, item 12): once every piece sleeps the
//! engines compute no further step of the call, `step(n)` still equals `n` single steps bit for
//! bit, and waking brings the work back.

use crate::common;

use glam::Vec3;
use springcut::{BodyDesc, Mass, Material, Scene, SimParams, Simulation, Stiffness};

fn label(sim: &Simulation) -> String {
    format!("{:?}", sim.engine_choice().engine)
}

/// A 5³ cube standing on the floor that sleeps after 0.05 s of quiet: it settles and falls asleep
/// within a few hundred steps. Its material is cube-drop's lattice form (1 kg particles), what
/// these step counts were measured with; `BodyDesc::cuboid`'s default is now the physical `soft`.
fn standing_cube() -> Scene {
    let springs = Material::custom(Stiffness { structural: 2e4, shear: 2e4, bend: 1e4 }, 10.0);
    let body = BodyDesc::cuboid([0.4, 0.4, 0.4], 0.1)
        .unwrap()
        .with_material(springs)
        .with_mass(Mass::PerParticle(1.0))
        .with_origin(Vec3::new(1.8, 0.0, 1.8));
    let mut scene = Scene::new(body);
    scene.sim = SimParams { sleep_after: 0.05, ..scene.sim };
    scene
}

/// Steps of quiet after which a woken, resting scene sleeps again: `sleep_steps` + 1.
fn steps_to_sleep(scene: &Scene) -> u64 {
    (scene.sim.sleep_after / scene.sim.dt).ceil() as u64 + 1
}

#[test]
fn step_n_stops_computing_where_everything_falls_asleep_and_equals_single_steps() {
    let scene = standing_cube();
    let n = 3000;
    for (mut whole, mut single) in common::engines(&scene).into_iter().zip(common::engines(&scene)) {
        let engine = label(&whole);
        whole.step(n).unwrap();
        let mut asleep_at = None;
        for k in 1..=n {
            single.step(1).unwrap();
            if asleep_at.is_none() && single.is_resting() {
                asleep_at = Some(k);
            }
        }
        let asleep_at = asleep_at.unwrap_or_else(|| panic!("{engine}: never slept in {n} steps"));
        assert!(whole.is_resting(), "{engine}");
        assert_eq!(whole.steps_taken(), n, "{engine}: time passes");
        // The step in which the last piece fell asleep was computed, none after it.
        assert_eq!(single.steps_computed(), asleep_at, "{engine}");
        assert_eq!(whole.steps_computed(), asleep_at, "{engine}: one call computed the same steps");
        assert_eq!(whole.positions().unwrap(), single.positions().unwrap(), "{engine}: positions");
        assert_eq!(whole.velocities().unwrap(), single.velocities().unwrap(), "{engine}: velocities");
        assert_eq!(whole.contacts().unwrap(), single.contacts().unwrap(), "{engine}: contacts");
        // Both continue alike once woken: the clocks agree too.
        for sim in [&mut whole, &mut single] {
            sim.wake();
            sim.step(200).unwrap();
        }
        assert_eq!(whole.positions().unwrap(), single.positions().unwrap(), "{engine}: after waking");
        assert_eq!(whole.steps_computed(), single.steps_computed(), "{engine}");
    }
}

#[test]
fn a_woken_resting_scene_computes_only_until_it_sleeps_again_and_a_grab_brings_the_work_back() {
    let scene = standing_cube();
    let q = steps_to_sleep(&scene);
    for mut sim in common::engines(&scene) {
        let engine = label(&sim);
        sim.step(3000).unwrap();
        assert!(sim.is_resting(), "{engine}: the cube came to rest");
        let at_rest = sim.positions().unwrap();
        // Asleep: a long call computes nothing.
        let before = sim.steps_computed();
        sim.step(10_000).unwrap();
        assert_eq!(sim.steps_computed(), before, "{engine}: a resting scene's call computes no step");
        // Woken but still: quiet for `sleep_steps`, asleep in the next step, and nothing after it.
        sim.wake();
        assert!(!sim.is_resting());
        sim.step(q - 1).unwrap();
        assert!(!sim.is_resting(), "{engine}: asleep before {q} quiet steps");
        sim.step(10_000).unwrap();
        assert!(sim.is_resting(), "{engine}");
        assert_eq!(sim.steps_computed(), before + q, "{engine}: computed up to the step it fell asleep in");
        let d = sim.positions().unwrap().iter().zip(&at_rest).map(|(a, b)| (*a - *b).length()).fold(0.0, f32::max);
        assert!(d < 1e-3, "{engine}: a resting cube stays put ({d} m)");
        // Grabbed: it wakes and every step is computed again.
        let top = at_rest.iter().enumerate().max_by(|a, b| a.1.y.total_cmp(&b.1.y)).unwrap().0;
        let start = at_rest[top];
        sim.set_drag(top as u32, start + Vec3::Y * 0.5, 2000.0).unwrap();
        let before = sim.steps_computed();
        sim.step(400).unwrap();
        assert_eq!(sim.steps_computed(), before + 400, "{engine}: a grabbed body is stepped");
        let lift = sim.positions().unwrap()[top].y - start.y;
        assert!(lift > 5e-3, "{engine}: the grabbed particle rose {lift} m");
    }
}
