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
//! All three come from one evaluation of A in [`Dual64`] per design direction (modal tangent,
//! dx/dD and dξ/dD of [`super::response`]): the state tangents ∂F/∂p, ∂F/∂ṗ are the
//! hand-chained ones of the tangent-only force path
//! ([`crate::response::rotor::RotorSystem::force_tangent_into`]) evaluated in that scalar, and
//! the stage matrices are evaluated in parallel batches ([`crate::parallel`]). The sensitivity ODE
//! d/dψ S = A S + (dA/dD) Φ is integrated on the RK4 stages of the monodromy matrix
//! ([`crate::stability::monodromy_with_sensitivities`]), and dσ follows from the left and right
//! eigenvectors ([`crate::stability::mode_sensitivities`]).

use super::modal::ModalTangent;
use super::response::TrimmedTangent;
use crate::analysis::{
    flight_condition, linear_matrix_from_tangents, stability_index, stability_mass_inverse,
    AnalysisError, Case, TrimmedResponse,
};
use crate::response::fet::FetSolution;
use crate::response::rotor::ForceTangent;
use crate::response::rotor::{FlightCondition, ModalModel, RotorSystem};
use crate::scalar::lift_vector;
use crate::stability::{
    floquet_eigen, identify_modes, mode_sensitivities, monodromy_with_sensitivities, FloquetMode,
    ModalCoordinate, ModeSensitivity, PeriodicSystem, PeriodicSystemSensitivity,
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

    let models: Vec<ModalModel<Dual64>> =
        crate::parallel::map(modal.len(), |k| ModalTangent::lift(model, Some(&modal[k])));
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

    let mut lin = RotorSensitivity {
        system: &system,
        index: &index,
        mass_inv: &mass_inv,
        response,
        systems: &systems,
        inverses: &inverses,
        tangents: &tangents,
    };
    let settings = crate::analysis::floquet_settings(case, model, &index)?;
    let mono = monodromy_with_sensitivities(&mut lin, &settings)?;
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

/// The linearized rotor with its design derivatives: A(ψ) and, for each design direction k,
/// ∂A/∂D_k from one evaluation of A in [`Dual64`] along the direction (its real part is A).
struct RotorSensitivity<'a, 'm> {
    system: &'a RotorSystem<'m>,
    index: &'a [usize],
    mass_inv: &'a DMatrix<f64>,
    response: &'a FetSolution,
    systems: &'a [RotorSystem<'m, Dual64>],
    inverses: &'a [DMatrix<Dual64>],
    tangents: &'a [FetSolution],
}

/// The reusable buffers of one thread's evaluations.
struct Buffers {
    f64_tangent: ForceTangent<f64>,
    dual_tangents: Vec<ForceTangent<Dual64>>,
    a_dual: DMatrix<Dual64>,
}

impl RotorSensitivity<'_, '_> {
    fn buffers(&self) -> Buffers {
        let dim = 2 * self.index.len();
        Buffers {
            f64_tangent: ForceTangent::new(self.system),
            dual_tangents: self.systems.iter().map(ForceTangent::new).collect(),
            a_dual: DMatrix::zeros(dim, dim),
        }
    }

    /// A(ψ) and ∂A/∂D_k at ψ: the tangent-only force path of the stability analysis
    /// ([`RotorSystem::force_tangent_into`], bitwise the tangents of `force_generic`) in
    /// [`Dual64`] per direction, with the state lifted along that direction's dξ/dD.
    fn evaluate(&self, buf: &mut Buffers, psi: f64, a: &mut DMatrix<f64>, da: &mut [DMatrix<f64>]) {
        let (p, pd) = self.response.state(psi);
        if self.systems.is_empty() {
            let t = &mut buf.f64_tangent;
            self.system.force_tangent_into(psi, &p, &pd, t);
            linear_matrix_from_tangents(self.index, self.mass_inv, t.df_dp(), t.df_dpdot(), a);
            return;
        }
        for (k, (sys_k, t)) in self.systems.iter().zip(&mut buf.dual_tangents).enumerate() {
            let (dp, dpd) = self.tangents[k].state(psi);
            let pk = lift_vector::<Dual64>(&p, Some(&dp));
            let pdk = lift_vector::<Dual64>(&pd, Some(&dpd));
            sys_k.force_tangent_into(psi, &pk, &pdk, t);
            let ak = &mut buf.a_dual;
            linear_matrix_from_tangents(self.index, &self.inverses[k], t.df_dp(), t.df_dpdot(), ak);
            if k == 0 {
                // The real part of a dual evaluation is A itself (same arithmetic).
                for (dst, v) in a.iter_mut().zip(ak.iter()) {
                    *dst = v.re;
                }
            }
            for (dst, v) in da[k].iter_mut().zip(ak.iter()) {
                *dst = v.eps;
            }
        }
    }
}

impl PeriodicSystem for RotorSensitivity<'_, '_> {
    fn dim(&self) -> usize {
        2 * self.index.len()
    }
    fn fill(&mut self, psi: f64, a: &mut DMatrix<f64>) {
        let mut buf = self.buffers();
        let mut da = vec![DMatrix::zeros(a.nrows(), a.ncols()); self.systems.len()];
        self.evaluate(&mut buf, psi, a, &mut da);
    }
}

impl PeriodicSystemSensitivity for RotorSensitivity<'_, '_> {
    fn n_params(&self) -> usize {
        self.systems.len()
    }
    fn fill_with_derivatives(&mut self, psi: f64, a: &mut DMatrix<f64>, da: &mut [DMatrix<f64>]) {
        let mut buf = self.buffers();
        self.evaluate(&mut buf, psi, a, da);
    }
    /// In contiguous chunks on rayon's pool, one set of buffers per chunk, as
    /// [`crate::analysis::LinearizedRotor`]'s `fill_all`: every matrix is the one
    /// `fill_with_derivatives` gives.
    fn fill_all_with_derivatives(
        &mut self,
        psis: &[f64],
        a: &mut [DMatrix<f64>],
        da: &mut [Vec<DMatrix<f64>>],
    ) {
        let this = &*self;
        let mut pairs: Vec<(&mut DMatrix<f64>, &mut Vec<DMatrix<f64>>)> =
            a.iter_mut().zip(da.iter_mut()).collect();
        crate::parallel::for_each_chunk(
            psis,
            &mut pairs,
            || this.buffers(),
            |buf, &psi, (aj, daj)| this.evaluate(buf, psi, aj, daj),
        );
    }
}
