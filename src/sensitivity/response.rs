//! Implicit derivative of the trimmed periodic response, the hub loads and J (PHYSICS.md §9.3,
//! §9.5 rule 2; the ∂Y/∂D term of the paper's Eq. 5).
//!
//! At the converged state (ξ*, x*) the FET residual R(ξ, x, D) = 0 and the trim residual
//! r(ξ, x, D) = 0 (five equilibrium equations and the Glauert inflow equation, §7.3) hold. For
//! any direction v of (x, D), with the FET Jacobian J_ξ = ∂R/∂ξ already assembled at ξ*:
//!
//! ```text
//! w_v  = −J_ξ⁻¹ ∂R/∂v                     (the response change at fixed trim unknowns)
//! δr_v = ∂r/∂ξ · w_v + ∂r/∂v               (one dual evaluation of the hub loads along (w_v, v))
//! ```
//!
//! Doing this for the six trim unknowns gives the exact trim Jacobian J_x = [δr_{x_1} … δr_{x_6}]
//! (not the Broyden/finite-difference one the Newton iteration used), and for a design direction
//! D_k: dx/dD_k = −J_x⁻¹ δr_{D_k}, dξ/dD_k = w_{D_k} + Σ_i w_{x_i} dx_i/dD_k, and, since the hub
//! loads' tangent is linear in the direction, dH/dD_k = δH_{D_k} + Σ_i δH_{x_i} dx_i/dD_k.
//!
//! Every ∂/∂v above is the ε part of one evaluation in [`Dual64`]: the modal model lifted with
//! its [`ModalTangent`], the controls and inflow lifted with dx, the state with dξ. Neither the
//! FET Newton iteration nor the trim iteration is differentiated through.

use super::modal::ModalTangent;
use crate::analysis::{
    fet_control_derivative, flight_condition, trim_residual_of, AnalysisError, Case,
    TrimmedResponse,
};
use crate::loads::force_summation::root_loads_with_aero;
use crate::loads::hub::{hub_harmonics, RootLoads};
use crate::response::fet::{residual, residual_generic, FetError, FetSolution};
use crate::response::fet_factor::FetFactor;
use crate::response::rotor::{ModalModel, RotorSystem};
use crate::scalar::{cholesky_solve, lift_vector, tangents_of, with_tangents, Scalar};
use nalgebra::{DMatrix, DVector};
use num_dual::{Dual64, DualSVec64};
use std::sync::Arc;

/// Number of trim unknowns x = (θ₀, θ_1c, θ_1s, α_s, φ_s, λ).
pub const TRIM_UNKNOWNS: usize = 6;

/// First-order change of the hub loads' steady, N_b/rev cosine and sine parts (each
/// [F_x, F_y, F_z, M_x, M_y, M_z]) and of the trim residual.
#[derive(Debug, Clone, PartialEq)]
pub struct HubTangent {
    pub steady: [f64; 6],
    pub cos: [f64; 6],
    pub sin: [f64; 6],
    /// δr: five equilibrium residuals and the inflow residual.
    pub trim_residual: [f64; TRIM_UNKNOWNS],
}

impl HubTangent {
    fn combine(&mut self, other: &HubTangent, c: f64) {
        for i in 0..6 {
            self.steady[i] += c * other.steady[i];
            self.cos[i] += c * other.cos[i];
            self.sin[i] += c * other.sin[i];
            self.trim_residual[i] += c * other.trim_residual[i];
        }
    }
}

/// The total derivative of the trimmed solution along one design direction.
#[derive(Debug, Clone)]
pub struct TrimmedTangent {
    /// dx/dD (θ₀, θ_1c, θ_1s, α_s, φ_s in rad; λ).
    pub unknowns: [f64; TRIM_UNKNOWNS],
    /// dξ/dD (node-major nodal vector).
    pub xi: DVector<f64>,
    /// dH/dD (its `trim_residual` is ≈ 0: the trim stays satisfied).
    pub hub: HubTangent,
    /// dJ/dD (Eq. 3).
    pub objective: f64,
}

/// Root force and moment [x, y, z] at one azimuth sample, frame R.
type ForceMoment<T> = ([T; 3], [T; 3]);

/// (exact trim Jacobian S, response tangent dξ/dx, per-design-direction tangents).
pub type DesignTangents = (DMatrix<f64>, DMatrix<f64>, Vec<TrimmedTangent>);

/// The converged state and the factorized FET Jacobian, shared by all directions.
pub struct TrimmedState<'a> {
    case: &'a Case,
    model: &'a ModalModel,
    trimmed: &'a TrimmedResponse,
    x: Vec<f64>,
    xi: DVector<f64>,
    jacobian: Arc<FetFactor>,
}

impl<'a> TrimmedState<'a> {
    pub fn new(
        case: &'a Case,
        model: &'a ModalModel,
        trimmed: &'a TrimmedResponse,
    ) -> Result<Self, AnalysisError> {
        let singular = AnalysisError::Response(FetError::SingularJacobian { iteration: 0 });
        let response = &trimmed.response;
        let jacobian = match response.shared_factor() {
            Some(f) if response.jacobian_is_current() => f,
            _ => {
                // The solve ended on chord steps: the exact implicit derivative needs the
                // Jacobian at the solution itself (§9.5 rule 2).
                let x = trimmed.trim_unknowns();
                let flight = flight_condition(case, &x);
                let system = RotorSystem::new(model, &flight);
                let (_, j) = residual(&system, &case.settings.fet, &response.xi(), true)?;
                let n = model.labels.len();
                Arc::new(FetFactor::new(&j, n, response.time_elements).ok_or(singular)?)
            }
        };
        Ok(Self {
            case,
            model,
            trimmed,
            x: trimmed.trim_unknowns(),
            xi: trimmed.response.xi(),
            jacobian,
        })
    }

    fn lifted_unknowns(&self, dx: &[f64; TRIM_UNKNOWNS]) -> Vec<Dual64> {
        self.x
            .iter()
            .zip(dx)
            .map(|(v, d)| Dual64::new(*v, *d))
            .collect()
    }

    /// ∂R/∂v: the FET residual at (ξ*, x* + ε dx) with the modal model lifted by `tangent`.
    fn residual_tangent(
        &self,
        model: &ModalModel<Dual64>,
        dx: &[f64; TRIM_UNKNOWNS],
    ) -> Result<DVector<f64>, AnalysisError> {
        let flight = flight_condition(self.case, &self.lifted_unknowns(dx));
        let system = RotorSystem::new(model, &flight);
        let xi: DVector<Dual64> = lift_vector(&self.xi, None);
        let r = residual_generic(
            model.labels.len(),
            system.mass_matrix(),
            |psi, p, pd| system.force_value(psi, p, pd),
            &self.case.settings.fet,
            &xi,
        )?;
        Ok(r.map(|v| v.eps))
    }

    /// The root loads at every azimuth sample of the converged response lifted by `lift`
    /// (ψ, p, ṗ ↦ the state in T), with p̈ = M̄⁻¹F: force summation in the scalar of `system`.
    /// The samples are independent: in parallel ([`crate::parallel`]), collected in order; the
    /// force summation reuses the strip loads of F, as `analysis::hub_loads_of` does.
    fn sampled_root_loads<T: Scalar + Send + Sync>(
        &self,
        system: &RotorSystem<'_, T>,
        lift: impl Fn(f64, &DVector<f64>, &DVector<f64>) -> (DVector<T>, DVector<T>) + Sync,
    ) -> Result<Vec<ForceMoment<T>>, AnalysisError> {
        let response = &self.trimmed.response;
        let n = self.case.settings.azimuth_samples;
        crate::parallel::map(n, |j| {
            let psi = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
            let (p, pd) = response.state(psi);
            let (p, pd) = lift(psi, &p, &pd);
            let (f, samples) = system.force_value_with_aero(psi, &p, &pd);
            let f = DMatrix::from_column_slice(f.len(), 1, f.as_slice());
            let pdd = cholesky_solve(system.mass_matrix(), &f).ok_or(AnalysisError::Response(
                FetError::SingularJacobian { iteration: 0 },
            ))?;
            let pdd = DVector::from_column_slice(pdd.as_slice());
            Ok(root_loads_with_aero(
                system,
                psi,
                &pdd,
                &samples,
                self.case.blade.root_offset(),
            ))
        })
        .into_iter()
        .collect()
    }

    /// δH and δr from the root loads' tangents `eps` along a direction whose trim-unknown part
    /// is `dx`. The hub transformation and the harmonics are linear: they apply to the tangents;
    /// the values are the converged solution's own hub loads.
    fn hub_tangent_from(
        &self,
        eps: &[RootLoads],
        dx: &[f64; TRIM_UNKNOWNS],
    ) -> Result<HubTangent, AnalysisError> {
        let d = hub_harmonics(eps, self.case.n_blades)?;
        let (h, dh) = (self.trimmed.hub.steady.to_array(), d.steady.to_array());
        let steady: [Dual64; 6] = std::array::from_fn(|i| Dual64::new(h[i], dh[i]));
        let r = trim_residual_of(self.case, &self.lifted_unknowns(dx), &steady);
        Ok(HubTangent {
            steady: d.steady.to_array(),
            cos: d.cos.to_array(),
            sin: d.sin.to_array(),
            trim_residual: std::array::from_fn(|i| r[i].eps),
        })
    }

    /// δH and δr along (dξ, dx, model tangent): force summation over the azimuth samples in
    /// dual numbers, p̈ = M̄⁻¹F included.
    fn hub_tangent(
        &self,
        model: &ModalModel<Dual64>,
        dx: &[f64; TRIM_UNKNOWNS],
        dxi: &DVector<f64>,
    ) -> Result<HubTangent, AnalysisError> {
        let flight = flight_condition(self.case, &self.lifted_unknowns(dx));
        let system = RotorSystem::new(model, &flight);
        let tangent = self.trimmed.response.with_nodes(dxi);
        let loads = self.sampled_root_loads(&system, |psi, p, pd| {
            let (dp, dpd) = tangent.state(psi);
            (
                lift_vector::<Dual64>(p, Some(&dp)),
                lift_vector::<Dual64>(pd, Some(&dpd)),
            )
        })?;
        let eps: Vec<RootLoads> = loads
            .iter()
            .map(|(force, moment)| RootLoads {
                force: force.map(|v| v.eps),
                moment: moment.map(|v| v.eps),
            })
            .collect();
        self.hub_tangent_from(&eps, dx)
    }

    /// δH and δr along the six trim directions (dξ_i, e_i) at once: one force summation in
    /// [`DualSVec64`] with a tangent per direction instead of six in [`Dual64`]. The modal
    /// model does not depend on these directions, so it carries no tangents and its
    /// arithmetic costs what f64's does; the values are computed once instead of six times.
    fn trim_hub_tangents(
        &self,
        dxi: &[DVector<f64>; TRIM_UNKNOWNS],
    ) -> Result<Vec<HubTangent>, AnalysisError> {
        type D6 = DualSVec64<TRIM_UNKNOWNS>;
        let model = ModalTangent::lift_as::<D6>(self.model, None);
        let x: Vec<D6> = (0..TRIM_UNKNOWNS)
            .map(|i| D6::from_re(self.x[i]).derivative(i))
            .collect();
        let flight = flight_condition(self.case, &x);
        let system = RotorSystem::new(&model, &flight);
        let response = &self.trimmed.response;
        let tangents: Vec<FetSolution> = dxi.iter().map(|d| response.with_nodes(d)).collect();
        let loads = self.sampled_root_loads(&system, |psi, p, pd| {
            let states: Vec<_> = tangents.iter().map(|t| t.state(psi)).collect();
            // Entry j of the state with the j-th entries of the six tangents as its ε parts.
            let lifted = |v: &DVector<f64>, slope: &dyn Fn(usize, usize) -> f64| {
                DVector::from_fn(v.len(), |j, _| {
                    with_tangents(v[j], std::array::from_fn(|i| slope(i, j)))
                })
            };
            (
                lifted(p, &|i, j| states[i].0[j]),
                lifted(pd, &|i, j| states[i].1[j]),
            )
        })?;
        // Each component's six tangents read out once, then split by direction.
        let root_tangents: Vec<ForceMoment<[f64; TRIM_UNKNOWNS]>> = loads
            .iter()
            .map(|(force, moment)| {
                (
                    force.map(|v| tangents_of(&v)),
                    moment.map(|v| tangents_of(&v)),
                )
            })
            .collect();
        let per_direction = |i: usize| -> Vec<RootLoads> {
            root_tangents
                .iter()
                .map(|(force, moment)| RootLoads {
                    force: force.map(|t| t[i]),
                    moment: moment.map(|t| t[i]),
                })
                .collect()
        };
        (0..TRIM_UNKNOWNS)
            .map(|i| {
                let mut dx = [0.0; TRIM_UNKNOWNS];
                dx[i] = 1.0;
                self.hub_tangent_from(&per_direction(i), &dx)
            })
            .collect()
    }

    /// (w_v, δH_v) for one direction: the response change at fixed trim unknowns and the hub
    /// tangent along it.
    fn direction(
        &self,
        model: &ModalModel<Dual64>,
        dx: &[f64; TRIM_UNKNOWNS],
    ) -> Result<(DVector<f64>, HubTangent), AnalysisError> {
        let dr = self.residual_tangent(model, dx)?;
        let w = self.jacobian.solve(&(-dr)).ok_or(AnalysisError::Response(
            FetError::SingularJacobian { iteration: 0 },
        ))?;
        let hub = self.hub_tangent(model, dx, &w)?;
        Ok((w, hub))
    }

    /// The exact trim Jacobian ∂r/∂x (6 × 6, columns per unknown) with the response re-solved
    /// to first order, and the per-unknown (w, δH).
    #[allow(clippy::type_complexity)]
    pub fn trim_directions(
        &self,
    ) -> Result<(DMatrix<f64>, Vec<(DVector<f64>, HubTangent)>), AnalysisError> {
        // ∂R/∂x for all six unknowns in one closed-form pass (the controls enter the strip loads
        // like the elastic twist, the inflow like ẇ) instead of six dual-number residuals.
        let dr_dx = fet_control_derivative(self.case, self.model, &self.x, &self.xi)?;
        let singular = || AnalysisError::Response(FetError::SingularJacobian { iteration: 0 });
        let mut ws: [DVector<f64>; TRIM_UNKNOWNS] = std::array::from_fn(|_| DVector::zeros(0));
        for (i, w) in ws.iter_mut().enumerate() {
            *w = self
                .jacobian
                .solve(&(-dr_dx.column(i).into_owned()))
                .ok_or_else(singular)?;
        }
        let hubs = self.trim_hub_tangents(&ws)?;
        let mut jx = DMatrix::zeros(TRIM_UNKNOWNS, TRIM_UNKNOWNS);
        for (i, hub) in hubs.iter().enumerate() {
            for (r, v) in hub.trim_residual.iter().enumerate() {
                jx[(r, i)] = *v;
            }
        }
        Ok((jx, ws.into_iter().zip(hubs).collect()))
    }

    /// The exact trim Jacobian, the response tangent dξ/dx at fixed design (columns per trim
    /// unknown) and the total derivative of the trimmed solution along each design direction.
    pub fn design_tangents(
        &self,
        tangents: &[ModalTangent],
    ) -> Result<DesignTangents, AnalysisError> {
        let (jx, dirs) = self.trim_directions()?;
        let mut response_tangent = DMatrix::zeros(self.xi.len(), TRIM_UNKNOWNS);
        for (i, (w, _)) in dirs.iter().enumerate() {
            response_tangent.set_column(i, w);
        }
        let lu = jx.clone().lu();
        let amplitude = &self.trimmed.hub;
        // The lifted models of all directions at once, on the pool (each lift is sequential).
        let models = crate::parallel::map(tangents.len(), |k| {
            ModalTangent::lift(self.model, Some(&tangents[k]))
        });
        let mut out = Vec::with_capacity(tangents.len());
        for model in &models {
            let (mut xi, mut hub) = self.direction(model, &[0.0; TRIM_UNKNOWNS])?;
            let rhs = DVector::from_column_slice(&hub.trim_residual);
            let dx = lu.solve(&(-rhs)).ok_or_else(|| AnalysisError::Trim {
                message: "exact trim Jacobian is singular".into(),
                residual: self.trimmed.trim_residual.clone(),
                iterations: self.trimmed.trim_iterations,
            })?;
            for (i, (w, h)) in dirs.iter().enumerate() {
                xi.axpy(dx[i], w, 1.0);
                hub.combine(h, dx[i]);
            }
            let objective = objective_tangent(
                &amplitude.cos.to_array(),
                &amplitude.sin.to_array(),
                &hub.cos,
                &hub.sin,
            );
            out.push(TrimmedTangent {
                unknowns: std::array::from_fn(|i| dx[i]),
                xi,
                hub,
                objective,
            });
        }
        Ok((jx, response_tangent, out))
    }
}

/// dJ for J = ‖(A_Fx, A_Fy, A_Fz)‖ + ‖(A_Mx, A_My, A_Mz)‖, A_i = √(c_i² + s_i²) (Eq. 3, yaw
/// moment included): dA_i = (c_i dc_i + s_i ds_i)/A_i, d‖a‖ = a·da/‖a‖.
pub fn objective_tangent(c: &[f64; 6], s: &[f64; 6], dc: &[f64; 6], ds: &[f64; 6]) -> f64 {
    let mut total = 0.0;
    for group in [0..3, 3..6] {
        let mut norm_sq = 0.0;
        let mut dot = 0.0;
        for i in group {
            let a = c[i].hypot(s[i]);
            if a > 0.0 {
                let da = (c[i] * dc[i] + s[i] * ds[i]) / a;
                norm_sq += a * a;
                dot += a * da;
            }
        }
        if norm_sq > 0.0 {
            total += dot / norm_sq.sqrt();
        }
    }
    total
}
