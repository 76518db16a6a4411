//! The soak's quick version (issue 17, "Done when"): the shipped soak scenes for a few thousand
//! steps on both engines stay finite, inside the room and without energy growth; and the checks
//! do catch energy that comes from outside.

use crate::common;

use glam::Vec3;
use springcut::Backend;
use springcut_cli::bench::{SoakRun, soak_case, standard_runs};

fn load(file: &str) -> Result<springcut::Scene, springcut::Error> {
    Ok(common::scene(file))
}

#[test]
fn the_soak_scenes_stay_finite_inside_the_room_and_gain_no_energy() {
    // cube-drop 2000 steps (the fall and the first bounce), two-bodies and cut-demo 500 each.
    let runs = standard_runs(0.01, load).unwrap();
    assert_eq!(runs.iter().map(|r| r.steps).collect::<Vec<_>>(), [2000, 500, 500]);
    let mut backends = vec![Backend::Cpu];
    if common::gpu().is_some() {
        backends.push(Backend::Gpu);
    }
    for run in &runs {
        for &backend in &backends {
            let case = soak_case(run, backend, 50).unwrap();
            eprintln!("{case:?}");
            assert!(case.passed, "{}/{}: {:?}", case.scene, case.backend, case.failure);
            assert!(case.finite && case.inside_room && case.energy_bounded);
            assert_eq!(case.steps, run.steps);
            assert_eq!(case.samples, run.steps.div_ceil(50));
            assert!(case.energy_excess_j <= case.energy_tolerance_j, "{case:?}");
            assert!(case.energy_end_j < case.energy_start_j, "{}: damping and the walls take energy out", case.scene);
        }
    }
    let cut = runs.iter().find(|r| r.cut).unwrap();
    assert!(soak_case(cut, Backend::Cpu, 100).unwrap().links_cut > 0, "the cut soak cuts");
}

#[test]
fn a_soak_reports_energy_that_a_wind_puts_in() {
    // A cube standing on a polished floor in a strong wind: the drag towards the wind speed does
    // work the soak does not count, so its energy check must fail.
    let mut scene = common::scene("cube-drop.toml");
    scene.bodies[0].origin = Vec3::new(1.55, 0.0, 1.55);
    scene.forces.wind = Vec3::new(50.0, 0.0, 0.0);
    let run = SoakRun { name: "windy".into(), scene, steps: 400, cut: false };
    let case = soak_case(&run, Backend::Cpu, 20).unwrap();
    assert!(!case.passed && !case.energy_bounded, "{case:?}");
    assert!(case.failure.as_deref().unwrap().contains("energy grew"), "{:?}", case.failure);
    assert!(case.steps < 400, "the soak stops at the first failed check");
}

#[test]
fn soak_arguments_are_checked() {
    assert!(matches!(standard_runs(0.0, load), Err(springcut::Error::InvalidField { field, .. }) if field == "scale"));
    let run = standard_runs(1e-6, load).unwrap().remove(0);
    assert_eq!(run.steps, 1, "at least one step");
    assert!(
        matches!(soak_case(&run, Backend::Cpu, 0), Err(springcut::Error::InvalidField { field, .. }) if field == "sample_every")
    );
}
