//! The paper's rotor (Table 1) with the baseline A spar in trimmed forward flight, μ = 0.3,
//! C_T/σ = 0.07 (examples/analysis_paper.json): the coupled trim against closed-form limits,
//! and the contract of the `analysis` result.

use rotoropt::job::{self, NullObserver};
use serde_json::Value;

fn paper() -> Value {
    serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap()
}

fn num(v: &Value, p: &str) -> f64 {
    v.pointer(p)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("missing {p}"))
}

#[test]
fn paper_case_trims_near_the_rigid_blade_estimates() {
    let r = job::run(&paper(), None, &mut NullObserver).unwrap();
    // Force balance (closed form, PHYSICS.md §7.2): the rotor force balances weight and drag,
    // so T = W·√(1 + (D/W)²) with D/W = ½μ²(f/A)/C_W = 0.0643 → C_T = 0.007·1.00206.
    let ct = num(&r, "/trim/thrust_coefficient");
    assert!((ct / (0.007 * 1.002_065) - 1.0).abs() < 2e-3, "C_T = {ct}");
    // Every trim residual below the trim tolerance 1e-6 (T7.2).
    for res in r["trim"]["residual"].as_array().unwrap() {
        assert!(res.as_f64().unwrap().abs() < 1e-6);
    }
    // T7.1 (PHYSICS.md §7.5): rigid articulated-blade harmonic-balance trim with zero flapping
    // relative to the shaft gives θ₀ ≈ 8.1°, θ_1s ≈ −4.7°, θ_1c ≈ +1.3°; the elastic hingeless
    // trim must land within about 1–2° with the same signs. Tolerance 1.5°.
    let t0 = num(&r, "/trim/theta0_deg");
    let t1s = num(&r, "/trim/theta1s_deg");
    let t1c = num(&r, "/trim/theta1c_deg");
    assert!((t0 - 8.1).abs() < 1.5, "θ0 = {t0}");
    assert!((t1s + 4.7).abs() < 1.5 && t1s < 0.0, "θ1s = {t1s}");
    assert!((t1c - 1.3).abs() < 1.5 && t1c > 0.0, "θ1c = {t1c}");
    // Shaft tilt: forward, within a degree of the drag-only estimate atan(D/W) = 3.68° (the
    // hub moment of the stiff hingeless rotor lets the thrust tilt relative to the shaft).
    let alpha = num(&r, "/trim/alpha_s_deg");
    assert!(alpha > 0.0 && (alpha - 3.68).abs() < 1.0, "α_s = {alpha}");
    // Frequencies of the basis are the §11.5 baseline-A values at 5 elements (1L, 1F to 1e-3).
    assert_eq!(r["frequencies"][0]["mode"], "1L");
    assert!((num(&r, "/frequencies/0/per_rev") - 0.663).abs() < 1e-3);
    assert!((num(&r, "/frequencies/1/per_rev") - 1.107).abs() < 1e-3);
    // The objective is Eq. (3) of the reported components.
    let h = &r["hub_loads_4p"];
    let f = ["Fx", "Fy", "Fz"]
        .iter()
        .map(|k| num(h, &format!("/{k}")).powi(2))
        .sum::<f64>()
        .sqrt();
    let m = ["Mx", "My", "Mz"]
        .iter()
        .map(|k| num(h, &format!("/{k}")).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!((num(&r, "/objective") - (f + m)).abs() < 1e-15);
    assert!(f > 0.0 && m > 0.0);
    // Stability about the trim (PHYSICS.md §8): every stability mode is found once (the flap
    // pair may split into two real multipliers locked at 1/rev), all are stable, and the lag
    // mode of this soft in-plane rotor without structural damping is lightly damped
    // (0 < ζ_1L < 5 %), at the rotating 1L frequency (0.663/rev) to 0.01.
    let modes = r["stability"]["modes"].as_array().unwrap();
    for label in ["1L", "1F", "2F", "2L", "1T", "3F", "2T"] {
        assert!(
            modes.iter().any(|m| m["mode"] == label),
            "no {label}: {modes:?}"
        );
    }
    for m in modes {
        assert!(num(m, "/real_part") < 0.0, "unstable: {m}");
    }
    let lag = modes.iter().find(|m| m["mode"] == "1L").unwrap();
    let zeta = num(lag, "/damping_ratio");
    assert!(zeta > 0.0 && zeta < 0.05, "ζ_1L = {zeta}");
    assert!((num(lag, "/frequency_per_rev") - 0.663).abs() < 0.01);
}

/// A trim that cannot converge within its iteration bound is a typed error carrying the last
/// residuals and the iteration count — never a hang or a NaN result (forward-flight issue).
#[test]
fn non_converged_trim_is_a_typed_error_with_residuals() {
    // Both trim methods (coupled, the default, and nested) honour the bound.
    for method in ["coupled", "nested"] {
        let mut doc = paper();
        doc["settings"] = serde_json::json!({"trim": {"max_iterations": 1, "method": method}});
        match job::run(&doc, None, &mut NullObserver) {
            Err(job::JobError::Numerical { code, details, .. }) => {
                assert_eq!(code, "trim-not-converged", "{method}");
                let r = details["residual"].as_array().unwrap();
                assert_eq!(
                    r.len(),
                    6,
                    "five equilibrium residuals and the inflow residual"
                );
                assert!(r.iter().all(|v| v.as_f64().unwrap().is_finite()));
                assert_eq!(details["iterations"], 1, "{method}");
            }
            other => panic!("{method}: expected a trim failure, got {other:?}"),
        }
    }
    // Non-physical flight conditions are rejected before any computation, by field.
    let mut bad = paper();
    bad["flight"]["advance_ratio"] = serde_json::json!(-0.2);
    let e = job::validate(&bad).unwrap_err();
    assert_eq!(e.errors[0].path, "/flight/advance_ratio");
}
