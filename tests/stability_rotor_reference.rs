//! The Floquet analysis of the trimmed rotor ([`rotoropt::analysis::stability`]) against the
//! straightforward evaluation it was made faster than: A(ψ) from [`linear_matrix`] (the force
//! tangents of `RotorSystem::force_generic`, freshly allocated at every stage point) and the
//! classical RK4 of PHYSICS.md §8.2 with full 2n × 2n stage products, written out here.
//!
//! Case: the paper's (examples/optimization_uncoupled.json at (15°, 30°, 15°), μ = 0.3, 8 basis
//! modes, 7 stability modes, 360 steps). The fast path uses the same operations in the same
//! order, so Φ(2π) and the exponents are expected to be identical; the assertion allows
//! 1e-12 relative (the agreement required of the exponents).

use nalgebra::DMatrix;
use rotoropt::analysis::{
    flight_condition, linear_matrix, modal_model_with_parts, stability, stability_index,
    stability_mass_inverse, trimmed_response, LinearizedRotor,
};
use rotoropt::response::rotor::RotorSystem;
use rotoropt::spec::analysis::case_from_job;
use rotoropt::stability::{
    floquet_eigen, identify_modes, monodromy, ModalCoordinate, PeriodicSystem, PERIOD,
};
use serde_json::Value;

mod numeric;

fn job() -> Value {
    numeric::analysis_job(include_str!("../examples/optimization_uncoupled.json"))
}

/// Φ(2π) by classical RK4 with full matrix products, `fill(ψ)` giving A(ψ) (the transition
/// module's recursion, without its block products).
fn reference_monodromy(
    dim: usize,
    steps: usize,
    mut fill: impl FnMut(f64) -> DMatrix<f64>,
) -> DMatrix<f64> {
    let h = PERIOD / steps as f64;
    let mut phi = DMatrix::<f64>::identity(dim, dim);
    let mut a0 = fill(0.0);
    let z = || DMatrix::<f64>::zeros(dim, dim);
    let (mut k1, mut k2, mut k3, mut k4) = (z(), z(), z(), z());
    let axpy = |y: &mut DMatrix<f64>, c: f64, x: &DMatrix<f64>| {
        for (yi, xi) in y.as_mut_slice().iter_mut().zip(x.as_slice()) {
            *yi += c * xi;
        }
    };
    for i in 0..steps {
        let psi = i as f64 * h;
        let ah = fill(psi + 0.5 * h);
        let a1 = fill(psi + h);
        k1.gemm(1.0, &a0, &phi, 0.0);
        let mut y = phi.clone();
        axpy(&mut y, 0.5 * h, &k1);
        k2.gemm(1.0, &ah, &y, 0.0);
        y.copy_from(&phi);
        axpy(&mut y, 0.5 * h, &k2);
        k3.gemm(1.0, &ah, &y, 0.0);
        y.copy_from(&phi);
        axpy(&mut y, h, &k3);
        k4.gemm(1.0, &a1, &y, 0.0);
        let w = h / 6.0;
        axpy(&mut phi, w, &k1);
        axpy(&mut phi, 2.0 * w, &k2);
        axpy(&mut phi, 2.0 * w, &k3);
        axpy(&mut phi, w, &k4);
        a0 = a1;
    }
    phi
}

#[test]
fn trimmed_rotor_exponents_equal_the_reference_evaluation() {
    let (_, case, _) = case_from_job(&job()).unwrap();
    let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let trimmed = trimmed_response(&case, &model).unwrap();
    let settings = &case.settings.floquet;
    assert_eq!(settings.steps_per_period, 360);

    // Reference: allocation-per-call A(ψ) through force_generic, full RK4 products.
    let x = trimmed.trim_unknowns();
    let flight = flight_condition(&case, &x);
    let labels = &case.settings.stability_modes;
    let index = stability_index(&model, labels).unwrap();
    let system = RotorSystem::new(&model, &flight);
    let mass_inv = stability_mass_inverse(&system, &index).unwrap();
    let dim = 2 * index.len();
    let phi_ref = reference_monodromy(dim, settings.steps_per_period, |psi| {
        let (p, pd) = trimmed.response.state(psi);
        linear_matrix(&system, &index, &mass_inv, psi, &p, &pd)
    });
    let coords: Vec<ModalCoordinate> = index
        .iter()
        .map(|&i| ModalCoordinate::new(model.labels[i].clone(), model.frequencies[i]))
        .collect();
    let reference = identify_modes(&floquet_eigen(&phi_ref).unwrap(), &coords).unwrap();

    // The fast path's monodromy matrix itself.
    let mut lin = LinearizedRotor::new(&model, &flight, &trimmed.response, labels).unwrap();
    assert_eq!(lin.dim(), dim);
    let phi = monodromy(&mut lin, settings).unwrap().phi;
    let phi_diff = (&phi - &phi_ref).amax() / phi_ref.amax();

    let modes = stability(&case, &model, &trimmed).unwrap();
    assert_eq!(modes.len(), reference.len());
    let rel = |a: f64, b: f64| {
        if a == b {
            0.0
        } else {
            (a - b).abs() / b.abs()
        }
    };
    let mut worst = 0.0f64;
    for (m, r) in modes.iter().zip(&reference) {
        assert_eq!(m.mode, r.mode);
        for (a, b) in [
            (m.real_part, r.real_part),
            (m.frequency_per_rev, r.frequency_per_rev),
            (m.damping_ratio, r.damping_ratio),
        ] {
            let d = rel(a, b);
            assert!(d <= 1e-12, "{}: {a:e} vs reference {b:e} ({d:e})", m.mode);
            worst = worst.max(d);
        }
    }
    eprintln!(
        "{} modes: Φ(2π) max relative difference {phi_diff:e}; exponents, frequencies, \
         damping ratios worst relative difference {worst:e}",
        modes.len()
    );
}

/// The stage matrices are evaluated in parallel chunks (`LinearizedRotor::fill_all`, rayon's
/// pool): Φ(2π) must not depend on how many threads share them. Reference: the same analysis
/// in a one-thread pool; required agreement: exact (every A(ψ_k) is computed by the same
/// operations on the same inputs, whichever thread does it).
#[test]
fn monodromy_does_not_depend_on_the_thread_count() {
    let (_, case, _) = case_from_job(&job()).unwrap();
    let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let trimmed = trimmed_response(&case, &model).unwrap();
    let x = trimmed.trim_unknowns();
    let flight = flight_condition(&case, &x);
    let labels = &case.settings.stability_modes;
    let phi_with = |threads: usize| {
        numeric::in_pool(threads, || {
            let mut lin = LinearizedRotor::new(&model, &flight, &trimmed.response, labels).unwrap();
            monodromy(&mut lin, &case.settings.floquet).unwrap().phi
        })
    };
    let one = phi_with(1);
    for threads in [2, 3] {
        assert_eq!(phi_with(threads), one, "{threads} threads");
    }
}
