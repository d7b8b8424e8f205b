//! The paper's Fig. 10 trends (Ganguli & Chopra 1995, "Investigation of Different
//! Configurations"; PHYSICS.md §11.7 run 2): the lag-mode damping of the trimmed rotor (μ = 0.3,
//! C_T/σ = 0.07) for the coupled layups A1–D1 at θ₁ = 20°, divided by baseline B at θ₁ = 0.
//!
//! Reference: the paper's qualitative result — lag bending–torsion coupling is strongly
//! stabilizing for one sign and destabilizing for the other, flap bending–torsion coupling has the
//! smaller effect. In this project's contour-sense convention the stabilizing lag layup is C1
//! (K46 < 0) and the destabilizing one D1 (docs/forward_flight.md records the full sweep: C1 up to
//! +55 %, D1 down to −85 %, A1/B1 within ±33 %). Tolerances are the trend's: C1 at least 30 %
//! more damping than the baseline, D1 at least 50 % less, and the flap pair's spread less than
//! half the lag pair's.

use rotoropt::analysis::{modal_model, stability, trimmed_response};
use serde_json::{json, Value};

fn lag_sigma(preset: &str, theta1: f64) -> f64 {
    let mut doc: Value =
        serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap();
    let mut spar = rotoropt::spec::presets::get(preset).unwrap()["spar"].clone();
    spar["design_variables"] = json!({ "theta1": theta1 });
    doc["blade"]["spar"] = spar;
    let (_, case, _) = rotoropt::spec::analysis::case_from_job(&doc).unwrap();
    let (model, _) = modal_model(&case.blade, &case.settings).unwrap();
    let trimmed = trimmed_response(&case, &model).unwrap();
    stability(&case, &model, &trimmed)
        .unwrap()
        .iter()
        .filter(|m| m.mode == "1L")
        .map(|m| m.real_part)
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn lag_coupling_dominates_lag_damping_as_in_fig_10() {
    let base = lag_sigma("baseline-b", 0.0);
    assert!(base < 0.0, "baseline lag mode stable: σ = {base}");
    // Ratios > 1 mean more damping (σ more negative).
    let ratio = |p: &str| lag_sigma(p, 20.0) / base;
    let (a1, b1, c1, d1) = (ratio("a1"), ratio("b1"), ratio("c1"), ratio("d1"));
    eprintln!("σ/σ_B(0): A1 {a1:.3}, B1 {b1:.3}, C1 {c1:.3}, D1 {d1:.3}");
    assert!(c1 > 1.3, "C1 (K46 < 0) strongly stabilizing: {c1}");
    assert!(d1 < 0.5, "D1 (K46 > 0) destabilizing: {d1}");
    assert!(
        (a1 - b1).abs() < 0.5 * (c1 - d1).abs(),
        "flap coupling the smaller effect: A1 {a1}, B1 {b1} vs C1 {c1}, D1 {d1}"
    );
}
