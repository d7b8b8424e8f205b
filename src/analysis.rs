//! One complete forward-flight analysis: blade → modes → modal model → coupled trim with the
//! periodic response → force summation → 4/rev hub loads and J (DESIGN.md §1; PHYSICS.md §5–7).
//!
//! The trim unknowns are x = (θ₀, θ_1c, θ_1s, α_s, φ_s, λ): the five controls and attitudes of
//! §7.3 and the inflow ratio, solved together so that the rotor's own thrust sets the Glauert
//! inflow (residual λ − μ tanα_s − C_T/(2√(μ² + λ²)), §4.4) instead of a guessed C_T. Each
//! residual evaluation solves the FET response at those controls, warm-started from the previous
//! solution, and sums the blade loads over N_ψ azimuths into the steady and N_b/rev hub loads.

use crate::aero::airfoil::AirfoilSettings;
use crate::aero::inflow::{InflowField, InflowModel};
use crate::aero::strip::AeroConstants;
use crate::blade::{BladeError, BladeModel, Modes};
use crate::loads::force_summation::root_loads_with_aero;
use crate::loads::hub::{hub_harmonics, HubError, HubHarmonics, RootLoads};
use crate::loads::objective::objective;
use crate::response::fet::{
    residual as fet_residual, solve_with_factor, FetError, FetSettings, FetSolution,
};
use crate::response::fet_factor::FetFactor;
use crate::response::moderate::{ModeratePoint, StructuralModel};
use crate::response::moderate_tensor::ModerateTensors;
use crate::response::pitch::{PitchInterpolant, DEFAULT_NODES, DEFAULT_PITCH_RANGE};
use crate::response::rotor::{FlightCondition, ForceTangent, ModalModel, RotorSystem, SpanPoint};
use crate::trim::coupled::{CoupledProblem, CoupledStart};
use crate::trim::{self, TrimError, TrimMethod, TrimSettings, TrimVariables, Vehicle};
use nalgebra::{DMatrix, DMatrixView, DVector};
use num_dual::Dual64;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::sync::Arc;

/// The modes of the trim basis (PHYSICS.md §5.1: 3 flap, 2 lag, 2 torsion, 1 axial).
pub const PAPER_TRIM_MODES: [&str; 8] = ["1L", "1F", "2F", "2L", "1T", "3F", "2T", "1A"];

/// Numerical settings of a forward-flight analysis, with documented defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalysisSettings {
    /// Modes of the response basis, by name.
    pub trim_modes: Vec<String>,
    /// How many modes to compute before picking the basis by name.
    pub modes_computed: usize,
    /// Spanwise Gauss points per element for the loads.
    pub span_points_per_element: usize,
    /// Azimuth samples for force summation and hub harmonics (multiple of N_b, > 2·(N_b + 1)).
    pub azimuth_samples: usize,
    pub fet: FetSettings,
    pub trim: TrimSettings,
    /// Modes of the stability analysis, by name (the paper: the trim basis less the axial mode).
    pub stability_modes: Vec<String>,
    /// RK4 integration of the Floquet transition matrix.
    pub floquet: crate::stability::TransitionSettings,
    /// Linear structure (Option B) or with the moderate-deflection terms (§3.7) [PROJECT CHOICE].
    pub structure: StructuralModel,
}

impl Default for AnalysisSettings {
    fn default() -> Self {
        Self {
            trim_modes: PAPER_TRIM_MODES.iter().map(|s| s.to_string()).collect(),
            modes_computed: 24,
            span_points_per_element: 4,
            azimuth_samples: 64,
            fet: FetSettings::default(),
            trim: TrimSettings::default(),
            stability_modes: PAPER_TRIM_MODES
                .iter()
                .filter(|m| **m != "1A")
                .map(|s| s.to_string())
                .collect(),
            floquet: crate::stability::TransitionSettings::default(),
            structure: StructuralModel::default(),
        }
    }
}

/// Everything that defines one forward-flight analysis (nondimensional, §0.2).
#[derive(Debug, Clone)]
pub struct Case {
    pub blade: BladeModel,
    pub n_blades: usize,
    pub solidity: f64,
    pub aero: AeroConstants,
    pub airfoil: AirfoilSettings,
    pub inflow: InflowModel,
    /// The vehicle: weight, drag, CG, advance ratio, and the C_T ↔ load conversion.
    pub vehicle: Vehicle,
    pub settings: AnalysisSettings,
    /// Read between the long steps: a raised flag stops the analysis with
    /// [`AnalysisError::Cancelled`].
    pub cancel: crate::cancel::CancelFlag,
}

impl Case {
    /// `Err(Cancelled)` once the case's cancel flag is raised.
    pub fn check_cancelled(&self) -> Result<(), AnalysisError> {
        if self.cancel.is_raised() {
            Err(AnalysisError::Cancelled)
        } else {
            Ok(())
        }
    }
}

/// Why an analysis failed. Each variant carries the diagnostics a user needs.
#[derive(Debug, Clone, thiserror::Error)]
pub enum AnalysisError {
    #[error(transparent)]
    Blade(#[from] BladeError),
    #[error("mode `{label}` is not among the {computed} lowest modes; computed: {available:?}")]
    MissingMode {
        label: String,
        computed: usize,
        available: Vec<String>,
    },
    #[error("periodic response failed: {0}")]
    Response(#[from] FetError),
    /// The trim failed; `residual` holds the last residuals (forces/W, moments/W·R, inflow).
    #[error("{message}; last residuals {residual:?}")]
    Trim {
        message: String,
        residual: Vec<f64>,
        iterations: usize,
    },
    #[error(transparent)]
    Hub(#[from] HubError),
    #[error("mode `{label}` of the stability analysis is not in the trim basis {basis:?}")]
    StabilityMode { label: String, basis: Vec<String> },
    #[error("stability analysis failed: {0}")]
    Stability(#[from] crate::stability::StabilityError),
    #[error("control pitch {pitch_deg:.1}° leaves the modal stiffness table ({lo_deg:.0}°…{hi_deg:.0}°)")]
    PitchOutOfRange {
        pitch_deg: f64,
        lo_deg: f64,
        hi_deg: f64,
    },
    /// The highest stability mode needs more RK4 steps than allowed (PHYSICS.md §8.2:
    /// h·ω_max < 0.5).
    #[error("the stability mode {mode} at {frequency_per_rev:.1}/rev needs {required} RK4 steps per rev (h·ω < 0.5, PHYSICS.md §8.2), more than the {limit} allowed; drop it from settings.stability_modes or stiffen less")]
    StabilityStepLimit {
        mode: String,
        frequency_per_rev: f64,
        required: usize,
        limit: usize,
    },
    /// The case's cancel flag was raised.
    #[error("cancelled")]
    Cancelled,
}

impl AnalysisError {
    /// Stable kebab-case code.
    pub fn code(&self) -> &'static str {
        match self {
            AnalysisError::Blade(_) => "blade-numerical",
            AnalysisError::MissingMode { .. } => "mode-not-found",
            AnalysisError::Response(_) => "response-not-converged",
            AnalysisError::Trim { .. } => "trim-not-converged",
            AnalysisError::Hub(_) => "hub-loads",
            AnalysisError::PitchOutOfRange { .. } => "pitch-out-of-range",
            AnalysisError::StabilityMode { .. } => "mode-not-found",
            AnalysisError::Stability(_) => "stability-numerical",
            AnalysisError::StabilityStepLimit { .. } => "stability-step-limit",
            AnalysisError::Cancelled => "cancelled",
        }
    }
}

/// Pick the modes named in `labels` from `modes` (columns in the order given).
pub fn select_modes(
    modes: &Modes,
    labels: &[String],
) -> Result<(DMatrix<f64>, Vec<f64>), AnalysisError> {
    let mut cols = Vec::with_capacity(labels.len());
    let mut freqs = Vec::with_capacity(labels.len());
    for l in labels {
        let j =
            modes
                .labels
                .iter()
                .position(|m| m == l)
                .ok_or_else(|| AnalysisError::MissingMode {
                    label: l.clone(),
                    computed: modes.labels.len(),
                    available: modes.labels.clone(),
                })?;
        cols.push(modes.shapes.column(j).into_owned());
        freqs.push(modes.frequencies[j]);
    }
    Ok((DMatrix::from_columns(&cols), freqs))
}

/// The assemblies a modal model was built from: what its exact design derivatives need
/// ([`crate::sensitivity::modal`]).
#[derive(Debug, Clone)]
pub struct ModalParts {
    /// The blade at the basis pitch (θ = θ_tw·x, no collective), Ω = Ω_ref.
    pub basis: crate::blade::Assembled,
    /// The basis Φ (reduced DOFs × basis modes, mass-normalized, signs as used).
    pub phi: DMatrix<f64>,
    /// The assemblies at the nodes of the pitch interpolant, in node order.
    pub pitch_nodes: Vec<crate::blade::Assembled>,
}

/// Build the modal model of the blade (§5.1): basis at the frequency-constraint pitch, the
/// modal Coriolis matrix, the pitch-dependent modal stiffness, and the sampled span points.
pub fn modal_model(
    blade: &BladeModel,
    settings: &AnalysisSettings,
) -> Result<(ModalModel, Modes), AnalysisError> {
    let (model, modes, _) = modal_model_with_parts(blade, settings)?;
    Ok((model, modes))
}

/// [`modal_model`], also returning the assemblies it was built from.
pub fn modal_model_with_parts(
    blade: &BladeModel,
    settings: &AnalysisSettings,
) -> Result<(ModalModel, Modes, ModalParts), AnalysisError> {
    modal_model_cancellable(blade, settings, &crate::cancel::CancelFlag::never())
}

/// [`modal_model_with_parts`] that reads `cancel` between its assemblies (on a fine mesh each
/// of the 17 pitch nodes' assemblies takes a good fraction of a second).
pub fn modal_model_cancellable(
    blade: &BladeModel,
    settings: &AnalysisSettings,
    cancel: &crate::cancel::CancelFlag,
) -> Result<(ModalModel, Modes, ModalParts), AnalysisError> {
    let check = || {
        if cancel.is_raised() {
            Err(AnalysisError::Cancelled)
        } else {
            Ok(())
        }
    };
    let asm0 = blade.assemble(0.0, 1.0)?;
    check()?;
    // The named basis modes are looked for among the lowest `modes_computed`; a layup that
    // pushes one of them higher (the axial mode of a ±90° spar) gets up to four times as many
    // before the analysis gives up.
    let n_rows = asm0.k.nrows();
    let mut n_compute = settings.modes_computed.min(n_rows);
    let (modes, phi, freqs) = loop {
        let modes = crate::blade::modes::modes_of(&asm0, n_compute)?;
        match select_modes(&modes, &settings.trim_modes) {
            Ok((phi, freqs)) => break (modes, phi, freqs),
            Err(AnalysisError::MissingMode { .. })
                if n_compute < n_rows && n_compute < 4 * settings.modes_computed =>
            {
                check()?;
                n_compute = (2 * n_compute).min(n_rows);
            }
            Err(e) => return Err(e),
        }
    };
    let (lo, hi) = DEFAULT_PITCH_RANGE;
    let mut pitch_nodes = Vec::with_capacity(DEFAULT_NODES);
    check()?;
    let stiffness = PitchInterpolant::build(lo, hi, DEFAULT_NODES, |theta| {
        check()?;
        let a = blade.assemble(theta, 1.0)?;
        let kbar = phi.transpose() * &a.k * &phi;
        pitch_nodes.push(a);
        Ok::<_, AnalysisError>(kbar)
    })?;
    check()?;
    let coriolis = phi.transpose() * &asm0.g * &phi;
    let structural_mass = phi.transpose() * &asm0.m * &phi;
    let mut points = Vec::new();
    let stations = blade.quadrature(settings.span_points_per_element);
    // The modes as full-DOF vectors and the foreshortening matrices at every station, for the
    // moderate-deflection data.
    let (q_full, foreshortening) = match settings.structure {
        StructuralModel::Linear => (DMatrix::zeros(0, 0), Vec::new()),
        StructuralModel::ModerateDeflection => {
            let q = &asm0.recovery * &phi;
            let xs: Vec<f64> = stations.iter().map(|&(x, _)| x).collect();
            let a = blade.slope_grams(&q, &q, &xs);
            (q, a)
        }
    };
    let mut foreshortening = foreshortening.into_iter();
    for (x, weight) in stations {
        let props = &blade
            .elements()
            .iter()
            .find(|e| x >= e.x0 && x <= e.x0 + e.length)
            .unwrap_or(&blade.elements()[blade.elements().len() - 1])
            .props;
        let shapes = blade.field_matrix(&asm0, x) * &phi;
        let moderate = foreshortening
            .next()
            .map(|a| moderate_point(blade, &props.stiffness, &q_full, x, a));
        points.push(SpanPoint {
            x,
            weight,
            mass: props.mass,
            km_sq: props.km1 * props.km1 + props.km2 * props.km2,
            km_diff: props.km2 * props.km2 - props.km1 * props.km1,
            builtin_pitch: blade.builtin_pitch_at(x),
            shapes,
            moderate,
        });
    }
    let model = ModalModel {
        labels: settings.trim_modes.clone(),
        frequencies: freqs,
        structural_mass,
        coriolis,
        stiffness,
        moderate_tensors: ModerateTensors::build(&points),
        points,
    };
    let parts = ModalParts {
        basis: asm0,
        phi,
        pitch_nodes,
    };
    Ok((model, modes, parts))
}

/// The moderate-deflection data of one span point (§3.7, [`crate::response::moderate`]) for the
/// modes `q_full` (full-DOF columns), the section stiffness there and its foreshortening matrix
/// (`BladeModel::slope_grams` of the modes).
pub fn moderate_point(
    blade: &BladeModel,
    k_sec: &nalgebra::Matrix6<f64>,
    q_full: &DMatrix<f64>,
    x: f64,
    foreshortening: DMatrix<f64>,
) -> ModeratePoint {
    let strains = blade.pitch_free_strains_of(q_full, x);
    ModeratePoint {
        moment_shapes: bending_moment_shapes(k_sec, &strains),
        bending: bending_block(k_sec),
        foreshortening,
    }
}

/// K_sec[5,:]·E and K_sec[6,:]·E (2 × ncols) for strains E (6 × ncols): the moment resultants
/// per modal coordinate of [`ModeratePoint::moment_shapes`] (and, with dK_sec or dE, the
/// halves of their design tangent).
pub(crate) fn bending_moment_shapes(
    k_sec: &nalgebra::Matrix6<f64>,
    strains: &DMatrix<f64>,
) -> DMatrix<f64> {
    DMatrix::from_fn(2, strains.ncols(), |r, j| {
        (0..6).map(|i| k_sec[(4 + r, i)] * strains[(i, j)]).sum()
    })
}

/// (K55, K56, K66) of a section stiffness matrix.
pub(crate) fn bending_block(k_sec: &nalgebra::Matrix6<f64>) -> [f64; 3] {
    [k_sec[(4, 4)], k_sec[(4, 5)], k_sec[(5, 5)]]
}

/// The trimmed periodic response and everything derived from it.
#[derive(Debug, Clone)]
pub struct TrimmedResponse {
    pub controls: TrimVariables,
    pub inflow: InflowField,
    pub response: FetSolution,
    pub hub: HubHarmonics,
    pub root_loads: Vec<RootLoads>,
    pub objective: f64,
    pub thrust_coefficient: f64,
    pub trim_iterations: usize,
    pub trim_evaluations: usize,
    pub trim_residual: Vec<f64>,
    /// Set when the configured trim failed and a fallback converged: what happened.
    pub trim_fallback: Option<String>,
}

impl TrimmedResponse {
    /// The trim unknowns (θ₀, θ_1c, θ_1s, α_s, φ_s, λ) of this solution.
    pub fn trim_unknowns(&self) -> Vec<f64> {
        let c = &self.controls;
        vec![
            c.theta0,
            c.theta1c,
            c.theta1s,
            c.alpha_s,
            c.phi_s,
            self.inflow.lambda,
        ]
    }
}

/// One evaluation at fixed controls and inflow: response, root loads, hub loads.
pub struct Evaluation {
    pub flight: FlightCondition,
    pub response: FetSolution,
    pub root_loads: Vec<RootLoads>,
    pub hub: HubHarmonics,
}

/// Build the flight condition for trim unknowns x = (θ₀, θ_1c, θ_1s, α_s, φ_s, λ) (generic: dual
/// unknowns carry their tangents into the controls and the inflow).
pub fn flight_condition<T: crate::scalar::Scalar>(case: &Case, x: &[T]) -> FlightCondition<T> {
    let mu = case.vehicle.advance_ratio;
    FlightCondition {
        advance_ratio: mu,
        inflow: InflowField::from_total(case.inflow, mu, x[3], x[5]),
        airfoil: case.airfoil,
        aero: case.aero,
        theta0: x[0],
        theta1c: x[1],
        theta1s: x[2],
    }
}

/// Response and hub loads at fixed controls, warm-started from `xi0`.
pub fn evaluate(
    case: &Case,
    model: &ModalModel,
    x: &[f64],
    xi0: &DVector<f64>,
) -> Result<Evaluation, AnalysisError> {
    evaluate_with_factor(case, model, x, xi0, None)
}

/// [`evaluate`] whose response solve starts with chord steps on `factor`, the factorized FET
/// Jacobian of a nearby state ([`solve_with_factor`]).
pub fn evaluate_with_factor(
    case: &Case,
    model: &ModalModel,
    x: &[f64],
    xi0: &DVector<f64>,
    factor: Option<Arc<FetFactor>>,
) -> Result<Evaluation, AnalysisError> {
    case.check_cancelled()?;
    let flight = flight_condition(case, x);
    check_pitch_range(model, x)?;
    let system = RotorSystem::new(model, &flight);
    let response = solve_with_factor(&system, &case.settings.fet, xi0, factor)?;
    let (root_loads, hub) = hub_loads_of(case, &system, &response)?;
    drop(system);
    Ok(Evaluation {
        flight,
        response,
        root_loads,
        hub,
    })
}

/// The control pitch θ₀ ± √(θ_1c² + θ_1s²) must stay inside the modal stiffness table.
fn check_pitch_range(model: &ModalModel, x: &[f64]) -> Result<(), AnalysisError> {
    let (lo, hi) = model.stiffness.range();
    let peak = x[1].hypot(x[2]);
    for pitch in [x[0] - peak, x[0] + peak] {
        if !model.stiffness.covers(pitch) {
            return Err(AnalysisError::PitchOutOfRange {
                pitch_deg: pitch.to_degrees(),
                lo_deg: lo.to_degrees(),
                hi_deg: hi.to_degrees(),
            });
        }
    }
    Ok(())
}

/// Root loads by force summation at the azimuth samples (p̈ = M̄⁻¹F) and the hub harmonics.
pub fn hub_loads_of(
    case: &Case,
    system: &RotorSystem<'_>,
    response: &FetSolution,
) -> Result<(Vec<RootLoads>, HubHarmonics), AnalysisError> {
    hub_loads_sampled(case, system, response, case.settings.azimuth_samples)
}

/// [`hub_loads_of`] from `n` azimuth samples instead of the settings' count.
fn hub_loads_sampled(
    case: &Case,
    system: &RotorSystem<'_>,
    response: &FetSolution,
    n: usize,
) -> Result<(Vec<RootLoads>, HubHarmonics), AnalysisError> {
    // p̈ = M̄⁻¹F (§5.3) with M̄ factored once; the strip loads of F are reused by the summation.
    // The azimuth samples are independent: evaluated in parallel, collected in order.
    let mass = system.mass_matrix().clone().lu();
    let loads = crate::parallel::map(n, |j| {
        let psi = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
        let (p, pd) = response.state(psi);
        let (f, aero) = system.force_value_with_aero(psi, &p, &pd);
        let pdd = mass
            .solve(&f)
            .filter(|a| a.iter().all(|v| v.is_finite()))
            .ok_or(FetError::NonFinite { iteration: 0 })?;
        let (force, moment) =
            root_loads_with_aero(system, psi, &pdd, &aero, case.blade.root_offset());
        Ok(RootLoads { force, moment })
    })
    .into_iter()
    .collect::<Result<Vec<_>, FetError>>()?;
    let hub = hub_harmonics(&loads, case.n_blades)?;
    Ok((loads, hub))
}

/// The trim residual r (five equilibrium residuals and the Glauert inflow residual, §7.3) for
/// trim unknowns x = (θ₀, θ_1c, θ_1s, α_s, φ_s, λ) and steady hub loads [F_x … M_z], in the
/// generic scalar (dual inputs give its exact directional derivative, [`crate::sensitivity`]).
pub fn trim_residual_of<T: crate::scalar::Scalar>(case: &Case, x: &[T], steady: &[T; 6]) -> Vec<T> {
    let k = case.vehicle.coefficient_to_load();
    let mu = case.vehicle.advance_ratio;
    let mut r = trim::equilibrium::residual_generic(steady, x[3], x[4], &case.vehicle).to_vec();
    let ct = steady[2] / k;
    let lambda = x[5];
    r.push(lambda - x[3].tan() * mu - ct / ((lambda * lambda + mu * mu).sqrt() * 2.0));
    r
}

/// ∂R/∂x: the FET residual's derivative with respect to the trim unknowns at (ξ, x), by the
/// weak form Σ_e ∫ Hᵀ ∂F/∂x dψ of [`RotorSystem::force_trim_tangent`] (rows node-major as ξ).
pub fn fet_control_derivative(
    case: &Case,
    model: &ModalModel,
    x: &[f64],
    xi: &DVector<f64>,
) -> Result<DMatrix<f64>, AnalysisError> {
    check_pitch_range(model, x)?;
    let flight = flight_condition(case, x);
    let system = RotorSystem::new(model, &flight);
    let along = |k: usize| {
        let xd: Vec<Dual64> = x
            .iter()
            .enumerate()
            .map(|(i, v)| Dual64::new(*v, if i == k { 1.0 } else { 0.0 }))
            .collect();
        flight_condition(case, &xd).inflow
    };
    let (inflow_alpha, inflow_lambda) = (along(3), along(5));
    let template = FetSolution::from_nodal(&case.settings.fet, model.labels.len(), xi)?;
    Ok(template.residual_derivative(6, |psi, p, pd| {
        system.force_trim_tangent(psi, p, pd, [&inflow_alpha, &inflow_lambda])
    })?)
}

/// The coupled response–trim problem of the paper's analysis ([`crate::trim::coupled`]).
struct CoupledRotor<'a> {
    case: &'a Case,
    model: &'a ModalModel,
    /// The hub loads of the last trim-residual evaluation and its (x, ξ): the solution's own
    /// when the iteration stops there.
    last: RefCell<Option<HubAt>>,
}

/// Root loads and hub harmonics at a state (x, ξ).
struct HubAt {
    x: Vec<f64>,
    xi: DVector<f64>,
    loads: Vec<RootLoads>,
    hub: HubHarmonics,
}

impl CoupledRotor<'_> {
    fn template(&self, xi: &DVector<f64>) -> Result<FetSolution, AnalysisError> {
        Ok(FetSolution::from_nodal(
            &self.case.settings.fet,
            self.model.labels.len(),
            xi,
        )?)
    }

    /// `f` on the rotor system at trim unknowns x, after the pitch-range check.
    fn at<R>(
        &self,
        x: &[f64],
        f: impl FnOnce(&RotorSystem<'_>) -> Result<R, AnalysisError>,
    ) -> Result<R, AnalysisError> {
        check_pitch_range(self.model, x)?;
        let flight = flight_condition(self.case, x);
        f(&RotorSystem::new(self.model, &flight))
    }
}

impl CoupledProblem for CoupledRotor<'_> {
    type Error = AnalysisError;
    fn fet_residual(&self, x: &[f64], xi: &DVector<f64>) -> Result<DVector<f64>, AnalysisError> {
        self.case.check_cancelled()?;
        self.at(x, |system| {
            Ok(fet_residual(system, &self.case.settings.fet, xi, false)?.0)
        })
    }
    fn fet_factor(
        &self,
        x: &[f64],
        xi: &DVector<f64>,
    ) -> Result<(DVector<f64>, FetFactor), AnalysisError> {
        self.case.check_cancelled()?;
        self.at(x, |system| {
            let (r, j) = fet_residual(system, &self.case.settings.fet, xi, true)?;
            let f = FetFactor::new(
                &j,
                self.model.labels.len(),
                self.case.settings.fet.time_elements,
            )
            .ok_or(FetError::SingularJacobian { iteration: 0 })?;
            Ok((r, f))
        })
    }
    fn fet_control_derivative(
        &self,
        x: &[f64],
        xi: &DVector<f64>,
    ) -> Option<Result<DMatrix<f64>, AnalysisError>> {
        Some(fet_control_derivative(self.case, self.model, x, xi))
    }
    fn trim_residual(&self, x: &[f64], xi: &DVector<f64>) -> Result<Vec<f64>, AnalysisError> {
        self.case.check_cancelled()?;
        let (loads, hub) = self.at(x, |system| {
            hub_loads_of(self.case, system, &self.template(xi)?)
        })?;
        let r = trim_residual_of(self.case, x, &hub.steady.to_array());
        *self.last.borrow_mut() = Some(HubAt {
            x: x.to_vec(),
            xi: xi.clone(),
            loads,
            hub,
        });
        Ok(r)
    }
    /// The steady hub loads from a quarter of the azimuth samples (16 of the default 64, kept a
    /// multiple of N_b above 2(N_b + 1)): the mean of the root loads is resolved long before
    /// their N_b/rev harmonic, and S only steers the sweeps.
    fn trim_residual_for_jacobian(
        &self,
        x: &[f64],
        xi: &DVector<f64>,
    ) -> Result<Vec<f64>, AnalysisError> {
        let nb = self.case.n_blades;
        let full = self.case.settings.azimuth_samples;
        let mut coarse = (full / 4 / nb).max(1) * nb;
        while coarse <= 2 * (nb + 1) {
            coarse += nb;
        }
        let (_, hub) = self.at(x, |system| {
            hub_loads_sampled(self.case, system, &self.template(xi)?, coarse.min(full))
        })?;
        Ok(trim_residual_of(self.case, x, &hub.steady.to_array()))
    }
    fn singular(&self, iteration: usize) -> AnalysisError {
        AnalysisError::Response(FetError::SingularJacobian { iteration })
    }
}

/// A rigid-blade starting point for the trim (PHYSICS.md §7.3 step 1; closed forms of [J80]).
pub fn initial_trim(case: &Case) -> Vec<f64> {
    let v = &case.vehicle;
    let mu = v.advance_ratio;
    let a = case.airfoil.cl_alpha;
    let ct = v.weight_coefficient;
    let alpha_s = (v.fuselage_drag() / v.weight()).atan();
    let lambda = crate::aero::inflow::glauert_inflow(mu, alpha_s, ct)
        .map(|g| g.lambda)
        .unwrap_or(0.05);
    let theta0 = (2.0 * ct / (case.solidity * a) + 0.5 * lambda) / (1.0 / 3.0 + 0.5 * mu * mu);
    let theta1s = -(8.0 / 3.0 * mu * theta0 - 2.0 * mu * lambda) / (1.0 + 1.5 * mu * mu);
    let coning = case.aero.lock_number / 8.0 * (theta0 * (1.0 + mu * mu) - 4.0 / 3.0 * lambda);
    let theta1c = 4.0 / 3.0 * mu * coning / (1.0 + 0.5 * mu * mu);
    vec![theta0, theta1c, theta1s, alpha_s, 0.0, lambda]
}

/// Where a trim starts: the unknowns, the FET nodal vector and (optionally) the trim Jacobian
/// of a converged neighbouring solution (e.g. the previous design of an optimization).
#[derive(Debug, Clone)]
pub struct TrimStart {
    pub unknowns: Vec<f64>,
    pub xi: DVector<f64>,
    /// The exact trim Jacobian S = dr/dx (6 × 6).
    pub jacobian: Option<DMatrix<f64>>,
    /// The response tangent dξ/dx at fixed design (4N_t·n × 6), for the coupled trim.
    pub response_tangent: Option<DMatrix<f64>>,
    /// The FET factorization of the neighbour, for chord steps.
    pub factor: Option<Arc<FetFactor>>,
}

/// Solve the coupled trim (§7) and return the trimmed response.
pub fn trimmed_response(case: &Case, model: &ModalModel) -> Result<TrimmedResponse, AnalysisError> {
    trimmed_response_from(case, model, None)
}

/// [`trimmed_response`] from `start` when given (unknowns, warm FET state, Jacobian), else from
/// the rigid-blade estimate of [`initial_trim`] with a forward-difference Jacobian; solved on a
/// pool thread ([`crate::parallel::on_pool`]).
pub fn trimmed_response_from(
    case: &Case,
    model: &ModalModel,
    start: Option<&TrimStart>,
) -> Result<TrimmedResponse, AnalysisError> {
    let n_xi = 4 * case.settings.fet.time_elements * model.labels.len();
    let start = start.filter(|s| s.unknowns.len() == 6 && s.xi.len() == n_xi);
    crate::parallel::on_pool(|| {
        let first = solve_trim(case, model, start, &case.settings.trim);
        let Err(error) = first else {
            return first;
        };
        if !case.settings.trim.fallback || matches!(error, AnalysisError::Cancelled) {
            return Err(error);
        }
        // The trim failed from this start: try the other scheme, then the damped one without the
        // coarse phase (each solves the same equations), before the analysis fails with the
        // first error. The fallbacks are cold starts.
        for fallback in trim_fallbacks(&case.settings.trim) {
            if let Ok(mut t) = solve_trim(case, model, None, &fallback) {
                t.trim_fallback = Some(format!(
                    "the {} trim failed ({error}); converged with the {} trim, relaxation {}, coarse phase {}",
                    case.settings.trim.method.as_str(),
                    fallback.method.as_str(),
                    fallback.relaxation,
                    if fallback.coarse_residual_above.is_some() { "on" } else { "off" },
                ));
                return Ok(t);
            }
            case.check_cancelled()?;
        }
        Err(error)
    })
}

/// One trim attempt with `settings`.
fn solve_trim(
    case: &Case,
    model: &ModalModel,
    start: Option<&TrimStart>,
    settings: &TrimSettings,
) -> Result<TrimmedResponse, AnalysisError> {
    if settings == &case.settings.trim {
        return match settings.method {
            TrimMethod::Coupled => coupled_trim(case, model, start),
            TrimMethod::Nested => nested_trim(case, model, start),
        };
    }
    let mut c = case.clone();
    c.settings.trim = *settings;
    match settings.method {
        TrimMethod::Coupled => coupled_trim(&c, model, start),
        TrimMethod::Nested => nested_trim(&c, model, start),
    }
}

/// The fallback trims, in order, after the configured one failed: the other scheme, then the
/// coupled scheme with relaxation 0.5 and no coarse phase.
fn trim_fallbacks(s: &TrimSettings) -> Vec<TrimSettings> {
    let other = TrimSettings {
        method: match s.method {
            TrimMethod::Coupled => TrimMethod::Nested,
            TrimMethod::Nested => TrimMethod::Coupled,
        },
        ..*s
    };
    let damped = TrimSettings {
        method: TrimMethod::Coupled,
        relaxation: 0.5,
        coarse_residual_above: None,
        max_iterations: 2 * s.max_iterations,
        ..*s
    };
    vec![other, damped]
}

fn trim_failure(e: TrimError<AnalysisError>) -> AnalysisError {
    match e {
        TrimError::Analysis(a) => a,
        // A response or hub-load evaluation that fails inside the sweeps is the trim diverging:
        // reported as the trim's failure, with the sweep and its last residuals. Other errors
        // (e.g. the controls leaving the stiffness table) keep their own codes.
        TrimError::AnalysisFailed {
            iteration,
            residual,
            error: error @ (AnalysisError::Response(_) | AnalysisError::Hub(_)),
            ..
        } => AnalysisError::Trim {
            message: format!("the analysis failed at trim sweep {iteration}: {error}"),
            residual,
            iterations: iteration,
        },
        TrimError::AnalysisFailed { error, .. } => error,
        TrimError::NotConverged {
            iterations,
            residual,
            ..
        } => AnalysisError::Trim {
            message: format!("trim did not converge in {iterations} iterations"),
            residual,
            iterations,
        },
        TrimError::SingularJacobian { iteration } => AnalysisError::Trim {
            message: "trim Jacobian is singular".into(),
            residual: vec![],
            iterations: iteration,
        },
        TrimError::NonFinite {
            iteration,
            residual,
        } => AnalysisError::Trim {
            message: "trim residual is not finite".into(),
            residual,
            iterations: iteration,
        },
    }
}

/// The converged state (x, ξ) packaged with its hub loads (computed unless `known`) and J;
/// `stats` = (trim iterations, analyses, last residuals).
fn trimmed_at(
    case: &Case,
    model: &ModalModel,
    x: &[f64],
    response: FetSolution,
    known: Option<(Vec<RootLoads>, HubHarmonics)>,
    stats: (usize, usize, Vec<f64>),
) -> Result<TrimmedResponse, AnalysisError> {
    let (iterations, evaluations, residual) = stats;
    let flight = flight_condition(case, x);
    let (root_loads, hub) = match known {
        Some(k) => k,
        None => {
            let system = RotorSystem::new(model, &flight);
            hub_loads_of(case, &system, &response)?
        }
    };
    let k = case.vehicle.coefficient_to_load();
    Ok(TrimmedResponse {
        controls: TrimVariables::from_array([x[0], x[1], x[2], x[3], x[4]]),
        inflow: flight.inflow,
        thrust_coefficient: hub.steady.Fz / k,
        objective: objective(&hub.amplitude, true),
        response,
        hub,
        root_loads,
        trim_iterations: iterations,
        trim_evaluations: evaluations,
        trim_residual: residual,
        trim_fallback: None,
    })
}

/// The coupled trim ([`crate::trim::coupled`]): response and trim iterated together.
fn coupled_trim(
    case: &Case,
    model: &ModalModel,
    start: Option<&TrimStart>,
) -> Result<TrimmedResponse, AnalysisError> {
    let n_xi = 4 * case.settings.fet.time_elements * model.labels.len();
    let begin = match start {
        Some(s) => CoupledStart {
            x: s.unknowns.clone(),
            xi: s.xi.clone(),
            factor: s.factor.clone(),
            tangents: s.response_tangent.clone().zip(s.jacobian.clone()),
        },
        None => CoupledStart {
            x: initial_trim(case),
            xi: DVector::zeros(n_xi),
            factor: None,
            tangents: None,
        },
    };
    let problem = CoupledRotor {
        case,
        model,
        last: RefCell::new(None),
    };
    let sol = crate::trim::coupled::solve(
        &problem,
        begin,
        &case.settings.trim,
        case.settings.fet.tolerance,
    )
    .map_err(trim_failure)?;
    let info = crate::response::FetInfo {
        iterations: sol.info.iterations,
        residual_norm: f64::NAN,
        step_norm: sol.fet_step,
    };
    let response = FetSolution::from_nodal(&case.settings.fet, model.labels.len(), &sol.xi)?
        .with_factor(sol.factor, info);
    let known = problem
        .last
        .take()
        .filter(|h| h.x == sol.x && h.xi == sol.xi)
        .map(|h| (h.loads, h.hub));
    trimmed_at(
        case,
        model,
        &sol.x,
        response,
        known,
        (sol.info.iterations, sol.info.evaluations, sol.info.residual),
    )
}

/// The nested trim: a converged FET response at every trim evaluation, modified Newton on the
/// trim unknowns ([`crate::trim::newton`]).
fn nested_trim(
    case: &Case,
    model: &ModalModel,
    start: Option<&TrimStart>,
) -> Result<TrimmedResponse, AnalysisError> {
    let n_xi = 4 * case.settings.fet.time_elements * model.labels.len();
    let warm = RefCell::new(
        start
            .map(|s| s.xi.clone())
            .unwrap_or_else(|| DVector::<f64>::zeros(n_xi)),
    );
    // The last FET factorization, reused (chord steps) by the next evaluation: the trim's
    // Jacobian columns and Broyden steps change the state little.
    let factor: RefCell<Option<Arc<FetFactor>>> = RefCell::new(None);
    let residual = |x: &[f64]| -> Result<Vec<f64>, AnalysisError> {
        let ev = evaluate_with_factor(case, model, x, &warm.borrow(), factor.take())?;
        *warm.borrow_mut() = ev.response.xi();
        *factor.borrow_mut() = ev.response.shared_factor();
        Ok(trim_residual_of(case, x, &ev.hub.steady.to_array()))
    };
    let x0 = start
        .map(|s| s.unknowns.clone())
        .unwrap_or_else(|| initial_trim(case));
    let jacobian = start.and_then(|s| s.jacobian.clone());
    let (x, info) = trim::solve_with_jacobian(residual, &x0, &case.settings.trim, jacobian)
        .map_err(trim_failure)?;
    // A last full-Newton solve from the converged state: its Jacobian is the one at the
    // solution (one iteration).
    let ev = evaluate(case, model, &x, &warm.borrow())?;
    trimmed_at(
        case,
        model,
        &x,
        ev.response,
        Some((ev.root_loads, ev.hub)),
        (info.iterations, info.evaluations, info.residual),
    )
}

/// The linearized periodic system about the trimmed response (PHYSICS.md §8.1):
/// z = [Δp; Δṗ] over the stability modes S, ż = A(ψ) z with
/// A = [0, I; M̄_SS⁻¹ ∂F/∂p|_SS, M̄_SS⁻¹ ∂F/∂ṗ|_SS] and the tangents of the FET's own force
/// evaluated along p*(ψ). The inflow is held fixed (quasi-steady, no dynamic inflow).
pub struct LinearizedRotor<'a> {
    system: RotorSystem<'a>,
    response: &'a FetSolution,
    index: Vec<usize>,
    mass_inv: DMatrix<f64>,
    /// Reused at every evaluation of A(ψ): the state (p, ṗ) and the force tangents.
    p: DVector<f64>,
    pd: DVector<f64>,
    tangent: ForceTangent,
}

impl<'a> LinearizedRotor<'a> {
    pub fn new(
        model: &'a ModalModel,
        flight: &'a FlightCondition,
        response: &'a FetSolution,
        labels: &[String],
    ) -> Result<Self, AnalysisError> {
        let index = stability_index(model, labels)?;
        let system = RotorSystem::new(model, flight);
        let mass_inv = stability_mass_inverse(&system, &index)?;
        let tangent = ForceTangent::new(&system);
        Ok(Self {
            system,
            response,
            index,
            mass_inv,
            p: DVector::zeros(0),
            pd: DVector::zeros(0),
            tangent,
        })
    }

    /// Indices of the stability modes in the basis.
    pub fn index(&self) -> &[usize] {
        &self.index
    }
}

/// The stability-mode indices of `labels` in the basis of `model`.
pub fn stability_index<T: crate::scalar::Scalar>(
    model: &ModalModel<T>,
    labels: &[String],
) -> Result<Vec<usize>, AnalysisError> {
    labels
        .iter()
        .map(|l| {
            model
                .labels
                .iter()
                .position(|m| m == l)
                .ok_or_else(|| AnalysisError::StabilityMode {
                    label: l.clone(),
                    basis: model.labels.clone(),
                })
        })
        .collect()
}

/// (M̄_SS)⁻¹ of the stability modes, in the generic scalar.
pub fn stability_mass_inverse<T: crate::scalar::Scalar>(
    system: &RotorSystem<'_, T>,
    index: &[usize],
) -> Result<DMatrix<T>, AnalysisError> {
    let m = system
        .mass_matrix()
        .select_rows(index)
        .select_columns(index);
    crate::scalar::cholesky_solve(&m, &DMatrix::identity(index.len(), index.len())).ok_or(
        AnalysisError::Stability(crate::stability::StabilityError::NonFinite { psi: 0.0 }),
    )
}

/// A(ψ) = [0, I; M̄_SS⁻¹ ∂F/∂p|_SS, M̄_SS⁻¹ ∂F/∂ṗ|_SS] at the state (p, ṗ), generic scalar.
pub fn linear_matrix<T: crate::scalar::Scalar>(
    system: &RotorSystem<'_, T>,
    index: &[usize],
    mass_inv: &DMatrix<T>,
    psi: f64,
    p: &DVector<T>,
    pd: &DVector<T>,
) -> DMatrix<T> {
    let n = index.len();
    let (_, df_dp, df_dpdot) = system.force_generic(psi, p, pd);
    let mut a = DMatrix::<T>::zeros(2 * n, 2 * n);
    linear_matrix_from_tangents(index, mass_inv, df_dp.as_view(), df_dpdot.as_view(), &mut a);
    a
}

/// A(ψ) of [`linear_matrix`] from given force tangents ∂F/∂p, ∂F/∂ṗ (all modes of the basis),
/// written into `a` (2n × 2n, every entry set): the one assembly shared by `linear_matrix` and
/// the allocation-free evaluation of [`LinearizedRotor`], so that both give the same A.
///
/// Column by column: column j of M̄⁻¹∂F|_SS is Σ_k M̄⁻¹[:, k] ∂F[s_k, s_j], accumulated from
/// zero over k in order (each entry the same sum as the dot product M̄⁻¹[i, :]·∂F[S, s_j]),
/// over contiguous columns of M̄⁻¹ and of A: this runs at every RK4 stage point.
pub fn linear_matrix_from_tangents<T: crate::scalar::Scalar>(
    index: &[usize],
    mass_inv: &DMatrix<T>,
    df_dp: DMatrixView<'_, T>,
    df_dpdot: DMatrixView<'_, T>,
    a: &mut DMatrix<T>,
) {
    let n = index.len();
    let dim = 2 * n;
    assert_eq!(a.shape(), (dim, dim), "A(ψ) must be 2n × 2n");
    assert_eq!(mass_inv.shape(), (n, n), "M̄_SS⁻¹ must be n × n");
    if n == 0 {
        return;
    }
    let m = mass_inv.as_slice();
    let a = a.as_mut_slice();
    // The top rows [0, I], column by column over the storage.
    for (c, col) in a.chunks_exact_mut(dim).enumerate() {
        col[..n].fill(T::zero());
        if c >= n {
            col[c - n] = T::one();
        }
    }
    // The usual sizes with the column sum in registers (the same sums).
    let column: MassInvColumn<T> = match n {
        1 => mass_inv_column::<T, 1>,
        2 => mass_inv_column::<T, 2>,
        3 => mass_inv_column::<T, 3>,
        4 => mass_inv_column::<T, 4>,
        5 => mass_inv_column::<T, 5>,
        6 => mass_inv_column::<T, 6>,
        7 => mass_inv_column::<T, 7>,
        8 => mass_inv_column::<T, 8>,
        _ => mass_inv_column_any::<T>,
    };
    for (j, &cj) in index.iter().enumerate() {
        for (block, df) in [(0, &df_dp), (n, &df_dpdot)] {
            let df_col = df.column(cj);
            let start = (block + j) * dim + n;
            column(m, index, df_col.as_slice(), &mut a[start..start + n]);
        }
    }
}

/// One column of M̄⁻¹∂F|_SS: (M̄_SS⁻¹, stability index, tangent column, output).
type MassInvColumn<T> = fn(&[T], &[usize], &[T], &mut [T]);

/// out = Σ_k M̄⁻¹[:, k] ∂F[s_k, ·] for one tangent column `df_col` (N stability modes, `m` the
/// column-major M̄_SS⁻¹), accumulated from zero over k in order, in a fixed-size local array
/// that the compiler keeps in registers (this runs 2N times at every RK4 stage point).
fn mass_inv_column<T: crate::scalar::Scalar, const N: usize>(
    m: &[T],
    index: &[usize],
    df_col: &[T],
    out: &mut [T],
) {
    let mut acc = [T::zero(); N];
    for (mk, &rk) in m.chunks_exact(N).zip(index) {
        let d = df_col[rk];
        for (c, &mik) in acc.iter_mut().zip(mk) {
            *c += mik * d;
        }
    }
    out.copy_from_slice(&acc);
}

/// [`mass_inv_column`] for any number of stability modes, accumulated in `out` itself.
fn mass_inv_column_any<T: crate::scalar::Scalar>(
    m: &[T],
    index: &[usize],
    df_col: &[T],
    out: &mut [T],
) {
    out.fill(T::zero());
    for (mk, &rk) in m.chunks_exact(out.len()).zip(index) {
        let d = df_col[rk];
        for (c, &mik) in out.iter_mut().zip(mk) {
            *c += mik * d;
        }
    }
}

impl crate::stability::PeriodicSystem for LinearizedRotor<'_> {
    fn dim(&self) -> usize {
        2 * self.index.len()
    }
    /// The stage matrices in contiguous chunks over the pool ([`crate::parallel::for_each_chunk`];
    /// the linear algebra inside stays sequential), each chunk with its own buffers: every
    /// A(ψ_k) is the one [`Self::fill`] gives, whichever thread computed it.
    fn fill_all(&mut self, psis: &[f64], out: &mut [DMatrix<f64>]) {
        let (system, response, index, mass_inv) =
            (&self.system, self.response, &self.index, &self.mass_inv);
        crate::parallel::for_each_chunk(
            psis,
            out,
            || {
                let p = DVector::zeros(0);
                (ForceTangent::new(system), p.clone(), p)
            },
            |(tangent, p, pd), &psi, a| {
                response.state_into(psi, p, pd);
                system.force_tangent_into(psi, p, pd, tangent);
                linear_matrix_from_tangents(
                    index,
                    mass_inv,
                    tangent.df_dp(),
                    tangent.df_dpdot(),
                    a,
                );
            },
        );
    }
    /// [`linear_matrix`] without its allocations: the tangents from
    /// [`RotorSystem::force_tangent_into`] (bitwise those of `force_generic`) and the same
    /// assembly, into `a`.
    fn fill(&mut self, psi: f64, a: &mut DMatrix<f64>) {
        self.response.state_into(psi, &mut self.p, &mut self.pd);
        self.system
            .force_tangent_into(psi, &self.p, &self.pd, &mut self.tangent);
        let t = &self.tangent;
        linear_matrix_from_tangents(&self.index, &self.mass_inv, t.df_dp(), t.df_dpdot(), a);
    }
}

/// Floquet modes of the trimmed rotor, computed on a pool thread ([`crate::parallel::on_pool`]).
pub fn stability(
    case: &Case,
    model: &ModalModel,
    trimmed: &TrimmedResponse,
) -> Result<Vec<crate::stability::FloquetMode>, AnalysisError> {
    crate::parallel::on_pool(|| {
        let x = trimmed.trim_unknowns();
        let flight = flight_condition(case, &x);
        case.check_cancelled()?;
        let labels = &case.settings.stability_modes;
        let mut lin = LinearizedRotor::new(model, &flight, &trimmed.response, labels)?;
        let settings = floquet_settings(case, model, &lin.index)?;
        let coords: Vec<_> = lin
            .index
            .iter()
            .map(|&i| {
                crate::stability::ModalCoordinate::new(
                    model.labels[i].clone(),
                    model.frequencies[i],
                )
            })
            .collect();
        let modes = crate::stability::analyze(&mut lin, &coords, &settings)?;
        case.check_cancelled()?;
        Ok(modes)
    })
}

/// The RK4 settings of the stability analysis (PHYSICS.md §8.2): the configured steps per rev,
/// raised where needed so that the step resolves the highest retained modal frequency,
/// h·ω_max < 0.5 with h = 2π/N, with a 10 % margin because the aerodynamic terms move the
/// Floquet frequencies a little from the modal ones. A stiff blade (a torsion mode at hundreds
/// /rev) would otherwise make the explicit integration diverge; past
/// `settings.floquet.max_steps_per_period` the analysis refuses with the mode that asks for it.
pub fn floquet_settings(
    case: &Case,
    model: &ModalModel,
    index: &[usize],
) -> Result<crate::stability::TransitionSettings, AnalysisError> {
    let configured = case.settings.floquet.steps_per_period;
    let Some((mode, w_max)) = index
        .iter()
        .map(|&i| (&model.labels[i], model.frequencies[i].abs()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
    else {
        return Ok(case.settings.floquet);
    };
    let required = (1.1 * 4.0 * std::f64::consts::PI * w_max).ceil() as usize;
    let limit = case
        .settings
        .floquet
        .max_steps_per_period
        .min(crate::stability::MAX_STEPS_PER_PERIOD);
    if required > limit {
        return Err(AnalysisError::StabilityStepLimit {
            mode: mode.clone(),
            frequency_per_rev: w_max,
            required,
            limit,
        });
    }
    Ok(crate::stability::TransitionSettings {
        steps_per_period: configured.max(required),
        max_steps_per_period: limit,
    })
}

/// The `sensitivities` member of an analysis result (DESIGN.md §3.3), per degree of each design
/// variable: `objective`, `frequencies` (the first `n_modes` modes, /rev), `damping` (σ, /rev),
/// `damping_ratio`, and `trim` (degrees for angles; λ as a ratio).
pub fn sensitivities_json(
    s: &crate::sensitivity::AnalysisSensitivities,
    n_modes: usize,
) -> serde_json::Value {
    use serde_json::{json, Map, Value};
    let by_var = |v: &[f64]| -> Value {
        Value::Object(
            s.variables
                .iter()
                .zip(v)
                .map(|(n, d)| (n.clone(), crate::json::num(*d)))
                .collect(),
        )
    };
    let mut freqs = Map::new();
    for (label, d) in s.frequencies.iter().take(n_modes) {
        freqs.entry(label.clone()).or_insert_with(|| by_var(d));
    }
    let mut damping = Map::new();
    let mut ratio = Map::new();
    if let Some(st) = &s.stability {
        // One entry per mode name: the least stable Floquet mode of that name (the one a
        // constraint reads).
        let mut best: std::collections::BTreeMap<&str, usize> = Default::default();
        for (i, m) in st.modes.iter().enumerate() {
            let e = best.entry(m.mode.as_str()).or_insert(i);
            if st.modes[*e].real_part < m.real_part {
                *e = i;
            }
        }
        for (name, i) in best {
            damping.insert(name.into(), by_var(&st.sensitivities[i].d_real_part));
            ratio.insert(name.into(), by_var(&st.sensitivities[i].d_damping_ratio));
        }
    }
    let names = [
        "theta0_deg",
        "theta1c_deg",
        "theta1s_deg",
        "alpha_s_deg",
        "phi_s_deg",
        "inflow",
    ];
    let mut trim = Map::new();
    for (i, name) in names.iter().enumerate() {
        let scale = if i < 5 {
            180.0 / std::f64::consts::PI
        } else {
            1.0
        };
        let v: Vec<f64> = s.trim.iter().map(|t| t[i] * scale).collect();
        trim.insert((*name).into(), by_var(&v));
    }
    json!({
        "per": "degree of each design variable",
        "method": "exact: chain rule through section, modes, implicit FET/trim and Floquet derivatives",
        "objective": by_var(&s.objective),
        "frequencies": freqs,
        "damping": damping,
        "damping_ratio": ratio,
        "trim": trim,
    })
}

/// The stored form of an analysis failure: a job error with the stage's code and diagnostics
/// (the trim's last residuals and iterations, the response's).
pub fn analysis_job_error(e: AnalysisError) -> crate::job::JobError {
    use serde_json::json;
    if matches!(e, AnalysisError::Cancelled) {
        return crate::job::JobError::Cancelled;
    }
    let details = match &e {
        AnalysisError::Trim {
            residual,
            iterations,
            ..
        } => {
            json!({"residual": residual, "iterations": iterations})
        }
        AnalysisError::Response(FetError::NotConverged {
            iterations,
            residual,
        }) => {
            json!({"iterations": iterations, "residual": residual})
        }
        AnalysisError::StabilityStepLimit {
            mode,
            frequency_per_rev,
            required,
            limit,
        } => json!({"mode": mode, "frequency_per_rev": frequency_per_rev,
                     "required_steps": required, "limit": limit}),
        _ => json!({}),
    };
    crate::job::JobError::Numerical {
        code: e.code().into(),
        message: e.to_string(),
        details,
    }
}

/// Run an `analysis` job document and build its result JSON (DESIGN.md §3.3 fixed keys:
/// `frequencies`, `trim`, `hub_loads_4p`, `objective`). `cancel` is read between the long
/// steps.
///
/// A failure of the stability part does not lose what was computed before it: the result keeps
/// the trim, the hub loads and J, and `stability` holds the typed error
/// (`{"error": {"code", "message", "details"}}`) in place of the modes, with a warning.
pub fn run_analysis_job(
    spec: &serde_json::Value,
    cancel: &crate::cancel::CancelFlag,
) -> Result<serde_json::Value, crate::job::JobError> {
    use serde_json::json;
    let (job, mut case, nd) = crate::spec::analysis::case_from_job(spec)?;
    case.cancel = cancel.clone();
    let failed = analysis_job_error;
    let derivatives = if job.sensitivities {
        let d = job
            .blade
            .stiffness_derivatives(&nd, case.blade.n_elements())?;
        if d.is_empty() {
            return Err(crate::spec::ValidationErrors::single(
                "/sensitivities",
                "the blade's spar declares no design variables to differentiate with respect to",
            )
            .into());
        }
        d
    } else {
        Vec::new()
    };
    let (model, modes, parts) =
        modal_model_cancellable(&case.blade, &case.settings, &case.cancel).map_err(failed)?;
    let trimmed = trimmed_response(&case, &model).map_err(failed)?;
    let frequencies: Vec<_> = modes
        .frequencies
        .iter()
        .zip(&modes.labels)
        .take(10)
        .map(|(w, l)| {
            json!({"mode": l, "per_rev": crate::json::num(*w), "hz": crate::json::num(nd.hz(*w))})
        })
        .collect();
    let c = &trimmed.controls;
    let amp = &trimmed.hub.amplitude;
    use crate::json::{num, to_value as explicit};
    let mut out = json!({
        "frequencies": frequencies,
        "trim": {
            "theta0_deg": num(c.theta0.to_degrees()),
            "theta1c_deg": num(c.theta1c.to_degrees()),
            "theta1s_deg": num(c.theta1s.to_degrees()),
            "alpha_s_deg": num(c.alpha_s.to_degrees()),
            "phi_s_deg": num(c.phi_s.to_degrees()),
            "inflow": num(trimmed.inflow.lambda),
            "induced_inflow": num(trimmed.inflow.lambda_i),
            "thrust_coefficient": num(trimmed.thrust_coefficient),
            "iterations": trimmed.trim_iterations,
            "analyses": trimmed.trim_evaluations,
            "residual": explicit(&trimmed.trim_residual),
        },
        "hub_loads_4p": explicit(amp),
        "hub_loads_4p_components": {"cos": explicit(&trimmed.hub.cos), "sin": explicit(&trimmed.hub.sin)},
        "hub_loads_steady": explicit(&trimmed.hub.steady),
        "objective": num(trimmed.objective),
        "response": {
            "modes": model.labels,
            "time_elements": case.settings.fet.time_elements,
            "fet_iterations": trimmed.response.info.iterations,
        },
    });
    let mut warnings: Vec<String> = Vec::new();
    if let Some(f) = &trimmed.trim_fallback {
        out["trim"]["fallback"] = json!(f);
        warnings.push(format!("trim: {f}"));
    }
    let stability_part = if derivatives.is_empty() {
        stability(&case, &model, &trimmed)
    } else {
        match crate::sensitivity::analysis_sensitivities(
            &case,
            &model,
            &modes,
            &parts,
            &trimmed,
            &derivatives,
            true,
        ) {
            Ok(s) => {
                out["sensitivities"] = sensitivities_json(&s, 10);
                Ok(s.stability.map(|st| st.modes).unwrap_or_default())
            }
            Err(AnalysisError::Cancelled) => Err(AnalysisError::Cancelled),
            Err(e) => {
                // The sensitivities failed (a defective multiplier, a non-finite stage): keep
                // the analysis, report the error where the sensitivities would be.
                warnings.push(format!("sensitivities: {e}"));
                out["sensitivities"] = json!({"error": failed(e).to_json()});
                stability(&case, &model, &trimmed)
            }
        }
    };
    let steps = stability_index(&model, &case.settings.stability_modes)
        .ok()
        .and_then(|index| floquet_settings(&case, &model, &index).ok())
        .map_or(case.settings.floquet.steps_per_period, |s| {
            s.steps_per_period
        });
    let linearized_about = match case.settings.structure {
        StructuralModel::Linear => "trimmed periodic response; modal basis at the undeformed blade (Option B linear structure)",
        StructuralModel::ModerateDeflection => "trimmed periodic response, moderate-deflection terms linearized about it; modal basis at the undeformed blade",
    };
    out["stability"] = match stability_part {
        Ok(modes) => json!({
            "modes": explicit(&modes),
            "steps_per_rev": steps,
            "linearized_about": linearized_about,
            "structure": case.settings.structure,
        }),
        Err(AnalysisError::Cancelled) => return Err(crate::job::JobError::Cancelled),
        Err(e) => {
            warnings.push(format!("stability: {e}"));
            json!({
                "error": failed(e).to_json(),
                "steps_per_rev": steps,
                "linearized_about": linearized_about,
                "structure": case.settings.structure,
            })
        }
    };
    if let Some(spar) = &job.blade.spar {
        if let Ok(v) = crate::section::evaluate_json(spar, false) {
            out["section"] = v;
        }
    }
    if !warnings.is_empty() {
        out["warnings"] = json!(warnings);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A response that fails inside the coupled sweeps is reported as the trim's failure, with
    /// the sweep and the last residuals in the error (its JSON `details`); an error with a code
    /// of its own (the controls leaving the stiffness table) keeps that code.
    #[test]
    fn failures_inside_the_sweeps_keep_the_trim_context() {
        let inside = |error| TrimError::AnalysisFailed {
            iteration: 11,
            residual: vec![1e27, -2.0],
            variables: vec![0.1, 0.2],
            error,
        };
        let e = trim_failure(inside(AnalysisError::Response(FetError::NonFinite {
            iteration: 0,
        })));
        assert_eq!(e.code(), "trim-not-converged");
        match &e {
            AnalysisError::Trim {
                residual,
                iterations,
                message,
            } => {
                assert_eq!((residual.as_slice(), *iterations), (&[1e27, -2.0][..], 11));
                assert!(
                    message.contains("sweep 11") && message.contains("non-finite"),
                    "{message}"
                );
            }
            other => panic!("{other:?}"),
        }
        let pitch = trim_failure(inside(AnalysisError::PitchOutOfRange {
            pitch_deg: 50.0,
            lo_deg: -10.0,
            hi_deg: 40.0,
        }));
        assert!(
            matches!(pitch, AnalysisError::PitchOutOfRange { .. }),
            "{pitch:?}"
        );
    }
}
