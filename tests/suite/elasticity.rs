//! Validation against linear elasticity (issue 14): the four cases of
//! `springcut_cli::study::elasticity` at small sizes, on the CPU engine at 3 and 5 particles across
//! (spacings p and p/2), and each once on the GPU engine (the software adapter in CI) at 3
//! across against the CPU engine. Each bound is the error that size earns, from the sweep in
//! docs/validation.md (the 5 % target is for 10 particles across, which the study checks):
//! a test fails when a case gets worse than measured there, or stops converging.
#![cfg(feature = "study")]

use springcut::{Backend, Simulation};
use springcut_cli::study::elasticity::{Case, ElasticityPoint, run, run_with};

/// Runs `case` on the CPU engine and checks that it settled (or, for the wave, rang).
fn cpu(case: Case, nu: f32, across: u32) -> Vec<ElasticityPoint> {
    let points = run(case, nu, across, Backend::Cpu).unwrap();
    for p in &points {
        assert!(p.settled, "{case} ν {nu} at {across} across did not settle in its step limit: {p:?}");
        assert!(p.measured.is_finite(), "{p:?}");
    }
    points
}

/// The point of `quantity`.
fn of<'a>(points: &'a [ElasticityPoint], quantity: &str) -> &'a ElasticityPoint {
    points.iter().find(|p| p.quantity == quantity).unwrap_or_else(|| panic!("no {quantity} in {points:?}"))
}

/// |error| at most `bound`.
fn within(p: &ElasticityPoint, bound: f64) {
    assert!(
        p.error.abs() <= bound,
        "{} {} ν {} at {} across: measured {:.5e}, analytic {:.5e}, error {:+.2} % over the ±{:.1} % it earns",
        p.case,
        p.quantity,
        p.poisson_ratio,
        p.across,
        p.measured,
        p.analytic,
        100.0 * p.error,
        100.0 * bound
    );
}

/// The measured values at p and p/2 within `bound` of each other (the same body at two
/// resolutions).
fn same_body(coarse: &ElasticityPoint, fine: &ElasticityPoint, bound: f64) {
    let d = (coarse.measured / fine.measured - 1.0).abs();
    assert!(
        d <= bound,
        "{} {} ν {}: {:.5e} at {} across and {:.5e} at {} differ by {:.2} % (bound {:.1} %)",
        coarse.case,
        coarse.quantity,
        coarse.poisson_ratio,
        coarse.measured,
        coarse.across,
        fine.measured,
        fine.across,
        100.0 * d,
        100.0 * bound
    );
}

#[test]
fn hanging_bar_drops_rho_g_l_squared_over_3e() {
    for nu in [0.25, 0.45] {
        let (coarse, fine) = (cpu(Case::HangingBar, nu, 3), cpu(Case::HangingBar, nu, 5));
        let (a, b) = (of(&coarse, "centroid drop"), of(&fine, "centroid drop"));
        // Measured: +1.2 % and +0.4 % at ν = 0.25; −0.5 % and −1.1 % at ν = 0.45, where the
        // pinned face's lateral restraint (absent from the 1-D theory) stiffens the top.
        within(a, 0.02);
        within(b, 0.015);
        same_body(a, b, 0.01);
    }
}

#[test]
fn cantilever_bends_as_timoshenko_and_converges() {
    // Measured at ν = 0.25: −16 % at 3 across, −4.7 % at 5 (second order: the error falls
    // by 3.5 when p halves); at ν = 0.45: −11 % (tip) and −12 % (centroid) at 3 across, −3.6 %
    // and −4.3 % at 5.
    let (coarse, fine) = (cpu(Case::Cantilever, 0.25, 3), cpu(Case::Cantilever, 0.25, 5));
    for quantity in ["tip deflection", "centroid deflection"] {
        let (a, b) = (of(&coarse, quantity), of(&fine, quantity));
        within(a, 0.18);
        within(b, 0.06);
        assert!(b.error.abs() < 0.4 * a.error.abs(), "not converging at second order: {a:?} {b:?}");
    }
    let (coarse, fine) = (cpu(Case::Cantilever, 0.45, 3), cpu(Case::Cantilever, 0.45, 5));
    within(of(&coarse, "tip deflection"), 0.13);
    within(of(&coarse, "centroid deflection"), 0.14);
    // −3.6 % (tip) and −4.3 % (centroid) at 5 across.
    within(of(&fine, "tip deflection"), 0.045);
    within(of(&fine, "centroid deflection"), 0.05);
}

#[test]
fn stretched_block_gives_poisson_ratio_and_youngs_modulus() {
    for nu in [0.25, 0.45] {
        let (coarse, fine) = (cpu(Case::Stretch, nu, 3), cpu(Case::Stretch, nu, 5));
        // Measured: ν +6.5 % and +3.3 % at ν = 0.25, +1.0 % and +0.6 % at 0.45; E −1.2 % and
        // −0.6 % at 0.25, −3.2 % and −1.7 % at 0.45: first order, halving with p.
        let (a, b) = (of(&coarse, "poisson ratio"), of(&fine, "poisson ratio"));
        within(a, 0.07);
        within(b, 0.035);
        assert!(b.error.abs() < 0.6 * a.error.abs(), "ν not converging: {a:?} {b:?}");
        let (a, b) = (of(&coarse, "youngs modulus"), of(&fine, "youngs modulus"));
        within(a, 0.035);
        within(b, 0.02);
        assert!(b.error.abs() < 0.6 * a.error.abs(), "E not converging: {a:?} {b:?}");
    }
}

#[test]
fn bar_rings_at_the_speed_of_sound() {
    for nu in [0.25, 0.45] {
        let (coarse, fine) = (cpu(Case::Wave, nu, 3), cpu(Case::Wave, nu, 5));
        // Measured: −0.8 % and −0.4 % at ν = 0.25, −2.1 % and −1.1 % at 0.45.
        let (a, b) = (of(&coarse, "wave speed"), of(&fine, "wave speed"));
        within(a, 0.025);
        within(b, 0.012);
        same_body(a, b, 0.012);
    }
}

/// Every case once on the GPU engine at 3 across: the same values as the CPU engine within
/// 1e-4 (the engines' arithmetic is twinned; measured on lavapipe: the cantilever bit for bit,
/// the others within 9e-6, where the order of f32 sums differs) and the same error bounds as
/// the CPU tests at that size.
#[test]
fn gpu_engine_measures_what_the_cpu_engine_does() {
    let ctx = require_gpu!();
    let open = |scene: &springcut::Scene| Simulation::builder().context(ctx.clone()).build(scene);
    for (case, nu, bounds) in [
        (Case::HangingBar, 0.45, &[0.02][..]),
        (Case::Cantilever, 0.25, &[0.18, 0.18][..]),
        (Case::Stretch, 0.45, &[0.07, 0.035][..]),
        (Case::Wave, 0.45, &[0.025][..]),
    ] {
        let gpu = run_with(case, nu, 3, &open).unwrap();
        let cpu = cpu(case, nu, 3);
        assert_eq!(gpu[0].backend, "gpu");
        for ((g, c), &bound) in gpu.iter().zip(&cpu).zip(bounds) {
            assert!(g.settled, "{g:?}");
            within(g, bound);
            let d = (g.measured / c.measured - 1.0).abs();
            eprintln!("{case} {}: GPU {:.6e}, CPU {:.6e}, {d:.2e} apart", g.quantity, g.measured, c.measured);
            assert!(d <= 1e-4, "{case} {}: GPU {:.6e}, CPU {:.6e} ({d:.2e} apart)", g.quantity, g.measured, c.measured);
        }
    }
}

/// Issue 27: implicit Euler takes the volume term implicitly, so a ν = 0.45 body steps at
/// dt = 1/60 s (about 12 times symplectic Euler's bound 2/ω for it at 3 across, p = 5 cm:
/// ω² = (31.5μ + 12κ)/(ρp²), 1.4 ms) and settles to the static
/// answer: the cantilever's deflections and the hanging bar's drop within 5 % of symplectic
/// Euler's at its own small step (the same lattice, so the same static answer; measured: within
/// 0.01 %) and within the bounds the explicit runs earn against elasticity. The hanging bar on
/// both engines, the cantilever (1 150 steps of 200 CG iterations) on the CPU engine.
#[test]
fn implicit_euler_settles_a_nu_045_body_at_a_sixtieth_of_a_second() {
    fn big_step(scene: &springcut::Scene) -> springcut::Scene {
        let mut s = scene.clone();
        s.sim.integrator = springcut::Integrator::ImplicitEuler;
        s.sim.dt = 1.0 / 60.0;
        s.sim.iterations = 200;
        s.sim.tolerance = 1e-5;
        s
    }
    let check = |case: Case,
                 bounds: &[f64],
                 engine: &str,
                 open: &dyn Fn(&springcut::Scene) -> Result<Simulation, springcut::Error>| {
        let reference = cpu(case, 0.45, 3);
        let points = run_with(case, 0.45, 3, open).unwrap();
        for ((p, r), &bound) in points.iter().zip(&reference).zip(bounds) {
            let off = p.measured / r.measured - 1.0;
            eprintln!(
                "{engine} {case} {}: {:.5e}, {:+.3} % off the small step's, {} steps",
                p.quantity,
                p.measured,
                100.0 * off,
                p.steps
            );
            assert!(p.settled, "{engine} {case}: did not settle: {p:?}");
            assert!(off.abs() < 0.05, "{engine} {case} {}: {p:?} against {r:?}", p.quantity);
            within(p, bound);
        }
    };
    let on_cpu = |scene: &springcut::Scene| Simulation::new(&big_step(scene), Backend::Cpu);
    check(Case::Cantilever, &[0.13, 0.14], "cpu", &on_cpu);
    check(Case::HangingBar, &[0.02], "cpu", &on_cpu);
    let ctx = require_gpu!();
    let on_gpu = |scene: &springcut::Scene| Simulation::builder().context(ctx.clone()).build(&big_step(scene));
    check(Case::HangingBar, &[0.02], "gpu", &on_gpu);
}
