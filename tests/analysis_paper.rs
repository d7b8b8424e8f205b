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

/// A very stiff blade (EI and GJ × 1000, the hardening issue's case: 2T near 420/rev) used to
/// make the fixed 360-step RK4 diverge and lose the whole analysis. The step now follows the
/// highest retained modal frequency, h·ω_max < 0.5 (PHYSICS.md §8.2), and the result at that
/// step passes a step-halving check on the modes the step resolves well (h·ω < 0.25): doubling
/// the steps moves their decay rates by < 1e-4 /rev and their frequencies by < 1e-5 relative,
/// and the lightly damped lag modes that the stability constraint reads by < 1e-6 /rev.
///
/// The modes near the bound are stable but not converged: RK4's amplification of an undamped
/// oscillation is |R(iy)| ≈ 1 − y⁶/144 per step (y = h·ω), an artificial decay of
/// ≈ N·y⁶/(144·2π) /rev. At y = 0.45 over the 5,770 steps this blade gets, that is 0.05 /rev,
/// and 2T's σ moves from −0.517 to −0.469 when the steps are doubled (recorded in
/// docs/stability.md).

#[test]
fn a_stiff_blade_gets_a_step_that_resolves_its_highest_mode() {
    let base = job::run(&paper(), None, &mut NullObserver).unwrap();
    let mut constants = serde_json::Map::new();
    for (k, v) in base["section"].as_object().unwrap() {
        if k.starts_with('K') || k.starts_with("E") || k.starts_with("G") {
            let factor = if ["EIy", "EIz", "GJ"].contains(&k.as_str()) {
                1000.0
            } else {
                1.0
            };
            constants.insert(k.clone(), serde_json::json!(v.as_f64().unwrap() * factor));
        }
    }
    let mut doc = paper();
    let blade = doc["blade"].as_object_mut().unwrap();
    blade.remove("spar");
    blade.insert("section_constants".into(), Value::Object(constants));
    let r = job::run(&doc, None, &mut NullObserver).unwrap();
    // The trim and the hub loads are there whatever the stability part did.
    assert!(num(&r, "/objective") > 0.0);
    assert!(r["trim"]["theta0_deg"].is_number());
    let steps = num(&r, "/stability/steps_per_rev");
    let w_max = r["stability"]["modes"]
        .as_array()
        .expect("the stability part succeeded")
        .iter()
        .map(|m| num(m, "/frequency_per_rev"))
        .fold(0.0, f64::max);
    assert!(w_max > 100.0, "a stiff blade: ω_max = {w_max}/rev");
    assert!(
        2.0 * std::f64::consts::PI / steps * w_max < 0.5,
        "{steps} steps for {w_max}/rev"
    );
    let mut doubled = doc.clone();
    doubled["settings"] = serde_json::json!({"floquet": {"steps_per_period": 2 * steps as usize}});
    let r2 = job::run(&doubled, None, &mut NullObserver).unwrap();
    for (a, b) in r["stability"]["modes"]
        .as_array()
        .unwrap()
        .iter()
        .zip(r2["stability"]["modes"].as_array().unwrap())
    {
        let (s1, s2) = (num(a, "/real_part"), num(b, "/real_part"));
        let (w1, w2) = (num(a, "/frequency_per_rev"), num(b, "/frequency_per_rev"));
        assert!(s1.is_finite() && w1.is_finite(), "{a}");
        if 2.0 * std::f64::consts::PI / steps * w1 < 0.25 {
            assert!((s1 - s2).abs() < 1e-4, "{}: {s1} against {s2}", a["mode"]);
            assert!(
                (w1 - w2).abs() < 1e-5 * w2,
                "{}: {w1} against {w2}",
                a["mode"]
            );
        }
        if a["mode"].as_str().unwrap().ends_with('L') {
            assert!((s1 - s2).abs() < 1e-6, "{}: {s1} against {s2}", a["mode"]);
        }
    }
}

/// A stability part that cannot be computed is reported beside the trim and hub loads, as a
/// typed error, instead of failing the analysis: here the highest mode of the paper's blade
/// (2T near 13/rev) needs more steps than a cap of 100 allows.
#[test]
fn a_failed_stability_part_keeps_the_trim() {
    let mut doc = paper();
    doc["settings"] =
        serde_json::json!({"floquet": {"steps_per_period": 50, "max_steps_per_period": 100}});
    let r = job::run(&doc, None, &mut NullObserver).unwrap();
    assert!(num(&r, "/objective") > 0.0);
    assert!(r["trim"]["theta0_deg"].is_number());
    let e = &r["stability"]["error"];
    assert_eq!(e["code"], "stability-step-limit", "{}", r["stability"]);
    assert_eq!(e["details"]["mode"], "2T", "{e}");
    assert!(
        e["details"]["required_steps"].as_u64().unwrap() > 100,
        "{e}"
    );
    assert!(e["message"]
        .as_str()
        .unwrap()
        .contains("settings.stability_modes"));
    assert!(r["warnings"][0].as_str().unwrap().starts_with("stability"));
}
