//! The paper's case (Table 1 rotor, uncoupled spar at (15°, 30°, 15°), μ = 0.3, C_T/σ = 0.07;
//! examples/optimization_uncoupled.json): what one optimization cycle costs.
//!
//! - `analysis/modal_model`: section constants already known; blade assembly at the basis pitch
//!   and at the 17 pitch-interpolation nodes, modes, modal model.
//! - `analysis/trimmed_response`: the coupled trim with the FET response and hub loads
//!   (the "one trimmed response" target, ≤ 10 ms), cold from the rigid-blade estimate.
//! - `analysis/trimmed_response_warm`: the same from a neighbouring design's trim (θ₁ + 1°) with
//!   its exact trim Jacobian and response tangent, as an optimization cycle starts it.
//! - `analysis/stability`: Floquet analysis about the trim.
//! - `gradient/exact`: dJ, dω (all modes), dσ for the 3 design variables (PHYSICS.md §9) on top
//!   of a completed analysis — the target is ≤ 0.5 × one analysis and ≥ 5× cheaper than
//!   central differences.
//! - `gradient/central_differences`: 2 × 3 complete analyses (section → modal model → trim →
//!   stability), the alternative the exact gradient replaces, measured in the same run.
//! - `trimmed_response_cost/ntN_modesM`: the cost table over N_t = 2, 4, 8 and 5, 8, 12 modes.
//! - `optimization/uncoupled_study`: the complete `optimization` job of
//!   examples/optimization_uncoupled.json with the default method (SQP, 9 starts).
//! - `optimization/uncoupled_study_one_start` / `_one_start_finite_difference`: SQP from the
//!   paper's start only, with exact gradients and with `"gradients": "finite_difference"` (the
//!   paper's measure of what exact sensitivities save for a complete optimization).
//! - `optimization/uncoupled_study_paper`: the paper's SAO (`"method": "paper"`).

use criterion::{criterion_group, criterion_main, Criterion};
use rotoropt::analysis::{
    modal_model_with_parts, stability, trimmed_response, trimmed_response_from, TrimStart,
    PAPER_TRIM_MODES,
};
use rotoropt::sensitivity::analysis_sensitivities;
use rotoropt::spec::analysis::case_from_job;
mod common;

use common::analysis_job;
use serde_json::{json, Value};
use std::hint::black_box;

/// One complete analysis from the job document: J and the 1L exponent.
fn full_analysis(theta: [f64; 3]) -> (f64, f64) {
    let (_, case, _) = case_from_job(&analysis_job(theta)).unwrap();
    let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let trimmed = trimmed_response(&case, &model).unwrap();
    let f = stability(&case, &model, &trimmed).unwrap();
    (trimmed.objective, f[0].real_part)
}

fn bench(c: &mut Criterion) {
    let theta = [15.0, 30.0, 15.0];
    let (spec, case, nd) = case_from_job(&analysis_job(theta)).unwrap();
    let derivs = spec
        .blade
        .stiffness_derivatives(&nd, case.blade.n_elements())
        .unwrap();
    let (model, modes, parts) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let trimmed = trimmed_response(&case, &model).unwrap();

    let mut g = c.benchmark_group("analysis");
    g.sample_size(20);
    g.bench_function("modal_model", |b| {
        b.iter(|| modal_model_with_parts(black_box(&case.blade), &case.settings).unwrap())
    });
    g.bench_function("trimmed_response", |b| {
        b.iter(|| trimmed_response(black_box(&case), &model).unwrap())
    });
    // Warm start the way an optimization does: the converged trim of a neighbouring design
    // (θ₁ one degree away) with its exact trim Jacobian and response tangent.
    let neighbour = {
        let (spec_n, case_n, nd_n) = case_from_job(&analysis_job([16.0, 30.0, 15.0])).unwrap();
        let derivs_n = spec_n
            .blade
            .stiffness_derivatives(&nd_n, case_n.blade.n_elements())
            .unwrap();
        let (model_n, modes_n, parts_n) =
            modal_model_with_parts(&case_n.blade, &case_n.settings).unwrap();
        let trimmed_n = trimmed_response(&case_n, &model_n).unwrap();
        let sens = analysis_sensitivities(
            &case_n, &model_n, &modes_n, &parts_n, &trimmed_n, &derivs_n, false,
        )
        .unwrap();
        TrimStart {
            unknowns: trimmed_n.trim_unknowns(),
            xi: trimmed_n.response.xi(),
            jacobian: Some(sens.trim_jacobian),
            response_tangent: Some(sens.response_tangent),
            factor: None,
        }
    };
    g.bench_function("trimmed_response_warm", |b| {
        b.iter(|| trimmed_response_from(black_box(&case), &model, Some(&neighbour)).unwrap())
    });
    g.bench_function("stability", |b| {
        b.iter(|| stability(black_box(&case), &model, &trimmed).unwrap())
    });
    g.bench_function("complete_from_job", |b| {
        b.iter(|| full_analysis(black_box(theta)))
    });
    g.finish();

    let mut g = c.benchmark_group("gradient");
    g.sample_size(10);
    let exact = |with_stability: bool| {
        analysis_sensitivities(
            black_box(&case),
            &model,
            &modes,
            &parts,
            &trimmed,
            &derivs,
            with_stability,
        )
        .unwrap()
    };
    g.bench_function("exact", |b| b.iter(|| exact(true)));
    g.bench_function("exact_without_stability", |b| b.iter(|| exact(false)));
    g.bench_function("central_differences", |b| {
        b.iter(|| {
            let h = 0.5;
            let mut d = [0.0; 3];
            for (k, dk) in d.iter_mut().enumerate() {
                let mut tp = theta;
                let mut tm = theta;
                tp[k] += h;
                tm[k] -= h;
                *dk = (full_analysis(tp).0 - full_analysis(tm).0) / (2.0 * h);
            }
            black_box(d)
        })
    });
    g.finish();

    // Cost table of one trimmed response (cold start) over time elements and basis modes.
    let mut g = c.benchmark_group("trimmed_response_cost");
    g.sample_size(10);
    for nt in [2usize, 4, 8] {
        for n_modes in [5usize, 8, 12] {
            let mut doc = analysis_job(theta);
            doc["discretization"]["time_elements"] = json!(nt);
            if n_modes > PAPER_TRIM_MODES.len() {
                // The paper's eight and the next four of the fan plot.
                let mut names: Vec<&str> = PAPER_TRIM_MODES.to_vec();
                names.extend(["3L", "4F", "5F", "3T"]);
                doc["settings"]["trim_modes"] = json!(names);
            }
            doc["discretization"]["trim_modes"] = json!(n_modes);
            let (_, case, _) = case_from_job(&doc).unwrap();
            let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
            g.bench_function(format!("nt{nt}_modes{n_modes}"), |b| {
                b.iter(|| trimmed_response(black_box(&case), &model).unwrap())
            });
        }
    }
    g.finish();

    let study: Value =
        serde_json::from_str(include_str!("../examples/optimization_uncoupled.json")).unwrap();
    let with = |optimizer: Value| {
        let mut d = study.clone();
        for (k, v) in optimizer.as_object().unwrap() {
            d["optimizer"][k] = v.clone();
        }
        d
    };
    let runs = [
        ("uncoupled_study", study.clone()),
        ("uncoupled_study_one_start", with(json!({"starts": 1}))),
        (
            "uncoupled_study_one_start_finite_difference",
            with(json!({"starts": 1, "gradients": "finite_difference"})),
        ),
        ("uncoupled_study_paper", with(json!({"method": "paper"}))),
    ];
    let mut g = c.benchmark_group("optimization");
    g.sample_size(10);
    for (name, doc) in &runs {
        g.bench_function(*name, |b| {
            b.iter(|| {
                rotoropt::job::run(black_box(doc), None, &mut rotoropt::job::NullObserver).unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
