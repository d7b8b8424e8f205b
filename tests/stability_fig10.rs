//! The paper's Fig. 10 trends (Ganguli & Chopra 1995, "Investigation of Different
//! Configurations"; PHYSICS.md §11.7 run 2): the lag-mode damping of the trimmed rotor (μ = 0.3,
//! C_T/σ = 0.07) for the coupled layups A1–D1 at θ₁ = 20°, divided by baseline B at θ₁ = 0.
//!
//! Reference: the paper's text on Fig. 10 — lag bending–torsion coupling has a considerably
//! greater influence than flap bending–torsion coupling; negative lag coupling (its D1) is very
//! stabilizing and positive lag coupling destabilizing; negative flap coupling slightly
//! stabilizing and positive flap coupling destabilizing. With the moderate-deflection terms (the
//! default structure) this holds with the presets as named, reading K45 > 0 (B1) as positive
//! flap coupling and K46 > 0 (D1) as negative lag coupling (docs/forward_flight.md records the
//! full sweep). Tolerances are the trend's: D1 at least 50 % more damping than the baseline, C1
//! less than the baseline, A1 more than B1, and the flap pair's spread less than half the lag
//! pair's.
//!
//! The linear structure (Option B) gives the opposite lag trend, C1 stabilizing and D1
//! destabilizing: without the flap–lag Coriolis and bending–torsion couplings of §3.7 the sign of
//! the lag-damping change reverses. Its test pins that documented behaviour (C1 ≥ +30 %,
//! D1 ≤ −50 %).

use rotoropt::analysis::{modal_model, stability, trimmed_response};
use serde_json::{json, Value};

fn lag_sigma(preset: &str, theta1: f64, structure: &str) -> f64 {
    let mut doc: Value =
        serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap();
    let mut spar = rotoropt::spec::presets::get(preset).unwrap()["spar"].clone();
    spar["design_variables"] = json!({ "theta1": theta1 });
    doc["blade"]["spar"] = spar;
    doc["settings"] = json!({ "structure": structure });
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

/// σ_1L(layup, θ₁ = 20°) / σ_1L(baseline B, 0) for A1, B1, C1, D1 (> 1: more damping).
fn ratios(structure: &str) -> [f64; 4] {
    let base = lag_sigma("baseline-b", 0.0, structure);
    assert!(base < 0.0, "baseline lag mode stable: σ = {base}");
    let r = ["a1", "b1", "c1", "d1"].map(|p| lag_sigma(p, 20.0, structure) / base);
    eprintln!(
        "{structure}: σ/σ_B(0): A1 {:.3}, B1 {:.3}, C1 {:.3}, D1 {:.3}",
        r[0], r[1], r[2], r[3]
    );
    r
}

#[test]
fn lag_coupling_dominates_lag_damping_as_in_fig_10() {
    let [a1, b1, c1, d1] = ratios("moderate_deflection");
    assert!(
        d1 > 1.5,
        "D1 (K46 > 0, negative lag coupling) very stabilizing: {d1}"
    );
    assert!(
        c1 < 1.0,
        "C1 (K46 < 0, positive lag coupling) destabilizing: {c1}"
    );
    assert!(
        a1 > b1,
        "negative flap coupling (A1) more stable than positive (B1): {a1}, {b1}"
    );
    assert!(
        (a1 - b1).abs() < 0.5 * (c1 - d1).abs(),
        "flap coupling the smaller effect: A1 {a1}, B1 {b1} vs C1 {c1}, D1 {d1}"
    );
}

#[test]
fn linear_structure_reverses_the_lag_trend() {
    let [a1, b1, c1, d1] = ratios("linear");
    assert!(c1 > 1.3, "C1 (K46 < 0) strongly stabilizing: {c1}");
    assert!(d1 < 0.5, "D1 (K46 > 0) destabilizing: {d1}");
    assert!(
        (a1 - b1).abs() < 0.5 * (c1 - d1).abs(),
        "flap coupling the smaller effect: A1 {a1}, B1 {b1} vs C1 {c1}, D1 {d1}"
    );
}
