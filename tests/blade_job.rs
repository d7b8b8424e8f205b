//! The `modes` job contract (brief; DESIGN.md §3.3 fixed keys) and typed validation errors.

use rotoropt::job::modes::{run_modes_job, ModesJobError};
use serde_json::{json, Value};

fn contract() -> Value {
    json!({"kind": "modes",
      "rotor": {"blades": 4, "radius": 4.9378, "tip_speed": 198.12, "root_offset": 0.0},
      "blade": {"section_constants": {"EA": 9.6e7, "GJ": 2.4e4, "EIy": 5.1e4, "EIz": 1.4e5, "GAy": 1.3e7, "GAz": 6.5e6},
                "mass_per_length": 6.464, "radius_of_gyration": 0.109},
      "discretization": {"space_elements": 5}})
}

fn err_path(v: Value) -> String {
    match run_modes_job(&v) {
        Err(ModesJobError::Invalid(e)) => e.errors[0].path.clone(),
        other => panic!("expected a validation error, got {other:?}"),
    }
}

/// The contract job runs; frequencies ascending with hz = per_rev·Ω/2π (Ω = 198.12/4.9378);
/// nondimensional inputs ≈ baseline A (EA 378, EI_f 8.24e-3, …, k_m/R 0.0221), so 1L and 1F
/// sit near the §11.5 values 0.663 / 1.107 (tolerance 0.02 /rev for the different rounding and
/// k_m, and the 5-element mesh).
#[test]
fn contract_job_runs() {
    let out = run_modes_job(&contract()).unwrap();
    let f = out["frequencies"].as_array().unwrap();
    assert_eq!(f.len(), 8);
    let omega = 198.12 / 4.9378;
    let mut last = 0.0;
    for e in f {
        let pr = e["per_rev"].as_f64().unwrap();
        let hz = e["hz"].as_f64().unwrap();
        assert!(pr > last);
        last = pr;
        assert!((hz - pr * omega / (2.0 * std::f64::consts::PI)).abs() < 1e-9 * hz);
        assert!(e["mode"].is_string());
    }
    assert_eq!(f[0]["mode"], "1L");
    assert_eq!(f[1]["mode"], "1F");
    assert!((f[0]["per_rev"].as_f64().unwrap() - 0.663).abs() < 0.02);
    assert!((f[1]["per_rev"].as_f64().unwrap() - 1.107).abs() < 0.02);
    let shapes = out["shapes"]["modes"].as_array().unwrap();
    assert_eq!(shapes.len(), 8);
    assert_eq!(out["shapes"]["x_over_r"].as_array().unwrap().len(), 21);
    // root is clamped
    assert!(shapes[0]["v"][0].as_f64().unwrap().abs() < 1e-12);
    let br = out["fan_plot"]["branches"].as_array().unwrap();
    assert_eq!(br.len(), 8);
    assert_eq!(out["fan_plot"]["omega_ratio"].as_array().unwrap().len(), 13);
}

/// Bad input → validation errors naming the JSON Pointer of the field (never a panic).
#[test]
fn bad_input_names_the_field() {
    let mut v = contract();
    v["rotor"]["tip_speed"] = json!(0.0);
    assert_eq!(err_path(v), "/rotor/tip_speed");
    let mut v = contract();
    v["rotor"]["radius"] = json!(-1.0);
    assert_eq!(err_path(v), "/rotor/radius");
    let mut v = contract();
    v["rotor"]["blades"] = json!(0);
    assert_eq!(err_path(v), "/rotor/blades");
    let mut v = contract();
    v["rotor"]["omega"] = json!(40.0);
    assert_eq!(err_path(v), "/rotor/omega");
    let mut v = contract();
    v["blade"]["mass_per_length"] = json!(0.0);
    assert_eq!(err_path(v), "/blade/mass_per_length");
    let mut v = contract();
    v["blade"]["section_constants"]["K45"] = json!(1e6); // |K45| > √(GJ·EIy): indefinite
    assert_eq!(err_path(v), "/blade/section_constants");
    let mut v = contract();
    v["blade"]["section_constants"]["GJ"] = json!(-1.0);
    assert_eq!(err_path(v), "/blade/section_constants/GJ");
    let mut v = contract();
    v["discretization"]["space_elements"] = json!(0);
    assert_eq!(err_path(v), "/discretization/space_elements");
    let mut v = contract();
    v["discretization"]["space_elements"] = json!(201);
    assert_eq!(err_path(v), "/discretization/space_elements");
    let mut v = contract();
    v["blade"]["colour"] = json!("red");
    assert_eq!(err_path(v), "/blade/colour");
    let mut v = contract();
    v["blade"]
        .as_object_mut()
        .unwrap()
        .remove("section_constants");
    v["blade"]["spar"] = json!({"width": 0.1});
    // The section stage rejects the unknown spar field by its own path.
    assert_eq!(err_path(v), "/blade/spar/width");
    let mut v = contract();
    v["blade"]
        .as_object_mut()
        .unwrap()
        .remove("radius_of_gyration");
    assert_eq!(err_path(v), "/blade/radius_of_gyration");
}

/// Piecewise blade: two halves with the contract's properties equal the uniform blade
/// (same mesh, identical physics; tolerance 1e-12 relative).
#[test]
fn piecewise_elements_equal_uniform() {
    let uni = run_modes_job(&contract()).unwrap();
    let mut v = contract();
    v["blade"]["elements"] = json!([
        {"span_fraction": 0.2}, {"span_fraction": 0.2}, {"span_fraction": 0.2},
        {"span_fraction": 0.2}, {"span_fraction": 0.2, "mass_per_length": 6.464}]);
    let pw = run_modes_job(&v).unwrap();
    for (a, b) in uni["frequencies"]
        .as_array()
        .unwrap()
        .iter()
        .zip(pw["frequencies"].as_array().unwrap())
    {
        let (a, b) = (
            a["per_rev"].as_f64().unwrap(),
            b["per_rev"].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-12 * a);
    }
    v["blade"]["elements"][0]["span_fraction"] = json!(0.5);
    assert_eq!(err_path(v), "/blade/elements");
}
