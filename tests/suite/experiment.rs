//! The cut experiment reproduces the three regimes: rigid pieces keep shape and position, soft
//! pieces keep their shape but not their position, very soft pieces keep neither.

use crate::common;

use springcut::experiment::{CutExperiment, PieceReport, run_cut_experiment};
use springcut::{Backend, CutMode, Material};

fn pieces(material: Material) -> Vec<PieceReport> {
    let mut scene = common::scene("cut-demo.toml");
    scene.bodies[0] = scene.bodies[0].clone().with_material(material);
    // Settled under its own weight first, so the cut releases real stress; then 2 s on.
    let e = CutExperiment { blade: scene.blades[0], mode: CutMode::Swept, sweep: None, settle: 1.0, after: 2.0 };
    let report = run_cut_experiment(&scene, Backend::Cpu, &e).unwrap();
    assert_eq!(report.cut.pieces, 2);
    assert_eq!(report.pieces.len(), 2);
    report.pieces
}

#[test]
fn rigid_soft_and_very_soft_pieces_behave_as_their_names_say() {
    // The cube is 1 m: thresholds below are fractions of its size.
    // The `rigid` preset is 10 MPa: at 2.5 MPa, rubber-stiff, its halves slid 2–3 cm apart on
    // this floor, pushed by the stress the cut releases and the contact across it.
    let rigid = pieces(Material::rigid());
    let soft = pieces(Material::soft());
    let very_soft = pieces(Material::very_soft());
    println!("rigid {rigid:?}\nsoft {soft:?}\nvery soft {very_soft:?}");
    // The halves touch across the cut; on this frictionless floor the contact pushes rigid
    // halves a millimetre or two apart, which is all they move.
    for p in &rigid {
        assert!(p.shape_error < 1e-3 && p.displacement < 5e-3, "rigid piece {p:?}");
    }
    let rigid_motion = rigid.iter().map(|p| p.displacement).fold(0.0, f32::max);
    for p in &soft {
        assert!(p.shape_error < 5e-3, "soft piece lost its shape: {p:?}");
        assert!(p.displacement > 2.0 * p.shape_error, "soft piece moved less than it deformed: {p:?}");
        assert!(p.displacement > 5.0 * rigid_motion, "soft piece stayed put like a rigid one: {p:?}");
    }
    for p in &very_soft {
        assert!(p.shape_error > 0.05 && p.displacement > 0.05, "very soft piece {p:?}");
    }
}
