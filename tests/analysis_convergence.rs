//! T5.3 (PHYSICS.md §5.6): convergence of the paper case's six 4/rev hub loads with the number
//! of time elements and of modes, and the independent cross-check of the FET response by
//! harmonic balance on the same nonlinear-aerodynamics blade system (§5.5).
//!
//! Reference: a convergence study. PHYSICS.md's rule sets the project default: the smallest
//! N_t whose next refinement changes every 4/rev load by less than 1 % (components below 2 % of
//! the largest force or moment ignored). Measured (this test prints the table): N_t = 4 is off
//! by 71 % (F_z), 6 by 7.9 %, 8 by 1.2 % (M_z), 12 by 0.06 % against N_t = 16, so the rule
//! picks N_t = 12 at the paper's design. The default (`spec::analysis::DEFAULT_TIME_ELEMENTS`) is
//! 16 because N_t = 12 has a false resonance near the axial mode (the last test here). Modes:
//! 8 → 10 changes them by ≤ 2.2 %.

use rotoropt::analysis::{self, flight_condition, modal_model, trimmed_response};
use rotoropt::loads::force_summation::root_loads;
use rotoropt::loads::hub::hub_harmonics;
use rotoropt::response::harmonic::{solve_harmonic, HarmonicSettings};
use rotoropt::response::rotor::RotorSystem;
use serde_json::Value;

fn paper_case(time_elements: usize) -> analysis::Case {
    let mut doc: Value =
        serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap();
    doc["discretization"]["time_elements"] = time_elements.into();
    rotoropt::spec::analysis::case_from_job(&doc).unwrap().1
}

fn loads_4p(case: &analysis::Case) -> [f64; 6] {
    let (model, _) = modal_model(&case.blade, &case.settings).unwrap();
    trimmed_response(case, &model)
        .unwrap()
        .hub
        .amplitude
        .to_array()
}

/// Relative change per component, ignoring components below 2 % of the largest of their kind.
fn rel_change(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    let fmax = b[..3].iter().cloned().fold(0.0, f64::max);
    let mmax = b[3..].iter().cloned().fold(0.0, f64::max);
    (0..6)
        .filter(|&i| b[i] > 0.02 * if i < 3 { fmax } else { mmax })
        .map(|i| ((a[i] - b[i]) / b[i]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn hub_loads_converge_with_time_elements() {
    let nts = [4usize, 6, 8, 12, 16];
    let loads: Vec<[f64; 6]> = nts.iter().map(|&n| loads_4p(&paper_case(n))).collect();
    let finest = loads[loads.len() - 1];
    for (n, l) in nts.iter().zip(&loads) {
        println!(
            "N_t = {n:2}: {:?}  max change vs N_t = 16: {:.4}",
            l,
            rel_change(l, &finest)
        );
    }
    // The rule: the first N_t whose next refinement changes every load by < 1 %.
    let chosen = (0..nts.len() - 1)
        .find(|&k| rel_change(&loads[k], &loads[k + 1]) < 0.01)
        .map(|k| nts[k])
        .unwrap();
    assert_eq!(chosen, 12);
    assert!(rotoropt::spec::analysis::DEFAULT_TIME_ELEMENTS >= chosen);
    // Refinement converges monotonically toward the finest mesh.
    for k in 0..nts.len() - 2 {
        assert!(rel_change(&loads[k + 1], &finest) < rel_change(&loads[k], &finest));
    }
}

/// The modal basis (PHYSICS.md §5.1: 3 flap, 2 lag, 2 torsion, 1 axial) against a 10-mode basis
/// that adds the next lag and flap modes (3L at 9.8/rev, 4F): a convergence study. Measured: the
/// six 4/rev loads move by 0.5–2.2 % (F_y most), so the 8-mode basis is converged to about 2 %;
/// tolerance 3 %.
#[test]
fn hub_loads_converge_with_basis_modes() {
    let eight = paper_case(12);
    let mut ten = paper_case(12);
    ten.settings
        .trim_modes
        .extend(["3L".to_string(), "4F".to_string()]);
    let (a, b) = (loads_4p(&eight), loads_4p(&ten));
    let change = rel_change(&a, &b);
    println!("8 modes {a:?}\n10 modes {b:?}\nmax change {change:.4}");
    assert!(change < 0.03, "basis not converged: {change}");
    assert!(
        change > 0.0,
        "the extra modes must take part in the response"
    );
}

#[test]
fn fet_agrees_with_harmonic_balance_on_the_trimmed_blade() {
    let case = paper_case(12);
    let (model, _) = modal_model(&case.blade, &case.settings).unwrap();
    let trimmed = trimmed_response(&case, &model).unwrap();
    let flight = flight_condition(&case, &trimmed.trim_unknowns());
    let system = RotorSystem::new(&model, &flight);
    let hb = solve_harmonic(
        &system,
        &HarmonicSettings {
            harmonics: 12,
            ..Default::default()
        },
    )
    .unwrap();
    let n = case.settings.azimuth_samples;
    let loads: Vec<_> = (0..n)
        .map(|j| {
            let psi = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
            let (p, pd) = hb.state(psi);
            let pdd = hb.acceleration(psi); // exact in the Fourier basis
            root_loads(&system, psi, &p, &pd, &pdd, 0.0)
        })
        .collect();
    let hb4 = hub_harmonics(&loads, 4).unwrap().amplitude.to_array();
    let fet4 = trimmed.hub.amplitude.to_array();
    println!("FET N_t = 12: {fet4:?}\nHB  N_h = 12: {hb4:?}");
    // §5.5: the 4/rev hub loads of the two methods agree to about 1 % once both are converged.
    assert!(
        rel_change(&fet4, &hb4) < 0.01,
        "FET vs HB: {}",
        rel_change(&fet4, &hb4)
    );
}

/// J along θ₁ at (θ₁, 90°, 19.84°) on the uncoupled layup, 0.01° apart (the optimizer found a
/// +2.9 % spike at 28.10°). Cause (docs/forward_flight.md, "A false resonance of the time
/// mesh"): the periodic FET mesh of N_t = 12 has a spurious eigenvalue at 25.9/rev, and the
/// axial mode 1A of the trim basis sits at 25.86/rev there, so the 4/rev in-plane hub loads get
/// a false resonance. Reference: smoothness, measured by the second difference. At the default
/// N_t = 16 every |Δ²J|/J < 1e-5 (measured 2e-8); at N_t = 12 the spike is there (> 1 %), which
/// ties it to the time mesh and not to the aerodynamics or the trim.
#[test]
fn j_is_smooth_where_the_old_time_mesh_had_a_false_resonance() {
    let mut doc: Value =
        serde_json::from_str(include_str!("../examples/optimization_uncoupled.json")).unwrap();
    for k in ["design_variables", "constraints", "optimizer"] {
        doc.as_object_mut().unwrap().remove(k);
    }
    doc["kind"] = "analysis".into();
    let line = |nt: usize| -> Vec<f64> {
        (0..11)
            .map(|k| {
                let mut d = doc.clone();
                d["discretization"]["time_elements"] = nt.into();
                d["blade"]["spar"]["design_variables"] =
                    serde_json::json!({"theta1": 28.05 + 0.01 * k as f64, "theta2": 90.0, "theta3": 19.84});
                rotoropt::job::run(&d, None, &mut rotoropt::job::NullObserver).unwrap()["objective"]
                    .as_f64()
                    .unwrap()
            })
            .collect()
    };
    let worst_second_difference = |j: &[f64]| {
        j.windows(3)
            .map(|w| (w[0] - 2.0 * w[1] + w[2]).abs() / w[1])
            .fold(0.0, f64::max)
    };
    let fine = line(rotoropt::spec::analysis::DEFAULT_TIME_ELEMENTS);
    assert!(worst_second_difference(&fine) < 1e-5, "{fine:?}");
    let old = line(12);
    let chord = |j: &[f64], k: usize| j[0] + (j[10] - j[0]) * k as f64 / 10.0;
    let spike = (0..11)
        .map(|k| old[k] / chord(&old, k) - 1.0)
        .fold(0.0, f64::max);
    assert!(spike > 0.01, "N_t = 12 spike {spike}: {old:?}");
}
