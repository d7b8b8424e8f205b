//! T5.3 (PHYSICS.md §5.6): convergence of the paper case's six 4/rev hub loads with the number
//! of time elements and of modes, and the independent cross-check of the FET response by
//! harmonic balance on the same nonlinear-aerodynamics blade system (§5.5).
//!
//! Reference: a convergence study. PHYSICS.md's rule sets the project default: the smallest
//! N_t whose next refinement changes every 4/rev load by less than 1 % (components below 2 % of
//! the largest force or moment ignored). Measured (this test prints the table): N_t = 4 is off
//! by 71 % (F_z), 6 by 7.9 %, 8 by 1.2 % (M_z), 12 by 0.06 % against N_t = 16, so the default
//! is N_t = 12 (`spec::analysis::DEFAULT_TIME_ELEMENTS`). Modes: 8 → 10 changes them by ≤ 2.2 %.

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
    assert_eq!(chosen, rotoropt::spec::analysis::DEFAULT_TIME_ELEMENTS);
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
