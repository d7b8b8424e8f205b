//! Exact design derivatives of the Floquet exponents of the trimmed rotor (PHYSICS.md §9.4).
//!
//! The linearized system ż = A(ψ) z of [`crate::analysis::LinearizedRotor`] depends on the design
//! three ways: through the modal model, through the trim controls and inflow, and through the
//! periodic state p*(ψ) it is linearized about:
//!
//! ```text
//! dA/dD = ∂A/∂D + (∂A/∂p*)·dp*/dD + (∂A/∂x)·dx/dD
//! ```
//!
//! All three come from one evaluation of A in nested dual numbers: the outer [`Dual64`] carries
//! the design direction (modal tangent, dx/dD and dξ/dD of [`super::response`]), the inner
//! eleven-component dual of the force the state tangents ∂F/∂p, ∂F/∂ṗ. The sensitivity ODE
//! d/dψ S = A S + (dA/dD) Φ is integrated on the RK4 stages of the monodromy matrix
//! ([`crate::stability::monodromy_with_sensitivities`]), and dσ follows from the left and right
//! eigenvectors ([`crate::stability::mode_sensitivities`]).

use super::modal::ModalTangent;
use super::response::TrimmedTangent;
use crate::analysis::{
    flight_condition, linear_matrix, stability_index, stability_mass_inverse, AnalysisError, Case,
    TrimmedResponse,
};
use crate::response::fet::FetSolution;
use crate::response::rotor::{FlightCondition, ModalModel, RotorSystem};
use crate::scalar::lift_vector;
use crate::stability::{
    floquet_eigen, identify_modes, mode_sensitivities, monodromy_with_sensitivities, FloquetMode,
    FnSystemSensitivity, ModalCoordinate, ModeSensitivity,
};
use nalgebra::DMatrix;
use num_dual::Dual64;

/// Floquet modes of the trimmed rotor with their derivatives along each design direction.
#[derive(Debug, Clone)]
pub struct StabilitySensitivity {
    pub modes: Vec<FloquetMode>,
    pub sensitivities: Vec<ModeSensitivity>,
}

/// Floquet analysis with exact derivatives along the design directions whose modal tangents
/// and trimmed tangents are `modal[k]`, `trimmed_tangents[k]`.
pub fn stability_sensitivities(
    case: &Case,
    model: &ModalModel,
    trimmed: &TrimmedResponse,
    modal: &[ModalTangent],
    trimmed_tangents: &[TrimmedTangent],
) -> Result<StabilitySensitivity, AnalysisError> {
    let labels = &case.settings.stability_modes;
    let index = stability_index(model, labels)?;
    let x = trimmed.trim_unknowns();
    let flight = flight_condition(case, &x);
    let system = RotorSystem::new(model, &flight);
    let mass_inv = stability_mass_inverse(&system, &index)?;
    let response = &trimmed.response;

    let models: Vec<ModalModel<Dual64>> = modal
        .iter()
        .map(|t| ModalTangent::lift(model, Some(t)))
        .collect();
    let flights: Vec<FlightCondition<Dual64>> = trimmed_tangents
        .iter()
        .map(|t| {
            let xd: Vec<Dual64> = x
                .iter()
                .zip(&t.unknowns)
                .map(|(v, d)| Dual64::new(*v, *d))
                .collect();
            flight_condition(case, &xd)
        })
        .collect();
    let systems: Vec<RotorSystem<'_, Dual64>> = models
        .iter()
        .zip(&flights)
        .map(|(m, f)| RotorSystem::new(m, f))
        .collect();
    let inverses = systems
        .iter()
        .map(|s| stability_mass_inverse(s, &index))
        .collect::<Result<Vec<_>, _>>()?;
    let tangents: Vec<FetSolution> = trimmed_tangents
        .iter()
        .map(|t| response.with_nodes(&t.xi))
        .collect();

    let n = index.len();
    let n_params = modal.len();
    let mut lin = FnSystemSensitivity::new(
        2 * n,
        n_params,
        |psi: f64, a: &mut DMatrix<f64>, da: &mut [DMatrix<f64>]| {
            let (p, pd) = response.state(psi);
            if n_params == 0 {
                a.copy_from(&linear_matrix(&system, &index, &mass_inv, psi, &p, &pd));
                return;
            }
            for k in 0..n_params {
                let (dp, dpd) = tangents[k].state(psi);
                let pk = lift_vector::<Dual64>(&p, Some(&dp));
                let pdk = lift_vector::<Dual64>(&pd, Some(&dpd));
                let ak = linear_matrix(&systems[k], &index, &inverses[k], psi, &pk, &pdk);
                if k == 0 {
                    // The real part of a dual evaluation is A itself (same arithmetic).
                    a.copy_from(&ak.map(|v| v.re));
                }
                da[k].copy_from(&ak.map(|v| v.eps));
            }
        },
    );
    let mono = monodromy_with_sensitivities(&mut lin, &case.settings.floquet)?;
    let eig = floquet_eigen(&mono.phi)?;
    let coords: Vec<ModalCoordinate> = index
        .iter()
        .map(|&i| ModalCoordinate::new(model.labels[i].clone(), model.frequencies[i]))
        .collect();
    let modes = identify_modes(&eig, &coords)?;
    let sensitivities = mode_sensitivities(&eig, &modes, &mono.dphi)?;
    Ok(StabilitySensitivity {
        modes,
        sensitivities,
    })
}
