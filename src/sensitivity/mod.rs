//! Exact sensitivities of the objective, the frequencies and the Floquet exponents with respect
//! to the ply-angle design variables (PHYSICS.md §9; the paper's Eq. 5):
//!
//! ```text
//! dF/dθ = (∂F/∂D + ∂F/∂Y · ∂Y/∂D) · dD/dθ
//! ```
//!
//! with D the section stiffness (dD/dθ from the section stage's dual numbers, per degree), Y the
//! blade modes, the periodic response and the trim controls. Stage by stage:
//!
//! 1. [`crate::blade::tangent`]: dK_r, dM_r, dG_r, dR of the reduced blade and dφ, dω of its
//!    modes (Schur-complement and bordered-Nelson formulas).
//! 2. [`modal`]: d/dD of the modal model (modal matrices, pitch-interpolated stiffness, span
//!    shapes), liftable into dual numbers.
//! 3. [`response`]: implicit derivatives of the converged FET response and the coupled trim,
//!    then of the hub loads and J (§9.3, §9.5 rule 2).
//! 4. [`floquet`]: dA/dD along the trimmed tangent, the RK4 sensitivity ODE, dσ (§9.4).
//!
//! Nothing iterative is differentiated through; every partial derivative is an exact dual
//! evaluation or a closed form, so the results match central differences to the solvers'
//! tolerance (tests/sensitivities.rs).

pub mod floquet;
pub mod modal;
pub mod response;

use crate::analysis::{AnalysisError, Case, ModalParts, TrimmedResponse};
use crate::blade::{Modes, StiffnessDerivative};
use crate::response::rotor::ModalModel;
pub use floquet::{stability_sensitivities, StabilitySensitivity};
pub use modal::ModalTangent;
pub use response::{TrimmedState, TrimmedTangent};

/// Every sensitivity of one trimmed analysis, per unit of each design variable (per degree for
/// ply angles).
#[derive(Debug, Clone)]
pub struct AnalysisSensitivities {
    pub variables: Vec<String>,
    /// dJ/dθ_k.
    pub objective: Vec<f64>,
    /// dω/dθ_k (/rev) for each computed mode, in the order of the modes.
    pub frequencies: Vec<(String, Vec<f64>)>,
    /// d(θ₀, θ_1c, θ_1s, α_s, φ_s)/dθ_k (rad) and dλ/dθ_k.
    pub trim: Vec<[f64; response::TRIM_UNKNOWNS]>,
    /// Floquet modes and dσ, dζ, dω per mode (when asked).
    pub stability: Option<StabilitySensitivity>,
    /// The exact trim Jacobian ∂r/∂x at the solution (6 × 6), a warm start for a neighbouring
    /// design's trim.
    pub trim_jacobian: nalgebra::DMatrix<f64>,
    /// dξ/dx at fixed design (4N_t·n × 6), with `trim_jacobian` a warm start for the coupled trim.
    pub response_tangent: nalgebra::DMatrix<f64>,
}

/// The exact sensitivities of a trimmed analysis for the named section-stiffness derivatives,
/// computed on a pool thread ([`crate::parallel::on_pool`]).
pub fn analysis_sensitivities(
    case: &Case,
    model: &ModalModel,
    modes: &Modes,
    parts: &ModalParts,
    trimmed: &TrimmedResponse,
    derivatives: &[(String, StiffnessDerivative)],
    with_stability: bool,
) -> Result<AnalysisSensitivities, AnalysisError> {
    crate::parallel::on_pool(|| {
        let blade = &case.blade;
        let dks: Vec<_> = derivatives.iter().map(|(_, d)| d.clone()).collect();
        let d_freq = blade.frequency_derivatives_of(&parts.basis, modes, &dks)?;
        let frequencies = modes
            .labels
            .iter()
            .enumerate()
            .map(|(i, l)| (l.clone(), d_freq.row(i).iter().copied().collect()))
            .collect();
        // The directions are independent: on the pool, collected in order.
        let modal = crate::parallel::map(dks.len(), |v| {
            let per = blade.per_element(&dks[v], v)?;
            ModalTangent::new(blade, model, parts, &per)
        })
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?;
        let state = TrimmedState::new(case, model, trimmed)?;
        let (trim_jacobian, response_tangent, tangents) = state.design_tangents(&modal)?;
        let stability = if with_stability {
            Some(stability_sensitivities(
                case, model, trimmed, &modal, &tangents,
            )?)
        } else {
            None
        };
        Ok(AnalysisSensitivities {
            variables: derivatives.iter().map(|(n, _)| n.clone()).collect(),
            objective: tangents.iter().map(|t| t.objective).collect(),
            frequencies,
            trim: tangents.iter().map(|t| t.unknowns).collect(),
            stability,
            trim_jacobian,
            response_tangent,
        })
    })
}
