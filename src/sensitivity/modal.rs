//! Exact design derivative of the modal model (PHYSICS.md §9.1–§9.2; the ∂/∂D of the modal
//! matrices in the paper's Eq. 5).
//!
//! The modal model of [`crate::analysis::modal_model`] is, with the basis Φ (mass-normalized
//! modes of the blade at the basis pitch) and the recovery map R:
//!
//! ```text
//! M̄_s = Φᵀ M_r Φ,   C̄ = Φᵀ G_r Φ,   K̄(θ_j) = Φᵀ K_r(θ_j) Φ (at each interpolation node),
//! S(x) = F(x) R Φ   (field rows at each span point)
//! ```
//!
//! so along one direction dK_sec, with the reduced tangents and dΦ of [`crate::blade::tangent`]:
//!
//! ```text
//! dM̄_s = dΦᵀ M Φ + Φᵀ dM Φ + Φᵀ M dΦ          (≈ 0: the basis stays mass-normalized)
//! dC̄   = dΦᵀ G Φ + Φᵀ dG Φ + Φᵀ G dΦ
//! dK̄_j = dΦᵀ K_j Φ + Φᵀ K_j dΦ + Φᵀ dK_j Φ
//! dS(x) = F(x) (dR Φ + R dΦ)
//! ```
//!
//! [`ModalTangent::lift`] turns the model and one tangent into a `ModalModel<Dual64>` whose ε
//! parts are these derivatives; the response, loads and stability code then differentiate
//! themselves in one dual evaluation.

use crate::analysis::{bending_block, bending_moment_shapes, AnalysisError, ModalParts};
use crate::blade::{mode_tangents, BladeModel};
use crate::response::moderate::ModeratePoint;
use crate::response::moderate_tensor::ModerateTensors;
use crate::response::rotor::{ModalModel, SpanPoint};
use crate::scalar::{lift_matrix, Scalar};
use nalgebra::{DMatrix, Matrix6};
use num_dual::Dual64;

/// d/dD of every design-dependent quantity of a [`ModalModel`] along one direction.
#[derive(Debug, Clone)]
pub struct ModalTangent {
    pub structural_mass: DMatrix<f64>,
    pub coriolis: DMatrix<f64>,
    /// dK̄ at each node of the pitch interpolant.
    pub stiffness_nodes: Vec<DMatrix<f64>>,
    /// dS at each span point (same order as the model's points).
    pub shapes: Vec<DMatrix<f64>>,
    /// d/dD of the moderate-deflection data at each span point, when the model has them.
    pub moderate: Option<Vec<ModerateTangent>>,
}

/// d/dD of one span point's [`ModeratePoint`] (§3.7):
/// d(K_b E₀Φ) = dK_b E₀Φ + K_b d(E₀Φ), dA = ∫(dS_v′ᵀS_v′ + S_v′ᵀdS_v′ + the same in w′).
#[derive(Debug, Clone)]
pub struct ModerateTangent {
    pub moment_shapes: DMatrix<f64>,
    pub bending: [f64; 3],
    pub foreshortening: DMatrix<f64>,
}

/// d(Φᵀ A Φ) = dΦᵀ A Φ + Φᵀ dA Φ + Φᵀ A dΦ.
fn congruence_tangent(
    phi: &DMatrix<f64>,
    dphi: &DMatrix<f64>,
    a: &DMatrix<f64>,
    da: &DMatrix<f64>,
) -> DMatrix<f64> {
    congruence_tangent_with(phi, dphi, a, phi.transpose() * (da * phi))
}

/// [`congruence_tangent`] with its middle term Φᵀ dA Φ already formed (`projected`).
fn congruence_tangent_with(
    phi: &DMatrix<f64>,
    dphi: &DMatrix<f64>,
    a: &DMatrix<f64>,
    projected: DMatrix<f64>,
) -> DMatrix<f64> {
    dphi.transpose() * (a * phi) + projected + phi.transpose() * (a * dphi)
}

impl ModalTangent {
    /// The tangent of the modal model built from `parts` for per-element dK_sec (nondimensional,
    /// per unit of the design variable).
    pub fn new(
        blade: &BladeModel,
        model: &ModalModel,
        parts: &ModalParts,
        dk_sec: &[Matrix6<f64>],
    ) -> Result<Self, AnalysisError> {
        let asm0 = &parts.basis;
        let phi = &parts.phi;
        let lam: Vec<f64> = model.frequencies.iter().map(|w| w * w).collect();
        let t0 = blade.reduced_tangent(asm0, dk_sec);
        let (dphi, _) = mode_tangents(asm0, &t0, phi, &lam)?;
        let structural_mass = congruence_tangent(phi, &dphi, &asm0.m, &t0.m);
        let coriolis = congruence_tangent(phi, &dphi, &asm0.g, &t0.g);
        // dK̄_j = dΦᵀ K_j Φ + Φᵀ K_j dΦ + Φᵀ dK_j Φ, the last term projected on the modes
        // element by element instead of through the full-DOF dK_j. The pitch nodes are
        // independent: on the pool.
        let stiffness_nodes = crate::parallel::map(parts.pitch_nodes.len(), |j| {
            let a = &parts.pitch_nodes[j];
            let shapes = &a.recovery * phi;
            let projected = blade.projected_stiffness_tangent(a.pitch, &shapes, dk_sec);
            congruence_tangent_with(phi, &dphi, &a.k, projected)
        });
        let dq = &t0.recovery * phi + &asm0.recovery * &dphi;
        let shapes = model
            .points
            .iter()
            .map(|pt| blade.field_of(&dq, pt.x))
            .collect();
        let moderate = if model.points.iter().any(|pt| pt.moderate.is_some()) {
            let q = &asm0.recovery * phi;
            let xs: Vec<f64> = model.points.iter().map(|pt| pt.x).collect();
            // dA = G + Gᵀ with G = ∫(dS_v′ᵀS_v′ + dS_w′ᵀS_w′).
            let halves = blade.slope_grams(&dq, &q, &xs);
            Some(
                model
                    .points
                    .iter()
                    .zip(halves)
                    .map(|(pt, half)| {
                        let e = blade.locate(pt.x).map_or(0, |(e, _)| e);
                        let k = &blade.elements()[e].props.stiffness;
                        let dk = &dk_sec[e];
                        let strains = blade.pitch_free_strains_of(&q, pt.x);
                        let dstrains = blade.pitch_free_strains_of(&dq, pt.x);
                        ModerateTangent {
                            moment_shapes: bending_moment_shapes(dk, &strains)
                                + bending_moment_shapes(k, &dstrains),
                            bending: bending_block(dk),
                            foreshortening: &half + half.transpose(),
                        }
                    })
                    .collect(),
            )
        } else {
            None
        };
        Ok(Self {
            structural_mass,
            coriolis,
            stiffness_nodes,
            shapes,
            moderate,
        })
    }

    /// The model with every design-dependent matrix carrying this tangent as its ε part
    /// (`None`: the model itself, with zero tangents).
    pub fn lift(model: &ModalModel, tangent: Option<&ModalTangent>) -> ModalModel<Dual64> {
        Self::lift_as(model, tangent)
    }

    /// [`Self::lift`] in any [`Scalar`] (its `lift` places the tangent).
    pub fn lift_as<T: Scalar>(model: &ModalModel, tangent: Option<&ModalTangent>) -> ModalModel<T> {
        let mut lifted = ModalModel {
            labels: model.labels.clone(),
            frequencies: model.frequencies.clone(),
            structural_mass: lift_matrix(
                &model.structural_mass,
                tangent.map(|t| &t.structural_mass),
            ),
            coriolis: lift_matrix(&model.coriolis, tangent.map(|t| &t.coriolis)),
            stiffness: model
                .stiffness
                .lift(tangent.map(|t| t.stiffness_nodes.as_slice())),
            points: model
                .points
                .iter()
                .enumerate()
                .map(|(k, pt)| SpanPoint {
                    x: pt.x,
                    weight: pt.weight,
                    mass: pt.mass,
                    km_sq: pt.km_sq,
                    km_diff: pt.km_diff,
                    builtin_pitch: pt.builtin_pitch,
                    shapes: lift_matrix(&pt.shapes, tangent.map(|t| &t.shapes[k])),
                    moderate: pt.moderate.as_ref().map(|md| {
                        let dmd = tangent.and_then(|t| t.moderate.as_ref()).map(|m| &m[k]);
                        ModeratePoint {
                            moment_shapes: lift_matrix(
                                &md.moment_shapes,
                                dmd.map(|d| &d.moment_shapes),
                            ),
                            bending: std::array::from_fn(|i| {
                                T::lift(md.bending[i], dmd.map_or(0.0, |d| d.bending[i]))
                            }),
                            foreshortening: lift_matrix(
                                &md.foreshortening,
                                dmd.map(|d| &d.foreshortening),
                            ),
                        }
                    }),
                })
                .collect(),
            moderate_tensors: None,
        };
        lifted.moderate_tensors = ModerateTensors::build(&lifted.points);
        lifted
    }
}
