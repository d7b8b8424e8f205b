//! The rotor force F(ψ, p, ṗ) with its exact tangents ∂F/∂p, ∂F/∂ṗ, hand-chained
//! (`force_tangent`, what the FET uses) against the eleven-component dual reference
//! (`force_tangent_dual_reference`), the tangents alone into reused buffers
//! (`force_tangent_only`, what the Floquet analysis uses), and F alone (`force_value`), at the
//! converged trim of the paper's case (examples/optimization_uncoupled.json at
//! (15°, 30°, 15°), μ = 0.3, 8 modes, 20 span points, ψ = 1.1), the same state as
//! benches/response_parts.rs.
//!
//! `pitch_value_f64` / `pitch_value_dual`: the pitch interpolant K̄(θ_c) alone at the control
//! pitch of ψ = 1.1 (8 × 8, 17 nodes), in f64 and in Dual64 (nodal values and θ with tangents);
//! `pitch_value_node_f64`: the same exactly on a node (the snapping branch).

use criterion::{criterion_group, criterion_main, Criterion};
use num_dual::Dual64;
use rotoropt::analysis::{flight_condition, modal_model_with_parts, trimmed_response};
use rotoropt::response::rotor::{ForceTangent, RotorSystem};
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
    let psi = 1.1;
    let (p, pd) = trimmed.response.state(psi);

    let mut g = c.benchmark_group("force");
    g.bench_function("force_value", |b| {
        b.iter(|| system.force_value(black_box(psi), &p, &pd))
    });
    g.bench_function("force_tangent", |b| {
        b.iter(|| system.force_generic(black_box(psi), &p, &pd))
    });
    // The stability path's tangents only, into reused buffers (what the Floquet transition
    // evaluates at every RK4 stage point).
    let mut tangent = ForceTangent::new(&system);
    g.bench_function("force_tangent_only", |b| {
        b.iter(|| system.force_tangent_into(black_box(psi), &p, &pd, &mut tangent))
    });
    g.bench_function("force_tangent_dual_reference", |b| {
        b.iter(|| system.force_generic_dual_reference(black_box(psi), &p, &pd))
    });

    let (tc, _, _) = flight.control_pitch(psi);
    let slopes: Vec<_> = model
        .stiffness
        .node_values()
        .iter()
        .map(|v| v.map(|x| 0.1 * x))
        .collect();
    let dual = model.stiffness.lift::<Dual64>(Some(&slopes));
    let tc_dual = Dual64::new(tc, 0.3);
    let node = model.stiffness.nodes()[5];
    g.bench_function("pitch_value_f64", |b| {
        b.iter(|| model.stiffness.value(black_box(tc)))
    });
    g.bench_function("pitch_value_node_f64", |b| {
        b.iter(|| model.stiffness.value(black_box(node)))
    });
    g.bench_function("pitch_value_dual", |b| {
        b.iter(|| dual.value(black_box(tc_dual)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
