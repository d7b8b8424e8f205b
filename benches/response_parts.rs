//! Where one trimmed response of the paper's case spends its time: the pieces the coupled trim
//! is built from, each timed alone at the converged trim (examples/optimization_uncoupled.json at
//! (15°, 30°, 15°), μ = 0.3, 8 modes, N_t = 12).
//!
//! - `force_value` / `force_tangent`: one rotor force F(ψ, p, ṗ), without and with its exact
//!   tangents ∂F/∂p, ∂F/∂ṗ (20 span points).
//! - `fet_residual` / `fet_assembly`: the FET weak-form residual R(ξ) alone, and with its
//!   Jacobian (N_t × 8 Gauss points of the force).
//! - `fet_factor` / `fet_factor_condensed`: factorization of the FET Jacobian (384 unknowns),
//!   dense LU and by condensation of the element interiors.
//! - `trimmed_response`: the whole cold-start coupled trim, for reference.
//! - `hub_loads`: root loads by force summation at the 64 azimuth samples, p̈ = M̄⁻¹F, and the
//!   fixed-frame harmonics (`analysis::hub_loads_of`, the trim residual's cost).
//! - `*_linear`: force and trimmed response with the linear structure instead of the default
//!   moderate-deflection terms (their cost).

use criterion::{criterion_group, criterion_main, Criterion};
use rotoropt::analysis::{
    flight_condition, hub_loads_of, modal_model_with_parts, trimmed_response,
};
use rotoropt::linalg::DenseLu;
use rotoropt::response::fet::{residual, PeriodicSystem};
use rotoropt::response::fet_factor::FetFactor;
use rotoropt::response::moderate::StructuralModel;
use rotoropt::response::rotor::RotorSystem;
use rotoropt::spec::analysis::case_from_job;
mod common;

use common::analysis_job;
use std::hint::black_box;

/// The paper's starting design (15°, 30°, 15°).
const PAPER_START: [f64; 3] = [15.0, 30.0, 15.0];

fn bench(c: &mut Criterion) {
    let (_, case, _) = case_from_job(&analysis_job(PAPER_START)).unwrap();
    let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let trimmed = trimmed_response(&case, &model).unwrap();
    let flight = flight_condition(&case, &trimmed.trim_unknowns());
    let system = RotorSystem::new(&model, &flight);
    let xi = trimmed.response.xi();
    let psi = 1.1;
    let (p, pd) = trimmed.response.state(psi);

    let mut g = c.benchmark_group("response_parts");
    g.bench_function("force_value", |b| {
        b.iter(|| system.force_value(black_box(psi), &p, &pd))
    });
    g.bench_function("force_tangent", |b| {
        b.iter(|| PeriodicSystem::force(&system, black_box(psi), &p, &pd))
    });
    g.bench_function("fet_residual", |b| {
        b.iter(|| residual(&system, &case.settings.fet, black_box(&xi), false).unwrap())
    });
    g.bench_function("fet_assembly", |b| {
        b.iter(|| residual(&system, &case.settings.fet, black_box(&xi), true).unwrap())
    });
    // The coupled trim keeps only a factorization of a nearby state: assemble J at the solution.
    let (_, jac) = residual(&system, &case.settings.fet, &xi, true).unwrap();
    g.bench_function("fet_factor", |b| {
        b.iter(|| DenseLu::new(black_box(&jac)).unwrap())
    });
    g.bench_function("fet_factor_condensed", |b| {
        b.iter(|| FetFactor::new(black_box(&jac), 8, case.settings.fet.time_elements).unwrap())
    });
    g.bench_function("trimmed_response", |b| {
        b.iter(|| trimmed_response(black_box(&case), &model).unwrap())
    });
    g.bench_function("hub_loads", |b| {
        b.iter(|| hub_loads_of(&case, &system, black_box(&trimmed.response)).unwrap())
    });

    // The same pieces with the linear structure (`settings.structure = "linear"`): what the
    // moderate-deflection terms cost.
    let mut linear_case = case.clone();
    linear_case.settings.structure = StructuralModel::Linear;
    let (linear_model, _, _) =
        modal_model_with_parts(&linear_case.blade, &linear_case.settings).unwrap();
    let linear_system = RotorSystem::new(&linear_model, &flight);
    g.bench_function("force_value_linear", |b| {
        b.iter(|| linear_system.force_value(black_box(psi), &p, &pd))
    });
    g.bench_function("force_tangent_linear", |b| {
        b.iter(|| PeriodicSystem::force(&linear_system, black_box(psi), &p, &pd))
    });
    g.bench_function("trimmed_response_linear", |b| {
        b.iter(|| trimmed_response(black_box(&linear_case), &linear_model).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
