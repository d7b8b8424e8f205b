//! Exact sensitivities (PHYSICS.md §9, T9.2–T9.4; the paper's Eq. 5) against central finite
//! differences of complete trimmed analyses, on the paper's case: Table 1 rotor, μ = 0.3,
//! C_T/σ = 0.07, the uncoupled spar of the paper's first study at its starting design
//! (θ₁, θ₂, θ₃) = (15°, 30°, 15°) (examples/optimization_uncoupled.json).
//!
//! Reference: central differences of analyses converged tightly (trim by full Newton to 1e-12,
//! FET to 1e-12, as §9.5 prescribes), Richardson-extrapolated from the steps h = 0.05° and
//! h/2: D = (4 D(h/2) − D(h))/3. The extrapolation matters: the plain central difference of J at
//! h = 0.05° is off by 6e-5 relative, at 0.025° by 1.5e-5 — the clean h² scaling of truncation
//! (the 4/rev amplitudes inside J are strongly curved), not of solver noise. Against the
//! extrapolated differences the exact derivatives agree to 1e-10…2e-8. Tolerance: relative 1e-6
//! (ten times tighter than the bound 1e-5), measured against the largest derivative of each quantity across the
//! variables so that a derivative that happens to be near zero is not held to a relative bound
//! it cannot meet.

use rotoropt::analysis::{modal_model_with_parts, stability, trimmed_response, Case};
use rotoropt::sensitivity::{analysis_sensitivities, AnalysisSensitivities};
use rotoropt::spec::analysis::case_from_job;
use serde_json::{json, Value};

const NAMES: [&str; 3] = ["theta1", "theta2", "theta3"];

mod numeric;

fn job(theta: [f64; 3]) -> Value {
    let mut v = numeric::analysis_job(include_str!("../examples/optimization_uncoupled.json"));
    for (n, t) in NAMES.iter().zip(theta) {
        v["blade"]["spar"]["design_variables"][n] = json!(t);
    }
    v
}

fn tight(case: &mut Case) {
    case.settings.trim.tolerance = 1e-12;
    case.settings.trim.full_newton = true;
    case.settings.trim.max_iterations = 60;
    case.settings.fet.tolerance = 1e-12;
}

/// What the optimizer needs from one analysis.
struct Outputs {
    objective: f64,
    frequencies: Vec<(String, f64)>,
    sigma_lag: f64,
    trim: Vec<f64>,
}

fn lag_sigma(modes: &[rotoropt::stability::FloquetMode]) -> f64 {
    modes
        .iter()
        .filter(|m| m.mode == "1L")
        .map(|m| m.real_part)
        .fold(f64::NEG_INFINITY, f64::max)
}

fn analyse(theta: [f64; 3]) -> Outputs {
    let (_, mut case, _) = case_from_job(&job(theta)).unwrap();
    tight(&mut case);
    let (model, modes, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let trimmed = trimmed_response(&case, &model).unwrap();
    let floquet = stability(&case, &model, &trimmed).unwrap();
    Outputs {
        objective: trimmed.objective,
        frequencies: modes
            .labels
            .iter()
            .cloned()
            .zip(modes.frequencies.iter().copied())
            .take(8)
            .collect(),
        sigma_lag: lag_sigma(&floquet),
        trim: trimmed.trim_unknowns(),
    }
}

fn exact(theta: [f64; 3]) -> (Outputs, AnalysisSensitivities) {
    let (job_spec, mut case, nd) = case_from_job(&job(theta)).unwrap();
    tight(&mut case);
    let derivs = job_spec
        .blade
        .stiffness_derivatives(&nd, case.blade.n_elements())
        .unwrap();
    assert_eq!(
        derivs.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
        NAMES
    );
    let (model, modes, parts) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let trimmed = trimmed_response(&case, &model).unwrap();
    let s = analysis_sensitivities(&case, &model, &modes, &parts, &trimmed, &derivs, true).unwrap();
    let st = s.stability.as_ref().unwrap();
    let out = Outputs {
        objective: trimmed.objective,
        frequencies: modes
            .labels
            .iter()
            .cloned()
            .zip(modes.frequencies.iter().copied())
            .take(8)
            .collect(),
        sigma_lag: lag_sigma(&st.modes),
        trim: trimmed.trim_unknowns(),
    };
    (out, s)
}

fn check(name: &str, exact: &[f64], fd: &[f64], tol: f64, failures: &mut Vec<String>) {
    let scale = exact.iter().chain(fd).fold(0.0_f64, |a, v| a.max(v.abs()));
    assert!(scale > 0.0, "{name}: all derivatives zero");
    for (k, (e, f)) in exact.iter().zip(fd).enumerate() {
        let err = (e - f).abs() / scale;
        eprintln!(
            "{name} d/d{}: exact {e:+.9e} fd {f:+.9e} rel {err:.1e}",
            NAMES[k]
        );
        if err > tol {
            failures.push(format!("{name} d/d{}: exact {e:e} vs fd {f:e}", NAMES[k]));
        }
    }
}

#[test]
fn sensitivities_match_central_differences_on_the_paper_case() {
    let theta = [15.0, 30.0, 15.0];
    let (base, s) = exact(theta);
    let h = 0.05;
    let central = |k: usize, step: f64| {
        let mut tp = theta;
        let mut tm = theta;
        tp[k] += step;
        tm[k] -= step;
        let (p, m) = (analyse(tp), analyse(tm));
        let d = |a: f64, b: f64| (a - b) / (2.0 * step);
        for (i, f) in p.frequencies.iter().enumerate() {
            assert_eq!(f.0, base.frequencies[i].0, "mode order kept");
        }
        let mut v = vec![d(p.objective, m.objective), d(p.sigma_lag, m.sigma_lag)];
        v.extend(
            p.frequencies
                .iter()
                .zip(&m.frequencies)
                .map(|(a, b)| d(a.1, b.1)),
        );
        v.extend(p.trim.iter().zip(&m.trim).map(|(a, b)| d(*a, *b)));
        v
    };
    // fd[k]: Richardson-extrapolated derivatives of [J, σ_1L, ω…, trim…] w.r.t. variable k.
    let fd: Vec<Vec<f64>> = (0..3)
        .map(|k| {
            let coarse = central(k, h);
            let fine = central(k, 0.5 * h);
            fine.iter()
                .zip(&coarse)
                .map(|(f, c)| (4.0 * f - c) / 3.0)
                .collect()
        })
        .collect();
    let column = |i: usize| -> Vec<f64> { fd.iter().map(|v| v[i]).collect() };
    let fd_j = column(0);
    let fd_sigma = column(1);
    let nf = base.frequencies.len();
    let fd_freq: Vec<Vec<f64>> = (0..nf).map(|i| column(2 + i)).collect();
    let fd_trim: Vec<Vec<f64>> = (0..6).map(|i| column(2 + nf + i)).collect();
    let tol = 1e-6;
    let mut failures = vec![];
    for (i, (label, _)) in base.frequencies.iter().enumerate() {
        check(
            &format!("omega_{label}"),
            &s.frequencies[i].1,
            &fd_freq[i],
            tol,
            &mut failures,
        );
    }
    for (i, f) in fd_trim.iter().enumerate() {
        let e: Vec<f64> = s.trim.iter().map(|t| t[i]).collect();
        check(&format!("trim_{i}"), &e, f, tol, &mut failures);
    }
    check("J", &s.objective, &fd_j, tol, &mut failures);
    let st = s.stability.as_ref().unwrap();
    let lag = st
        .modes
        .iter()
        .zip(&st.sensitivities)
        .filter(|(m, _)| m.mode == "1L")
        .max_by(|a, b| a.0.real_part.total_cmp(&b.0.real_part))
        .unwrap()
        .1;
    check("sigma_1L", &lag.d_real_part, &fd_sigma, tol, &mut failures);
    assert!(failures.is_empty(), "{failures:#?}");
    assert!((base.sigma_lag - lag_sigma(&st.modes)).abs() < 1e-12);
}

/// The `analysis` job contract (DESIGN.md §3.3): with `"sensitivities": true` the result carries
/// `sensitivities.objective`, `.frequencies`, `.damping` per design variable (per degree). Signs
/// are those verified against differences above at this design: raising any of the ±θ angles
/// toward 45° stiffens torsion (d ω_1T/dθ > 0) and lowers J.
#[test]
fn analysis_job_reports_sensitivities_per_degree() {
    let mut doc = job([15.0, 30.0, 15.0]);
    doc["sensitivities"] = json!(true);
    let r = rotoropt::job::run(&doc, None, &mut rotoropt::job::NullObserver).unwrap();
    let s = &r["sensitivities"];
    for n in NAMES {
        let dj = s["objective"][n].as_f64().unwrap();
        assert!(dj < 0.0 && dj.is_finite(), "dJ/d{n} = {dj}");
        assert!(s["frequencies"]["1T"][n].as_f64().unwrap() > 0.0);
        assert!(s["damping"]["1L"][n].as_f64().unwrap().is_finite());
        assert!(s["trim"]["theta0_deg"][n].as_f64().unwrap().is_finite());
    }
    // A blade without design variables has nothing to differentiate: a validation error that
    // names the member.
    let mut plain: Value =
        serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap();
    plain["sensitivities"] = json!(true);
    let e = rotoropt::job::run(&plain, None, &mut rotoropt::job::NullObserver).unwrap_err();
    assert!(e.to_string().contains("/sensitivities"), "{e}");
}
