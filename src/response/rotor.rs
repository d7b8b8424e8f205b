//! The elastic blade's modal equations in forward flight (PHYSICS.md §5.1, §3.3 Option B, §4).
//!
//! With the coupled rotating modes Φ (reduced FE DOFs × n_m, ΦᵀMΦ = I) as the basis, q = Φp:
//!
//! ```text
//! M̄ p̈ = F(ψ, p, ṗ) = −K̄(θ_c(ψ)) p − C̄ ṗ + Σ_points w Sᵀ l(x, ψ, p, ṗ)
//! M̄ = I + Σ w S_(w,φ)ᵀ M_A S_(w,φ)      (aerodynamic apparent mass, §4.3)
//! C̄ = Φᵀ G Φ                             (Coriolis, §3.3)
//! K̄(θ) = Φᵀ K(θ) Φ                       (Option B stiffness at the control pitch, [`super::pitch`])
//! l = [p_x + m x, 0, p_y, 0, 0, p_z, 0, 0, q_φ − ½ m (k_m2² − k_m1²) sin2θ, 0]
//! ```
//!
//! S(x) is the blade's field matrix (rows u, u′, v, v′, v″, w, w′, w″, φ, φ′) times Φ, sampled
//! at the spanwise Gauss points. `m x` is the centrifugal axial load of Option B, and the last
//! term is the steady propeller moment whose linear part is already in K (§3.3). The
//! aerodynamic loads are the strip loads of [`crate::aero::strip`]; their exact gradients over
//! the eleven local kinematic variables (u, v, v′, w, w′, φ and the rates u̇, v̇, ẇ, ẇ′, φ̇)
//! come from the hand-chained tangent of [`crate::aero::strip_tangent`] and are chained
//! through S. The original forward-mode dual path over the same eleven variables is kept as
//! [`RotorSystem::force_generic_dual_reference`] to verify them.
//!
//! Structural model: Option B (linear structure with explicit centrifugal tension) by default;
//! with `settings.structure = "moderate_deflection"` each span point also carries the
//! second-order Hodges–Dowell terms of [`super::moderate`] (§3.7, uncertainty register item 9),
//! added to F, its tangents, its trim tangent and the force summation. The section mass centre
//! is on the elastic axis (e_g = 0, the paper's case, §11.2).

use super::fet::{ForceEval, PeriodicSystem};
use super::moderate::{Foreshortening, ModeratePoint, PointInput, Workspace};
use super::moderate_tensor::ModerateTensors;
use super::pitch::PitchInterpolant;
use crate::aero::airfoil::AirfoilSettings;
use crate::aero::inflow::InflowField;
use crate::aero::strip::{
    apparent_mass, section_loads, section_loads_at, AeroConstants, FlightState, SectionKinematics,
};
use crate::aero::strip_tangent::{local, section_loads_tangent, section_loads_tangent_at};
use crate::scalar::Scalar;
use nalgebra::{Const, DMatrix, DMatrixView, DVector};
use num_dual::{DualNum, DualVec};

/// Rows of the field matrix.
pub mod row {
    pub const U: usize = 0;
    pub const V: usize = 2;
    pub const V_X: usize = 3;
    pub const V_XX: usize = 4;
    pub const W: usize = 5;
    pub const W_X: usize = 6;
    pub const W_XX: usize = 7;
    pub const PHI: usize = 8;
    pub const COUNT: usize = 10;
}

/// One spanwise quadrature point with its modal field matrix.
#[derive(Debug, Clone)]
pub struct SpanPoint<T: Scalar = f64> {
    /// Radius from the rotation axis (x̄).
    pub x: f64,
    /// Quadrature weight (x̄ units).
    pub weight: f64,
    /// Mass per length m/m₀.
    pub mass: f64,
    /// Polar mass radius of gyration squared about the EA, k_m²/R².
    pub km_sq: f64,
    /// k_m2² − k_m1² (propeller term).
    pub km_diff: f64,
    /// Built-in (twist) pitch θ_b(x) at the point, rad.
    pub builtin_pitch: f64,
    /// Field matrix times Φ: 10 × n_m.
    pub shapes: DMatrix<T>,
    /// The moderate-deflection data (§3.7), when the structural model includes them.
    pub moderate: Option<ModeratePoint<T>>,
}

impl<T: Scalar> SpanPoint<T> {
    /// The inputs of the moderate-deflection terms at control pitch θ_c, given (sin θ_c,
    /// cos θ_c): the section pitch θ_c + θ_b by angle addition, so that a force evaluation
    /// takes one sine and cosine of θ_c instead of one per span point.
    fn moderate_input(&self, tc_sin_cos: (T, T)) -> PointInput<'_, T> {
        let (s, c) = tc_sin_cos;
        let sin_cos = if self.builtin_pitch == 0.0 {
            (s, c)
        } else {
            let (sb, cb) = self.builtin_pitch.sin_cos();
            (s * cb + c * sb, c * cb - s * sb)
        };
        PointInput {
            shapes: &self.shapes,
            mass: self.mass,
            weight: self.weight,
            sin_cos,
        }
    }
}

/// The blade in modal coordinates: everything the response needs that depends on the design
/// but not on the flight condition. Generic over the scalar so that one evaluation in dual
/// numbers carries d/dD of every modal quantity ([`crate::sensitivity`]).
#[derive(Debug, Clone)]
pub struct ModalModel<T: Scalar = f64> {
    /// Mode names (e.g. "1F", "1L") and frequencies (/rev) of the basis.
    pub labels: Vec<String>,
    pub frequencies: Vec<f64>,
    /// Structural modal mass (identity for a mass-normalized basis).
    pub structural_mass: DMatrix<T>,
    /// Φᵀ G Φ.
    pub coriolis: DMatrix<T>,
    /// K̄ as a function of the control pitch.
    pub stiffness: PitchInterpolant<T>,
    pub points: Vec<SpanPoint<T>>,
    /// The span-summed moderate-deflection tangent tensors of the points: must be
    /// [`ModerateTensors::build`] of `points` (`None` for the linear structure), since the
    /// tangent-only force path ([`RotorSystem::force_tangent_into`]) takes those terms from
    /// here.
    pub moderate_tensors: Option<ModerateTensors<T>>,
}

/// The flight condition and aerodynamic model that, with the controls, define the forcing.
#[derive(Debug, Clone)]
pub struct FlightCondition<T: Scalar = f64> {
    pub advance_ratio: f64,
    pub inflow: InflowField<T>,
    pub airfoil: AirfoilSettings,
    pub aero: AeroConstants,
    /// Collective θ₀ and cyclics θ_1c, θ_1s (rad).
    pub theta0: T,
    pub theta1c: T,
    pub theta1s: T,
}

impl<T: Scalar> FlightCondition<T> {
    /// θ_c, θ̇_c, θ̈_c at ψ.
    pub fn control_pitch(&self, psi: f64) -> (T, T, T) {
        let (s, c) = psi.sin_cos();
        (
            self.theta0 + self.theta1c * c + self.theta1s * s,
            -self.theta1c * s + self.theta1s * c,
            -self.theta1c * c - self.theta1s * s,
        )
    }
}

/// Which field row each local variable comes from (displacements, then rates), and the rows
/// the distributed loads (p_x, p_y, p_z, q_φ) act on.
const DISP_ROWS: [usize; 6] = [row::U, row::V, row::V_X, row::W, row::W_X, row::PHI];
const RATE_ROWS: [usize; 5] = [row::U, row::V, row::W, row::W_X, row::PHI];
const OUT_ROWS: [usize; 4] = [row::U, row::V, row::W, row::PHI];
/// The displacement inputs (indices into [`DISP_ROWS`]) the strip loads depend on: all but w.
const DISP_INPUTS: [usize; 5] = [0, 1, 2, 4, 5];

/// Basis sizes up to this use the stack-allocated rank-4 tangent update in the force.
const MAX_LOCAL_MODES: usize = 16;

/// Number of local kinematic variables carried as dual components.
const NLOC: usize = 11;
/// The local tangent type: eleven derivative components over the scalar T.
type Local<T> = DualVec<T, Const<NLOC>>;

/// The blade's periodic modal system at one flight condition (implements the FET's
/// [`PeriodicSystem`] for `f64`; generic for directional derivatives).
pub struct RotorSystem<'a, T: Scalar = f64> {
    pub model: &'a ModalModel<T>,
    pub flight: &'a FlightCondition<T>,
    mass: DMatrix<T>,
    /// The output-row shapes of every point side by side: column 4k + o is row
    /// `OUT_ROWS[o]` of point k's field matrix (n × 4·points), for the tangent product.
    out_shapes: DMatrix<T>,
}

/// One span point's field values y = S p, rates ẏ = S ṗ (rows of [`row`]) and aerodynamic loads
/// (p_x, p_y, p_z, q_φ, without apparent mass) at one state. Only the rows the strip loads read
/// are filled (u, v, v′, w, w′, φ of y; u, v, w, w′, φ of ẏ: all the force summation needs);
/// the others are zero.
#[derive(Debug, Clone)]
pub struct PointSample<T: Scalar = f64> {
    pub y: [T; row::COUNT],
    pub ydot: [T; row::COUNT],
    pub aero: [T; 4],
    /// The foreshortening u_fs and its rates (moderate-deflection model only).
    pub foreshortening: Option<Foreshortening<T>>,
}

/// The field values of a [`row::COUNT`]-long vector as an array (kept per sample without a
/// heap allocation).
fn field_array<T: Scalar>(y: &DVector<T>) -> [T; row::COUNT] {
    std::array::from_fn(|r| y[r])
}

/// Rows `rows` of S v for a field matrix S (row::COUNT × n), with the sums of nalgebra's
/// `mul_to` (the first column's term, then each further column's term added, in column order),
/// so the values equal those rows of `S * v`; the other rows are not computed.
pub fn field_rows<T: Scalar, const K: usize>(
    shapes: &DMatrix<T>,
    v: &DVector<T>,
    rows: [usize; K],
) -> [T; K] {
    let mut cols = shapes.as_slice().chunks_exact(shapes.nrows()).zip(v.iter());
    let Some((first, &v0)) = cols.next() else {
        return [T::zero(); K];
    };
    let mut acc: [T; K] = std::array::from_fn(|k| first[rows[k]] * v0);
    for (col, &vj) in cols {
        for (a, &r) in acc.iter_mut().zip(&rows) {
            *a = col[r] * vj + *a;
        }
    }
    acc
}

/// Aerodynamic and total distributed loads at one point, frame R (nondimensional, §0.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointLoads {
    /// Aerodynamic force per length (p_x, p_y, p_z) and moment q_φ, without apparent mass.
    pub aero: [f64; 4],
}

impl<'a, T: Scalar> RotorSystem<'a, T> {
    pub fn new(model: &'a ModalModel<T>, flight: &'a FlightCondition<T>) -> Self {
        let n = model.labels.len();
        let am = apparent_mass(&flight.airfoil, &flight.aero);
        let mut mass = model.structural_mass.clone();
        for pt in &model.points {
            let sw = pt.shapes.row(row::W);
            let sp = pt.shapes.row(row::PHI);
            for i in 0..n {
                for j in 0..n {
                    mass[(i, j)] += (sw[i] * (sw[j] * am.m_ww + sp[j] * am.m_wt)
                        + sp[i] * (sw[j] * am.m_tw + sp[j] * am.m_tt))
                        * pt.weight;
                }
            }
        }
        let mut out_shapes = DMatrix::<T>::zeros(n, 4 * model.points.len());
        for (k, pt) in model.points.iter().enumerate() {
            for (o, &r) in OUT_ROWS.iter().enumerate() {
                for i in 0..n {
                    out_shapes[(i, 4 * k + o)] = pt.shapes[(r, i)];
                }
            }
        }
        Self {
            model,
            flight,
            mass,
            out_shapes,
        }
    }

    /// The modal mass M̄ (structural plus aerodynamic apparent mass).
    pub fn mass_matrix(&self) -> &DMatrix<T> {
        &self.mass
    }

    /// Whether the model carries the moderate-deflection terms.
    fn has_moderate_terms(&self) -> bool {
        self.model.points.iter().any(|pt| pt.moderate.is_some())
    }

    /// The moderate-deflection buffers for one evaluation, empty — no allocation — for the
    /// linear model, whose hot paths never touch them.
    fn moderate_workspace(&self) -> Workspace<T> {
        if self.has_moderate_terms() {
            Workspace::new(self.model.labels.len())
        } else {
            Workspace::new(0)
        }
    }

    /// [`Self::moderate_workspace`] with the buffers of the force alone (no tangents).
    fn moderate_force_workspace(&self) -> Workspace<T> {
        if self.has_moderate_terms() {
            Workspace::for_force(self.model.labels.len())
        } else {
            Workspace::new(0)
        }
    }

    /// The local kinematics at a point in the scalar U, given the control pitch
    /// (θ_c, θ̇_c, θ̈_c) at the azimuth: `var(value, k)` makes local variable k
    /// (u, v, v′, w, w′, φ, u̇, v̇, ẇ, ẇ′, φ̇ for k = 0…10), `lift` a known value.
    fn kinematics_as<U: DualNum<Primitive = f64> + Copy>(
        &self,
        pt: &SpanPoint<T>,
        control: (T, T, T),
        y: &DVector<T>,
        ydot: &DVector<T>,
        var: impl Fn(T, usize) -> U,
        lift: impl Fn(T) -> U,
    ) -> SectionKinematics<U> {
        let (tc, tc_dot, tc_ddot) = control;
        SectionKinematics {
            x: U::from(pt.x),
            u: var(y[row::U], 0),
            v: var(y[row::V], 1),
            v_prime: var(y[row::V_X], 2),
            w: var(y[row::W], 3),
            w_prime: var(y[row::W_X], 4),
            u_dot: var(ydot[row::U], 6),
            v_dot: var(ydot[row::V], 7),
            w_dot: var(ydot[row::W], 8),
            w_dot_prime: var(ydot[row::W_X], 9),
            theta: var(y[row::PHI], 5) + lift(tc) + pt.builtin_pitch,
            theta_dot: var(ydot[row::PHI], 10) + lift(tc_dot),
            theta_ddot_known: lift(tc_ddot),
        }
    }

    /// The flight state of a station in the scalar U.
    fn flight_state_as<U: DualNum<Primitive = f64> + Copy>(
        &self,
        x: f64,
        psi: f64,
        lift: impl Fn(T) -> U,
    ) -> FlightState<U> {
        let (lambda, dlambda_dpsi) = self.flight.inflow.lambda_and_rate(x, psi.sin_cos());
        FlightState {
            mu: U::from(self.flight.advance_ratio),
            lambda: lift(lambda),
            dlambda_dpsi: lift(dlambda_dpsi),
            psi: U::from(psi),
        }
    }

    /// The flight state of a station at ψ with (sinψ, cosψ) = `sc` given (the inflow's
    /// `lambda_and_rate` at them), for evaluations that take them once per azimuth.
    fn flight_state_at(&self, x: f64, psi: f64, sc: (f64, f64)) -> FlightState<T> {
        let (lambda, dlambda_dpsi) = self.flight.inflow.lambda_and_rate(x, sc);
        FlightState {
            mu: T::from(self.flight.advance_ratio),
            lambda,
            dlambda_dpsi,
            psi: T::from(psi),
        }
    }

    /// Aerodynamic loads (without the apparent-mass part) at a point: (p_x, p_y, p_z, q_φ).
    pub fn aero_loads(
        &self,
        pt: &SpanPoint<T>,
        psi: f64,
        y: &DVector<T>,
        ydot: &DVector<T>,
    ) -> [T; 4] {
        let control = self.flight.control_pitch(psi);
        let kin = self.kinematics_as(pt, control, y, ydot, |v, _| v, |v| v);
        let l = section_loads(
            &kin,
            &self.flight_state_as(pt.x, psi, |v| v),
            &self.flight.airfoil,
            &self.flight.aero,
        );
        [l.px, l.py, l.pz, l.q_phi]
    }

    /// The distributed loads of the modal equations at a point from its aerodynamic loads:
    /// the centrifugal axial load m x of Option B and the steady propeller moment
    /// −½ m Δk² sin2θ at the rigid pitch θ = θ_c + θ_b (its linear part in φ, −m Δk² cos2θ φ,
    /// is in K̄, §3.3, so φ is left out here).
    fn distributed(pt: &SpanPoint<T>, tc: T, aero: [T; 4]) -> [T; 4] {
        Self::distributed_with(pt, tc, (tc * 2.0).sin(), aero)
    }

    /// [`Self::distributed`] with sin 2θ_c given: a point without built-in pitch takes it
    /// as its sin 2θ (the same value, one sine per azimuth instead of one per point).
    fn distributed_with(pt: &SpanPoint<T>, tc: T, sin_2tc: T, aero: [T; 4]) -> [T; 4] {
        let sin_2theta = if pt.builtin_pitch == 0.0 {
            sin_2tc
        } else {
            ((tc + pt.builtin_pitch) * 2.0).sin()
        };
        [
            aero[0] + pt.mass * pt.x,
            aero[1],
            aero[2],
            aero[3] - sin_2theta * (0.5 * pt.mass * pt.km_diff),
        ]
    }

    /// f += w S_outᵀ l at one point: the distributed loads of [`Self::distributed`] from its
    /// aerodynamic loads, projected on the modes. Column by column of the field matrix
    /// (contiguous); each f_i takes its four terms in the output-row order, as row by row did.
    fn add_point_force(f: &mut DVector<T>, pt: &SpanPoint<T>, tc: T, sin_2tc: T, aero: [T; 4]) {
        let loads = Self::distributed_with(pt, tc, sin_2tc, aero);
        let nrows = pt.shapes.nrows();
        for (fi, col) in f
            .as_mut_slice()
            .iter_mut()
            .zip(pt.shapes.as_slice().chunks_exact(nrows))
        {
            let mut acc = *fi;
            for (&r_out, &l) in OUT_ROWS.iter().zip(&loads) {
                acc += col[r_out] * l * pt.weight;
            }
            *fi = acc;
        }
    }

    /// F(ψ, p, ṗ) alone (no tangents), e.g. for p̈ = M̄⁻¹F.
    pub fn force_value(&self, psi: f64, p: &DVector<T>, pdot: &DVector<T>) -> DVector<T> {
        self.force_value_into(psi, p, pdot, None)
    }

    /// F(ψ, p, ṗ) and, at every span point (in the order of the model's points), the field
    /// values and rates and the aerodynamic loads it used ([`PointSample`]), for force summation
    /// at the same state without evaluating them twice.
    pub fn force_value_with_aero(
        &self,
        psi: f64,
        p: &DVector<T>,
        pdot: &DVector<T>,
    ) -> (DVector<T>, Vec<PointSample<T>>) {
        let mut samples = Vec::with_capacity(self.model.points.len());
        let f = self.force_value_into(psi, p, pdot, Some(&mut samples));
        (f, samples)
    }

    fn force_value_into(
        &self,
        psi: f64,
        p: &DVector<T>,
        pdot: &DVector<T>,
        mut samples: Option<&mut Vec<PointSample<T>>>,
    ) -> DVector<T> {
        let control = self.flight.control_pitch(psi);
        let (tc, _, _) = control;
        let tc_sc = tc.sin_cos();
        let sin_2tc = (tc * 2.0).sin();
        let mut f = -(self.model.stiffness.value(tc) * p) - &self.model.coriolis * pdot;
        let mut ws = self.moderate_force_workspace();
        // sinψ, cosψ once for every point; into two reused buffers only the field rows the
        // strip loads read (`field_values`: the values of those rows of S p, S ṗ), which include
        // every row the force summation reads; the other rows stay zero.
        let sc = psi.sin_cos();
        let sc_t = T::from(psi).sin_cos();
        let (mut y, mut ydot) = (DVector::zeros(row::COUNT), DVector::zeros(row::COUNT));
        for pt in &self.model.points {
            Self::field_values(&pt.shapes, p, pdot, &mut y, &mut ydot);
            let kin = self.kinematics_as(pt, control, &y, &ydot, |v, _| v, |v| v);
            let flight = self.flight_state_at(pt.x, psi, sc);
            let l = section_loads_at(&kin, &flight, sc_t, &self.flight.airfoil, &self.flight.aero);
            let aero = [l.px, l.py, l.pz, l.q_phi];
            let foreshortening = pt.moderate.as_ref().and_then(|md| {
                let input = pt.moderate_input(tc_sc);
                md.add_force(&mut f, &input, p, pdot, ydot[row::V], aero[0], &mut ws);
                samples
                    .is_some()
                    .then(|| md.foreshortening_of(p, pdot, &ws))
            });
            if let Some(out) = samples.as_deref_mut() {
                out.push(PointSample {
                    y: field_array(&y),
                    ydot: field_array(&ydot),
                    aero,
                    foreshortening,
                });
            }
            Self::add_point_force(&mut f, pt, tc, sin_2tc, aero);
        }
        f
    }

    /// One span point's [`PointSample`] at (ψ, p, ṗ) without the modal force (for force
    /// summation at a state whose force was not evaluated here).
    pub fn point_sample(
        &self,
        pt: &SpanPoint<T>,
        psi: f64,
        p: &DVector<T>,
        pdot: &DVector<T>,
    ) -> PointSample<T> {
        let (mut y, mut ydot) = (DVector::zeros(row::COUNT), DVector::zeros(row::COUNT));
        Self::field_values(&pt.shapes, p, pdot, &mut y, &mut ydot);
        let aero = self.aero_loads(pt, psi, &y, &ydot);
        let foreshortening = pt.moderate.as_ref().map(|md| md.foreshortening_at(p, pdot));
        PointSample {
            y: field_array(&y),
            ydot: field_array(&ydot),
            aero,
            foreshortening,
        }
    }
}

impl RotorSystem<'_> {
    /// ∂F/∂x for the trim unknowns x = (θ₀, θ_1c, θ_1s, α_s, φ_s, λ) at (ψ, p, ṗ): n × 6, from
    /// the same hand-chained section tangents as [`Self::force_generic`]. The controls enter
    /// the strip loads exactly like the elastic twist (θ = φ + θ_c + θ_b, θ̇ = φ̇ + θ̇_c), the
    /// local inflow exactly like ẇ (W_z = −(λ + ẇ)), and θ̈_c and ∂λ/∂ψ linearly through the
    /// noncirculatory lift and moment (§4.3); K̄(θ_c) and the propeller moment add their own
    /// θ_c-derivatives. `inflow` are the inflow field's tangents along α_s and λ (the
    /// ε parts of [`InflowField::from_total`] in dual numbers); dK̄/dθ is the Chebyshev
    /// interpolant's own derivative. Exact: it drives the coupled trim iteration (§7.3) and gives
    /// the implicit sensitivities their trim directions (§9.3).
    pub fn force_trim_tangent(
        &self,
        psi: f64,
        p: &DVector<f64>,
        pdot: &DVector<f64>,
        inflow: [&InflowField<num_dual::Dual64>; 2],
    ) -> DMatrix<f64> {
        let n = self.model.labels.len();
        let control = self.flight.control_pitch(psi);
        let (tc, _, _) = control;
        let tc_sc = tc.sin_cos();
        let (s, c) = psi.sin_cos();
        // ∂(θ_c, θ̇_c, θ̈_c)/∂(θ₀, θ_1c, θ_1s).
        let d_theta = [[1.0, c, s], [0.0, -s, c], [0.0, -c, -s]];
        let (_, dk) = self.model.stiffness.eval(tc);
        let dk_p = dk * p;
        let mut out = DMatrix::<f64>::zeros(n, 6);
        for k in 0..3 {
            for i in 0..n {
                out[(i, k)] -= dk_p[i] * d_theta[0][k];
            }
        }
        let cbar = self.flight.aero.chord_over_radius;
        let (k_l, k_m) =
            crate::aero::strip::noncirculatory_gains(&self.flight.airfoil, &self.flight.aero);
        let nc = self.flight.airfoil.noncirculatory;
        let mut y = DVector::<f64>::zeros(row::COUNT);
        let mut ydot = DVector::<f64>::zeros(row::COUNT);
        let mut ws = self.moderate_workspace();
        for pt in &self.model.points {
            pt.shapes.mul_to(p, &mut y);
            pt.shapes.mul_to(pdot, &mut ydot);
            let kin = self.kinematics_as(pt, control, &y, &ydot, |v, _| v, |v| v);
            let lt = section_loads_tangent(
                &kin,
                &self.flight_state_as(pt.x, psi, |v| v),
                &self.flight.airfoil,
                &self.flight.aero,
            );
            let g = |o: usize, k: usize| lt.grad[o][k];
            // Per unit θ̈_c and per unit ∂λ/∂ψ: the noncirculatory loads in frame D, rotated to R
            // by T_DRᵀ (the columns of T_DR).
            let theta = kin.theta;
            let (st, ct) = theta.sin_cos();
            let t = crate::aero::strip::t_dr(kin.v_prime, kin.w_prime);
            let to_r = |fy: f64, fz: f64| -> [f64; 3] {
                std::array::from_fn(|j| t[1][j] * fy + t[2][j] * fz)
            };
            let (d_thdd, d_updot) = if nc {
                let l_th = k_l * 0.25 * cbar;
                let r_th = to_r(-l_th * st, l_th * ct);
                let r_up = to_r(k_l * st, -k_l * ct);
                (
                    [r_th[0], r_th[1], r_th[2], -k_m * 3.0 / 16.0 * cbar],
                    [r_up[0], r_up[1], r_up[2], 0.5 * k_m],
                )
            } else {
                ([0.0; 4], [0.0; 4])
            };
            let prop = -(2.0 * (tc + pt.builtin_pitch)).cos() * pt.mass * pt.km_diff;
            // ∂λ(x̄, ψ)/∂(α_s, λ) and ∂(∂λ/∂ψ)/∂(α_s, λ).
            let rates = inflow.map(|f| {
                let (l, lp) = f.lambda_and_rate(pt.x, (s, c));
                (l.eps, lp.eps)
            });
            let (dl, dlp) = (rates.map(|r| r.0), rates.map(|r| r.1));
            let weight = pt.weight;
            let mut dpx_dx = [0.0; 6];
            for (o, &r_out) in OUT_ROWS.iter().enumerate() {
                let per = [g(o, local::THETA), g(o, local::THETA_DOT), d_thdd[o]];
                let mut col = [0.0; 6];
                for (k, ck) in col.iter_mut().enumerate().take(3) {
                    *ck = per[0] * d_theta[0][k] + per[1] * d_theta[1][k] + per[2] * d_theta[2][k];
                    if o == 3 {
                        *ck += prop * d_theta[0][k];
                    }
                }
                for (m, k) in [(0, 3), (1, 5)] {
                    col[k] = g(o, local::W_DOT) * dl[m] + d_updot[o] * dlp[m];
                }
                if o == 0 {
                    dpx_dx = col;
                }
                for i in 0..n {
                    let si = pt.shapes[(r_out, i)];
                    for (k, ck) in col.iter().enumerate() {
                        out[(i, k)] += si * ck * weight;
                    }
                }
            }
            if let Some(md) = &pt.moderate {
                let dtheta = [d_theta[0][0], d_theta[0][1], d_theta[0][2]];
                md.add_trim_tangent(
                    &mut out,
                    &pt.moderate_input(tc_sc),
                    p,
                    &dpx_dx,
                    dtheta,
                    &mut ws,
                );
            }
        }
        out
    }
}

impl PeriodicSystem for RotorSystem<'_> {
    fn dim(&self) -> usize {
        self.model.labels.len()
    }

    fn mass(&self) -> &DMatrix<f64> {
        &self.mass
    }

    fn force(&self, psi: f64, p: &DVector<f64>, pdot: &DVector<f64>) -> ForceEval {
        let (f, df_dp, df_dpdot) = self.force_generic(psi, p, pdot);
        ForceEval { f, df_dp, df_dpdot }
    }

    fn force_value(&self, psi: f64, p: &DVector<f64>, pdot: &DVector<f64>) -> DVector<f64> {
        RotorSystem::force_value(self, psi, p, pdot)
    }
}

impl<T: Scalar> RotorSystem<'_, T> {
    /// F(ψ, p, ṗ), ∂F/∂p and ∂F/∂ṗ in the generic scalar (the [`PeriodicSystem`] force for f64).
    ///
    /// The section-load gradients over the local variables come from the hand-chained exact
    /// tangent [`section_loads_tangent`]; they are mapped to the modal coordinates by
    /// ∂F/∂p += w S_outᵀ (G_disp S_disp), ∂F/∂ṗ += w S_outᵀ (G_rate S_rate): per point the
    /// 4 × n products a = w G S_in (each output load's gradient over the modal coordinates),
    /// stacked over the points, then all rank-4 updates as one n × 4P × n product with the
    /// constant stacked output shapes. Agrees with
    /// [`Self::force_generic_dual_reference`] to rounding (tests/force_tangent.rs).
    #[allow(clippy::type_complexity)]
    pub fn force_generic(
        &self,
        psi: f64,
        p: &DVector<T>,
        pdot: &DVector<T>,
    ) -> (DVector<T>, DMatrix<T>, DMatrix<T>) {
        let n = self.model.labels.len();
        let control = self.flight.control_pitch(psi);
        let (tc, _, _) = control;
        let tc_sc = tc.sin_cos();
        let sin_2tc = (tc * 2.0).sin();
        let kbar = self.model.stiffness.value(tc);
        let mut f = -(&kbar * p) - &self.model.coriolis * pdot;
        let mut df_dp = -kbar;
        let mut df_dpdot = -self.model.coriolis.clone();
        // Row 4k + o of a_disp (a_rate): w ∂l_o/∂p (∂l_o/∂ṗ) at point k, so that
        // ∂F/∂p += S_out a_disp with S_out = self.out_shapes (one GEMM after the loop).
        let rows = 4 * self.model.points.len();
        let mut a_disp = DMatrix::<T>::zeros(rows, n);
        let mut a_rate = DMatrix::<T>::zeros(rows, n);
        let mut y = DVector::<T>::zeros(row::COUNT);
        let mut ydot = DVector::<T>::zeros(row::COUNT);
        let moderate = self.has_moderate_terms();
        let mut ws = self.moderate_workspace();
        let nm = if moderate { n } else { 0 };
        let (mut dpx_dp, mut dpx_dpdot) = (DVector::<T>::zeros(nm), DVector::<T>::zeros(nm));
        for (ip, pt) in self.model.points.iter().enumerate() {
            pt.shapes.mul_to(p, &mut y);
            pt.shapes.mul_to(pdot, &mut ydot);
            let kin = self.kinematics_as(pt, control, &y, &ydot, |v, _| v, |v| v);
            let lt = section_loads_tangent(
                &kin,
                &self.flight_state_as(pt.x, psi, |v| v),
                &self.flight.airfoil,
                &self.flight.aero,
            );
            let l = lt.loads;
            Self::add_point_force(&mut f, pt, tc, sin_2tc, [l.px, l.py, l.pz, l.q_phi]);
            // The weighted gradients over the field rows, input-major so that the four outputs
            // of one input form a contiguous (vectorizable) block; the loads do not depend on w
            // itself (only on its slope and rate), so that input is left out.
            let g_disp: [[T; 4]; 5] = std::array::from_fn(|k| {
                let k = DISP_INPUTS[k];
                std::array::from_fn(|o| lt.grad[o][k] * pt.weight)
            });
            let g_rate: [[T; 4]; 5] = std::array::from_fn(|k| {
                std::array::from_fn(|o| lt.grad[o][local::U_DOT + k] * pt.weight)
            });
            let nrows = pt.shapes.nrows();
            for (j, col) in pt.shapes.as_slice().chunks_exact(nrows).enumerate() {
                let mut ad = [T::zero(); 4];
                let mut ar = [T::zero(); 4];
                for k in 0..5 {
                    let xd = col[DISP_ROWS[DISP_INPUTS[k]]];
                    let xr = col[RATE_ROWS[k]];
                    for o in 0..4 {
                        ad[o] += g_disp[k][o] * xd;
                        ar[o] += g_rate[k][o] * xr;
                    }
                }
                let base = j * rows + 4 * ip;
                a_disp.as_mut_slice()[base..base + 4].copy_from_slice(&ad);
                a_rate.as_mut_slice()[base..base + 4].copy_from_slice(&ar);
                if moderate {
                    dpx_dp[j] = ad[0];
                    dpx_dpdot[j] = ar[0];
                }
            }
            if let Some(md) = &pt.moderate {
                md.add_force_and_tangent(
                    &mut f,
                    &mut df_dp,
                    &mut df_dpdot,
                    &pt.moderate_input(tc_sc),
                    p,
                    pdot,
                    ydot[row::V],
                    l.px,
                    &dpx_dp,
                    &dpx_dpdot,
                    &mut ws,
                );
            }
        }
        // Σ_points w S_outᵀ G S_in as one product (BLAS-like kernels for f64).
        T::gemm_acc(&mut df_dp, &self.out_shapes, &a_disp);
        T::gemm_acc(&mut df_dpdot, &self.out_shapes, &a_rate);
        (f, df_dp, df_dpdot)
    }

    /// The reference for [`Self::force_generic`]: the same F, ∂F/∂p, ∂F/∂ṗ with the section
    /// tangents from forward-mode duals over the eleven local kinematic variables pushed
    /// through the whole strip computation [`section_loads`]. About twice the cost; kept to
    /// verify the hand-chained tangents (tests/force_tangent.rs) and for the benches. The
    /// linear model's terms only: the moderate-deflection terms have their own checks
    /// (tests/moderate_deflection.rs).
    #[allow(clippy::type_complexity)]
    pub fn force_generic_dual_reference(
        &self,
        psi: f64,
        p: &DVector<T>,
        pdot: &DVector<T>,
    ) -> (DVector<T>, DMatrix<T>, DMatrix<T>) {
        let n = self.model.labels.len();
        let control = self.flight.control_pitch(psi);
        let (tc, _, _) = control;
        let kbar = self.model.stiffness.value(tc);
        let mut f = -(&kbar * p) - &self.model.coriolis * pdot;
        let mut df_dp = -kbar;
        let mut df_dpdot = -self.model.coriolis.clone();
        for pt in &self.model.points {
            let y = &pt.shapes * p;
            let ydot = &pt.shapes * pdot;
            let kin = self.kinematics_as(
                pt,
                control,
                &y,
                &ydot,
                |v, k| Local::<T>::from_re(v).derivative(k),
                Local::<T>::from_re,
            );
            let l = section_loads(
                &kin,
                &self.flight_state_as(pt.x, psi, Local::<T>::from_re),
                &self.flight.airfoil,
                &self.flight.aero,
            );
            let loads = Self::distributed(pt, tc, [l.px.re, l.py.re, l.pz.re, l.q_phi.re]);
            let grads = [&l.px.eps, &l.py.eps, &l.pz.eps, &l.q_phi.eps];
            // ∂F/∂p += w S_outᵀ (G_disp S_disp), ∂F/∂ṗ += w S_outᵀ (G_rate S_rate): first the
            // 4 × n products a = G S_in (each output load's gradient over the modal
            // coordinates), then the rank-4 update — 4·11·n + 8·n² operations instead of
            // 4·11·n² for the term-by-term sum.
            let mut a_disp = [[T::zero(); MAX_LOCAL_MODES]; 4];
            let mut a_rate = [[T::zero(); MAX_LOCAL_MODES]; 4];
            let wide = n > MAX_LOCAL_MODES;
            for (o, &r_out) in OUT_ROWS.iter().enumerate() {
                let s_out = pt.shapes.row(r_out);
                for i in 0..n {
                    f[i] += s_out[i] * loads[o] * pt.weight;
                }
                let g = grads[o].unwrap_generic(Const::<NLOC>, nalgebra::U1);
                if wide {
                    // Rare (more than MAX_LOCAL_MODES modes): the term-by-term sum.
                    for (k, &r_in) in DISP_ROWS.iter().enumerate() {
                        let s_in = pt.shapes.row(r_in);
                        for i in 0..n {
                            let a = s_out[i] * g[k] * pt.weight;
                            for j in 0..n {
                                df_dp[(i, j)] += a * s_in[j];
                            }
                        }
                    }
                    for (k, &r_in) in RATE_ROWS.iter().enumerate() {
                        let s_in = pt.shapes.row(r_in);
                        for i in 0..n {
                            let a = s_out[i] * g[6 + k] * pt.weight;
                            for j in 0..n {
                                df_dpdot[(i, j)] += a * s_in[j];
                            }
                        }
                    }
                    continue;
                }
                for (k, &r_in) in DISP_ROWS.iter().enumerate() {
                    let gk = g[k] * pt.weight;
                    for (j, a) in a_disp[o].iter_mut().enumerate().take(n) {
                        *a += gk * pt.shapes[(r_in, j)];
                    }
                }
                for (k, &r_in) in RATE_ROWS.iter().enumerate() {
                    let gk = g[6 + k] * pt.weight;
                    for (j, a) in a_rate[o].iter_mut().enumerate().take(n) {
                        *a += gk * pt.shapes[(r_in, j)];
                    }
                }
            }
            if !wide {
                for (o, &r_out) in OUT_ROWS.iter().enumerate() {
                    for i in 0..n {
                        let si = pt.shapes[(r_out, i)];
                        for j in 0..n {
                            df_dp[(i, j)] += si * a_disp[o][j];
                            df_dpdot[(i, j)] += si * a_rate[o][j];
                        }
                    }
                }
            }
        }
        (f, df_dp, df_dpdot)
    }
}

/// The reusable buffers and the result of [`RotorSystem::force_tangent_into`]: ∂F/∂p and
/// ∂F/∂ṗ, and the per-call work arrays of the tangent product. The Floquet transition
/// evaluates the tangents at 2·N_step + 1 azimuths; keeping these between calls removes the
/// allocations of [`RotorSystem::force_generic`] from that loop.
#[derive(Debug, Clone)]
pub struct ForceTangent<T: Scalar = f64> {
    /// [∂F/∂p, ∂F/∂ṗ] side by side (n × 2n), so that both come from one product with the
    /// stacked output shapes.
    tangents: DMatrix<T>,
    /// K̄(θ_c) (n × n).
    kbar: DMatrix<T>,
    /// The stacked weighted load gradients of `force_generic` over p and ṗ side by side:
    /// [a_disp, a_rate] (4·points × 2n).
    a: DMatrix<T>,
    /// Field values and rates at one point.
    y: DVector<T>,
    ydot: DVector<T>,
    /// The moderate-deflection terms' buffers, when the model has them.
    moderate: Option<ModerateTangent<T>>,
}

/// The buffers of the moderate-deflection terms in [`RotorSystem::force_tangent_into`]: the
/// output shapes with each point's axial column S_u − A p (the rank-one −A p (w∂p_x/∂·)ᵀ
/// taken into the load-gradient product) and A p.
#[derive(Debug, Clone)]
struct ModerateTangent<T: Scalar> {
    out_shapes: DMatrix<T>,
    a_p: Vec<T>,
}

impl<T: Scalar> ForceTangent<T> {
    /// Buffers sized for `system` (n modes, its span points).
    pub fn new(system: &RotorSystem<'_, T>) -> Self {
        let n = system.model.labels.len();
        let rows = 4 * system.model.points.len();
        Self {
            tangents: DMatrix::zeros(n, 2 * n),
            kbar: DMatrix::zeros(n, n),
            a: DMatrix::zeros(rows, 2 * n),
            y: DVector::zeros(row::COUNT),
            ydot: DVector::zeros(row::COUNT),
            moderate: system
                .model
                .points
                .iter()
                .any(|pt| pt.moderate.is_some())
                .then(|| ModerateTangent {
                    out_shapes: DMatrix::zeros(n, rows),
                    a_p: vec![T::zero(); n],
                }),
        }
    }

    /// ∂F/∂p (n × n) of the last [`RotorSystem::force_tangent_into`].
    pub fn df_dp(&self) -> DMatrixView<'_, T> {
        self.tangents.columns(0, self.kbar.ncols())
    }

    /// ∂F/∂ṗ (n × n) of the last [`RotorSystem::force_tangent_into`].
    pub fn df_dpdot(&self) -> DMatrixView<'_, T> {
        let n = self.kbar.ncols();
        self.tangents.columns(n, n)
    }
}

impl<T: Scalar> RotorSystem<'_, T> {
    /// ∂F/∂p and ∂F/∂ṗ of [`Self::force_generic`] without F, into `out`
    /// ([`ForceTangent::df_dp`], [`ForceTangent::df_dpdot`]).
    ///
    /// The linearized stability system needs only the tangents, at every RK4 stage point, so
    /// this skips what only F needs (K̄p, C̄ṗ, the centrifugal and propeller loads and their
    /// projection), computes sinψ and cosψ once per azimuth instead of twice per span point,
    /// forms only the field rows the strip loads read, multiplies the stacked output shapes
    /// with [a_disp, a_rate] in one product instead of two, and allocates nothing. The
    /// moderate-deflection terms come from the model's span-summed tensors
    /// ([`ModerateTensors`]) and the per-point p_x terms, the same sums as `force_generic`'s
    /// per-point tangents in another order. Otherwise the operations are those of
    /// `force_generic` in the same order: with the linear structure the tangents are the same
    /// to the last bit, with the moderate-deflection terms to rounding (tests/force_tangent.rs
    /// compares them). Terms added to `force_generic`'s tangents must be added here too.
    pub fn force_tangent_into(
        &self,
        psi: f64,
        p: &DVector<T>,
        pdot: &DVector<T>,
        out: &mut ForceTangent<T>,
    ) {
        let n = self.model.labels.len();
        let control = self.flight.control_pitch(psi);
        let (tc, _, _) = control;
        let tc_sc = tc.sin_cos();
        // [∂F/∂p, ∂F/∂ṗ] = [−K̄(θ_c), −C̄] + … (as `-kbar` and `-coriolis.clone()`).
        self.model.stiffness.value_into(tc, &mut out.kbar);
        let (dp, dpd) = out.tangents.as_mut_slice().split_at_mut(n * n);
        for (d, &k) in dp.iter_mut().zip(out.kbar.as_slice()) {
            *d = -k;
        }
        for (d, &c) in dpd.iter_mut().zip(self.model.coriolis.as_slice()) {
            *d = -c;
        }
        let rows = 4 * self.model.points.len();
        // The strip loads' sin_cos of ψ (in T) and the inflow's (in f64): the same values as
        // `section_loads_tangent` and `flight_state_as` compute at every point.
        let sc = psi.sin_cos();
        let sc_t = T::from(psi).sin_cos();
        let ForceTangent {
            a,
            y,
            ydot,
            moderate,
            tangents,
            ..
        } = out;
        let (a_disp, a_rate) = a.as_mut_slice().split_at_mut(n * rows);
        let tensors = self.model.moderate_tensors.as_ref();
        // The buffers exist when some point has moderate-deflection data, and then the model
        // must carry their tensors (`ModerateTensors::build` of its points).
        debug_assert_eq!(moderate.is_some(), tensors.is_some());
        if let (Some(mt), Some(_)) = (moderate.as_mut(), tensors) {
            mt.out_shapes.copy_from(&self.out_shapes);
        }
        for (ip, pt) in self.model.points.iter().enumerate() {
            Self::field_values(&pt.shapes, p, pdot, y, ydot);
            let kin = self.kinematics_as(pt, control, y, ydot, |v, _| v, |v| v);
            let flight = self.flight_state_at(pt.x, psi, sc);
            let lt = section_loads_tangent_at(
                &kin,
                &flight,
                sc_t,
                &self.flight.airfoil,
                &self.flight.aero,
            );
            Self::gradient_rows(pt, &lt.grad, 4 * ip, rows, a_disp, a_rate);
            if let (Some(md), Some(mt), Some(_)) = (&pt.moderate, moderate.as_mut(), tensors) {
                // The p_x terms of the point (module docs of `moderate_tensor`): −w p_x A into
                // ∂F/∂p, and S_u − A p as its axial output shape for the product below.
                md.foreshortening_times(p.as_slice(), &mut mt.a_p);
                let axial = mt.out_shapes.column_mut(4 * ip);
                for (o, &ap) in axial.into_iter().zip(&mt.a_p) {
                    *o -= ap;
                }
                let tension = -(lt.loads.px * pt.weight);
                let dp = &mut tangents.as_mut_slice()[..n * n];
                for (d, &aij) in dp.iter_mut().zip(md.foreshortening.as_slice()) {
                    *d += aij * tension;
                }
            }
        }
        match (moderate.as_ref(), tensors) {
            (Some(mt), Some(tensors)) => {
                T::gemm_acc(tangents, &mt.out_shapes, a);
                let (dp, dpd) = tangents.as_mut_slice().split_at_mut(n * n);
                tensors.add_tangent(dp, dpd, p.as_slice(), pdot.as_slice(), tc_sc);
            }
            _ => T::gemm_acc(tangents, &self.out_shapes, a),
        }
    }

    /// y = S p and ẏ = S ṗ on the field rows the strip kinematics read ([`DISP_ROWS`],
    /// [`RATE_ROWS`]; the others are left as they are). The sums are those of `mul_to`
    /// (nalgebra's matrix–vector product: the first column's term, then each further column's
    /// term added, in column order), so the values are the same; one pass over S without the
    /// per-column calls and the rows nobody reads.
    fn field_values(
        shapes: &DMatrix<T>,
        p: &DVector<T>,
        pdot: &DVector<T>,
        y: &mut DVector<T>,
        ydot: &mut DVector<T>,
    ) {
        let (ys, yds) = (y.as_mut_slice(), ydot.as_mut_slice());
        let (p, pdot) = (p.as_slice(), pdot.as_slice());
        let mut cols = shapes.as_slice().chunks_exact(shapes.nrows());
        let Some(first) = cols.next() else {
            ys.fill(T::zero());
            yds.fill(T::zero());
            return;
        };
        // The sums in locals (registers), written out once.
        let mut d: [T; 6] = std::array::from_fn(|k| first[DISP_ROWS[k]] * p[0]);
        let mut r: [T; 5] = std::array::from_fn(|k| first[RATE_ROWS[k]] * pdot[0]);
        for (col, (&pj, &pdj)) in cols.zip(p.iter().zip(pdot).skip(1)) {
            let col = &col[..row::COUNT];
            for (dk, &row) in d.iter_mut().zip(&DISP_ROWS) {
                *dk = col[row] * pj + *dk;
            }
            for (rk, &row) in r.iter_mut().zip(&RATE_ROWS) {
                *rk = col[row] * pdj + *rk;
            }
        }
        for (&v, &row) in d.iter().zip(&DISP_ROWS) {
            ys[row] = v;
        }
        for (&v, &row) in r.iter().zip(&RATE_ROWS) {
            yds[row] = v;
        }
    }

    /// Rows `base..base + 4` of the stacked gradients of [`Self::force_generic`]: w ∂l_o/∂p and
    /// w ∂l_o/∂ṗ at one point (the same loop as there), written into the column-major storage
    /// (`rows` rows) of a_disp and a_rate.
    fn gradient_rows(
        pt: &SpanPoint<T>,
        grad: &[[T; NLOC]; 4],
        base: usize,
        rows: usize,
        disp: &mut [T],
        rate: &mut [T],
    ) {
        let g_disp: [[T; 4]; 5] = std::array::from_fn(|k| {
            let k = DISP_INPUTS[k];
            std::array::from_fn(|o| grad[o][k] * pt.weight)
        });
        let g_rate: [[T; 4]; 5] =
            std::array::from_fn(|k| std::array::from_fn(|o| grad[o][local::U_DOT + k] * pt.weight));
        let nrows = pt.shapes.nrows();
        let shapes = pt.shapes.as_slice();
        // One pass for the displacements and one for the rates (the same sums as the joint
        // loop of `force_generic`): each pass's 20 gradients fit the registers.
        let disp_rows: [usize; 5] = std::array::from_fn(|k| DISP_ROWS[DISP_INPUTS[k]]);
        for (g, in_rows, out) in [(&g_disp, disp_rows, disp), (&g_rate, RATE_ROWS, rate)] {
            for (j, col) in shapes.chunks_exact(nrows).enumerate() {
                let col = &col[..row::COUNT];
                let mut acc = [T::zero(); 4];
                for (gk, &r) in g.iter().zip(&in_rows) {
                    let x = col[r];
                    for o in 0..4 {
                        acc[o] += gk[o] * x;
                    }
                }
                let at = j * rows + base;
                out[at..at + 4].copy_from_slice(&acc);
            }
        }
    }
}
