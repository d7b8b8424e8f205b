//! The coupled trim (src/trim/coupled.rs: response chord steps and trim steps in one sweep) and
//! the nested trim (src/trim/newton.rs around converged responses) solve the same equations
//! R(ξ, x) = 0, r(ξ, x) = 0, so on the paper's case (examples/analysis_paper.json, N_t = 6 to
//! keep the debug run short) they must reach the same trim and hub loads. Reference: the nested
//! solution; tolerances follow from the trim tolerance 1e-6 on r (forces/W, moments/W·R): the
//! unknowns agree to 1e-5 rad, J and the 4/rev hub loads to 1e-4 relative.

use rotoropt::job::{self, NullObserver};
use serde_json::{json, Value};

/// The paper's case at N_t = 6 with `trim` as its trim settings.
fn run(trim: Value) -> Value {
    let mut doc: Value =
        serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap();
    doc["discretization"]["time_elements"] = json!(6);
    doc["settings"] = json!({ "trim": trim });
    job::run(&doc, None, &mut NullObserver).unwrap()
}

/// `a`'s trim unknowns within `angle_rad` of `b`'s, its own residuals below the trim tolerance
/// 1e-6, and its J within `j_rel` of `b`'s.
fn assert_same_trim(a: &Value, b: &Value, angle_rad: f64, j_rel: f64) {
    for key in [
        "theta0_deg",
        "theta1c_deg",
        "theta1s_deg",
        "alpha_s_deg",
        "phi_s_deg",
    ] {
        let (x, y) = (
            a["trim"][key].as_f64().unwrap(),
            b["trim"][key].as_f64().unwrap(),
        );
        assert!((x - y).abs().to_radians() < angle_rad, "{key}: {x} vs {y}");
    }
    for res in a["trim"]["residual"].as_array().unwrap() {
        assert!(res.as_f64().unwrap().abs() < 1e-6, "{res}");
    }
    let (ja, jb) = (
        a["objective"].as_f64().unwrap(),
        b["objective"].as_f64().unwrap(),
    );
    assert!((ja / jb - 1.0).abs() < j_rel, "J {ja} vs {jb}");
}

#[test]
fn coupled_and_nested_trims_agree() {
    let coupled = run(json!({"method": "coupled"}));
    let nested = run(json!({"method": "nested"}));
    assert_same_trim(&coupled, &nested, 1e-5, 1e-4);
    for k in ["Fx", "Fy", "Fz", "Mx", "My", "Mz"] {
        let a = coupled["hub_loads_4p"][k].as_f64().unwrap();
        let b = nested["hub_loads_4p"][k].as_f64().unwrap();
        assert!((a - b).abs() <= 1e-4 * b.abs().max(1e-6), "{k}: {a} vs {b}");
    }
}

/// A cold coupled trim steps on the coarse trim residual (16 azimuth samples) while it is above
/// `coarse_residual_above` (default 1e-3) and on the full one (64 samples) after. The two
/// residuals differ by ≈ 2.5e-5 on this case, so the coarse phase only moves where the sweeps
/// pass on their way; the solution must be the full residual's. Reference: the same trim with
/// the full residual at every sweep (`null`). Both stop at max |r| < 1e-6 on the full residual,
/// which on this case bounds their difference to ≈ 7e-7 rad (a residual change of 2e-6 moves
/// the angles by that, measured by varying the azimuth samples); scaled from the same
/// measurement, the coarse residual's own root lies ≈ 1e-5 rad away. Tolerances: 1e-6 rad on
/// the unknowns, 1e-5 on J (measured: 1.2e-7 rad, 1.2e-6).
#[test]
fn coarse_first_sweeps_reach_the_full_residual_solution() {
    let coarse = run(json!({"coarse_residual_above": 1e-3}));
    let full = run(json!({ "coarse_residual_above": null }));
    assert_same_trim(&coarse, &full, 1e-6, 1e-5);
}

/// Trim settings out of range are validation errors naming the field's JSON path.
#[test]
fn out_of_range_trim_settings_are_rejected_with_their_paths() {
    for (settings, path) in [
        (json!({"tolerance": -1.0}), "/settings/trim/tolerance"),
        (
            json!({"max_iterations": 0}),
            "/settings/trim/max_iterations",
        ),
        (json!({"relaxation": 1.5}), "/settings/trim/relaxation"),
        (
            json!({"perturbation_deg": 0.0}),
            "/settings/trim/perturbation_deg",
        ),
        (
            json!({"coarse_residual_above": 0.0}),
            "/settings/trim/coarse_residual_above",
        ),
    ] {
        let mut doc: Value =
            serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap();
        doc["settings"] = json!({ "trim": settings });
        let err = rotoropt::spec::analysis::case_from_job(&doc).unwrap_err();
        assert!(err.to_string().contains(path), "{path}: {err}");
    }
}

#[test]
fn unknown_trim_method_is_rejected_with_its_path() {
    let mut doc: Value =
        serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap();
    doc["settings"] = json!({"trim": {"method": "secant"}});
    let err = job::run(&doc, None, &mut NullObserver).unwrap_err();
    let text = format!("{err:?}");
    assert!(
        text.contains("settings") && text.contains("method"),
        "{text}"
    );
}

/// ∂R/∂x in closed form (analysis::fet_control_derivative: the controls enter the strip loads
/// like the elastic twist, the inflow like ẇ, θ̈_c and ∂λ/∂ψ through the apparent-mass loads)
/// against central differences of the FET residual (step 1e-6, truncation ≈ 1e-12) at the
/// trimmed state of the paper's case: per column, max |exact − FD| ≤ 1e-6 × the column max.
#[test]
fn closed_form_control_derivative_matches_central_differences() {
    use rotoropt::analysis::{fet_control_derivative, flight_condition, modal_model_with_parts};
    use rotoropt::response::fet::residual;
    use rotoropt::response::rotor::RotorSystem;
    let mut doc: Value =
        serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap();
    doc["discretization"]["time_elements"] = json!(6);
    let (_, case, _) = rotoropt::spec::analysis::case_from_job(&doc).unwrap();
    let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let trimmed = rotoropt::analysis::trimmed_response(&case, &model).unwrap();
    let x = trimmed.trim_unknowns();
    let xi = trimmed.response.xi();
    let exact = fet_control_derivative(&case, &model, &x, &xi).unwrap();
    let r_at = |x: &[f64]| {
        let flight = flight_condition(&case, x);
        let system = RotorSystem::new(&model, &flight);
        residual(&system, &case.settings.fet, &xi, false).unwrap().0
    };
    let h = 1e-6;
    for k in 0..6 {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[k] += h;
        xm[k] -= h;
        let fd = (r_at(&xp) - r_at(&xm)) / (2.0 * h);
        let col = exact.column(k);
        let scale = fd.amax().max(col.amax());
        if k == 4 {
            // φ_s enters only the vehicle equilibrium, not the blade's forcing.
            assert!(scale < 1e-12, "φ_s column {scale}");
            continue;
        }
        let err = (&fd - col).amax();
        assert!(err <= 1e-6 * scale, "x_{k}: error {err:e}, scale {scale:e}");
    }
}
