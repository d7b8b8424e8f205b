//! Finite element in time (FET) for a periodic second-order system (PHYSICS.md §5.2–§5.4).
//!
//! System: M p̈ = F(ψ, p, ṗ), M constant (n × n), p(ψ + 2π) = p(ψ).
//!
//! Hamilton's weak form (§5.2), after integrating the inertia term by parts (periodicity cancels
//! the boundary term):
//!
//! ```text
//! ∫₀^{2π} δyᵀ Q dψ = 0,   y = [p; ṗ],  δy = [δp; δṗ],  Q = [F; M ṗ].
//! ```
//!
//! Discretization (§5.3): N_t elements of length Δψ = 2π/N_t, quartic Lagrange shape functions
//! H_j(s) on s = 0, ¼, ½, ¾, 1, neighbouring elements share their end node and the last node of
//! the last element is node 0 (wrap-around), so there are 4N_t nodal vectors ξ_g (node g at
//! ψ_g = g·Δψ/4) and 4N_t·n unknowns, ordered node-major: ξ[g·n + i].
//!
//! Newton (§5.4): R_e = ∫_e 𝐇ᵀQ dψ, J_e = ∫_e 𝐇ᵀ K_t 𝐇 dψ with
//! K_t = [∂F/∂p, ∂F/∂ṗ; 0, M], Gauss–Legendre quadrature per element, J Δξ = −R (J factored by
//! condensing each element's interior nodes, [`super::fet_factor`]),
//! converged when ‖Δξ‖∞ < tolerance. The system supplies its own tangents.
//!
//! Implicit sensitivities (§9.3): at the converged ξ, dξ/dD = −J⁻¹ ∂R/∂D with
//! ∂R/∂D = Σ_e ∫_e Hᵀ ∂F/∂D dψ (M independent of D).

use super::fet_factor::FetFactor;
use crate::scalar::Scalar;
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;
use std::sync::Arc;

/// One evaluation of the right-hand side F of M p̈ = F and its tangents.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceEval {
    /// F(ψ, p, ṗ), length n.
    pub f: DVector<f64>,
    /// ∂F/∂p, n × n.
    pub df_dp: DMatrix<f64>,
    /// ∂F/∂ṗ, n × n.
    pub df_dpdot: DMatrix<f64>,
}

/// A periodic (period 2π in ψ) second-order system M p̈ = F(ψ, p, ṗ) with constant M.
/// `Sync`, because the residual evaluates the forces at its quadrature points in parallel.
pub trait PeriodicSystem: Sync {
    /// Number of generalized coordinates n.
    fn dim(&self) -> usize;
    /// The constant mass matrix M (n × n).
    fn mass(&self) -> &DMatrix<f64>;
    /// F and its exact tangents at (ψ, p, ṗ).
    fn force(&self, psi: f64, p: &DVector<f64>, pdot: &DVector<f64>) -> ForceEval;
    /// F alone (systems whose tangents are costly override this).
    fn force_value(&self, psi: f64, p: &DVector<f64>, pdot: &DVector<f64>) -> DVector<f64> {
        self.force(psi, p, pdot).f
    }
}

/// FET settings (defaults: the paper's N_t = 4 with quartic elements; §5.3).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FetSettings {
    /// Number of time elements N_t over one revolution.
    pub time_elements: usize,
    /// Gauss–Legendre points per element (≥ 6; 8 integrates the quartic products exactly).
    pub gauss_points: usize,
    /// Newton convergence tolerance on ‖Δξ‖∞.
    pub tolerance: f64,
    /// Newton iteration limit.
    pub max_iterations: usize,
}

impl Default for FetSettings {
    fn default() -> Self {
        Self {
            time_elements: 4,
            gauss_points: 8,
            tolerance: 1e-10,
            max_iterations: 50,
        }
    }
}

impl FetSettings {
    pub fn validate(&self) -> Result<(), FetError> {
        let bad = |field: &'static str, reason: &'static str| {
            Err(FetError::InvalidSettings { field, reason })
        };
        if self.time_elements == 0 || self.time_elements > 256 {
            return bad("time_elements", "must lie in 1..=256");
        }
        if self.gauss_points < 6 || self.gauss_points > 32 {
            return bad("gauss_points", "must lie in 6..=32");
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance <= 1e-8) {
            return bad("tolerance", "must be finite, positive and at most 1e-8");
        }
        if self.max_iterations == 0 || self.max_iterations > 1000 {
            return bad("max_iterations", "must lie in 1..=1000");
        }
        Ok(())
    }
}

/// Why a periodic solve failed (shared by the FET and harmonic balance).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FetError {
    #[error("periodic Newton did not converge in {iterations} iterations (‖Δξ‖∞ = {residual:e})")]
    NotConverged { iterations: usize, residual: f64 },
    #[error("non-finite value in the periodic solve (iteration {iteration})")]
    NonFinite { iteration: usize },
    #[error("singular Newton Jacobian at iteration {iteration}")]
    SingularJacobian { iteration: usize },
    #[error("the solution's Jacobian belongs to a neighbouring state (chord steps); re-solve by Newton for implicit sensitivities")]
    StaleJacobian,
    #[error("invalid setting {field}: {reason}")]
    InvalidSettings {
        field: &'static str,
        reason: &'static str,
    },
    #[error("dimension mismatch: {what} has {found}, expected {expected}")]
    Dimension {
        what: &'static str,
        expected: usize,
        found: usize,
    },
}

/// Newton statistics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FetInfo {
    /// Newton iterations used.
    pub iterations: usize,
    /// ‖R‖∞ of the weak-form residual at the last Newton iterate (the returned solution less
    /// its final update, ‖Δξ‖∞ < tolerance).
    pub residual_norm: f64,
    /// ‖Δξ‖∞ of the last Newton update.
    pub step_norm: f64,
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on P_n, cos initial guesses).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * z * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            // n ≥ 1: p1 = P_n, p0 = P_{n−1}.
            let (pn, pn1) = if n == 1 { (z, 1.0) } else { (p1, p0) };
            dp = n as f64 * (z * pn - pn1) / (z * z - 1.0);
            let dz = pn / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        let wi = 2.0 / ((1.0 - z * z) * dp * dp);
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    (x, w)
}

/// Quartic Lagrange shape functions on s = 0, ¼, ½, ¾, 1 and their s-derivatives.
pub fn quartic_shape(s: f64) -> ([f64; 5], [f64; 5]) {
    let nodes = [0.0, 0.25, 0.5, 0.75, 1.0];
    let mut h = [0.0; 5];
    let mut dh = [0.0; 5];
    for j in 0..5 {
        let mut denom = 1.0;
        for k in 0..5 {
            if k != j {
                denom *= nodes[j] - nodes[k];
            }
        }
        let mut prod = 1.0;
        let mut dsum = 0.0;
        for k in 0..5 {
            if k == j {
                continue;
            }
            prod *= s - nodes[k];
            let mut term = 1.0;
            for (m, sm) in nodes.iter().enumerate() {
                if m != j && m != k {
                    term *= s - sm;
                }
            }
            dsum += term;
        }
        h[j] = prod / denom;
        dh[j] = dsum / denom;
    }
    (h, dh)
}

/// Precomputed quadrature of one element (identical for all elements).
#[derive(Debug, Clone)]
struct ElementQuadrature {
    /// Gauss abscissae in s ∈ [0, 1].
    s: Vec<f64>,
    /// Weights times Δψ.
    w: Vec<f64>,
    h: Vec<[f64; 5]>,
    /// dH/dψ = (dH/ds)/Δψ.
    dh: Vec<[f64; 5]>,
    dpsi: f64,
}

impl ElementQuadrature {
    fn new(time_elements: usize, gauss_points: usize) -> Self {
        let dpsi = 2.0 * PI / time_elements as f64;
        let (x, w) = gauss_legendre(gauss_points);
        let s: Vec<f64> = x.iter().map(|xi| 0.5 * (xi + 1.0)).collect();
        let w = w.iter().map(|wi| 0.5 * wi * dpsi).collect();
        let (h, dh) = s
            .iter()
            .map(|&si| {
                let (h, d) = quartic_shape(si);
                (h, d.map(|v| v / dpsi))
            })
            .unzip();
        Self { s, w, h, dh, dpsi }
    }
}

/// Global node index of local node j of element e (wrap-around connectivity).
fn global_node(e: usize, j: usize, n_nodes: usize) -> usize {
    (4 * e + j) % n_nodes
}

fn interpolate<T: Scalar>(
    xi: &DVector<T>,
    e: usize,
    h: &[f64; 5],
    dh: &[f64; 5],
    n: usize,
    n_nodes: usize,
) -> (DVector<T>, DVector<T>) {
    let mut p = DVector::<T>::zeros(n);
    let mut pd = DVector::<T>::zeros(n);
    for j in 0..5 {
        let g = global_node(e, j, n_nodes);
        for i in 0..n {
            let x = xi[g * n + i];
            p[i] += x * h[j];
            pd[i] += x * dh[j];
        }
    }
    (p, pd)
}

fn check_force(ev: &ForceEval, n: usize) -> Result<(), FetError> {
    if ev.f.len() != n {
        return Err(FetError::Dimension {
            what: "force",
            expected: n,
            found: ev.f.len(),
        });
    }
    if ev.df_dp.shape() != (n, n) || ev.df_dpdot.shape() != (n, n) {
        return Err(FetError::Dimension {
            what: "force tangent rows",
            expected: n,
            found: ev.df_dp.nrows().min(ev.df_dpdot.nrows()),
        });
    }
    Ok(())
}

/// `f(ψ, p, ṗ)` at every quadrature point of every element, in element-major order, with
/// (p, ṗ) interpolated from ξ (n modes) and handed over by value, evaluated in parallel
/// ([`crate::parallel`]): the points are independent, and each value is the one a sequential
/// loop would give, so what the callers sum from them in this order does not depend on the
/// thread count.
fn at_quadrature_points<R: Send>(
    xi: &DVector<f64>,
    n: usize,
    nt: usize,
    quad: &ElementQuadrature,
    f: impl Fn(f64, DVector<f64>, DVector<f64>) -> R + Sync + Send,
) -> Vec<R> {
    let n_nodes = 4 * nt;
    let nq = quad.s.len();
    crate::parallel::map(nt * nq, |k| {
        let (e, q) = (k / nq, k % nq);
        let psi = e as f64 * quad.dpsi + quad.s[q] * quad.dpsi;
        let (p, pd) = interpolate(xi, e, &quad.h[q], &quad.dh[q], n, n_nodes);
        f(psi, p, pd)
    })
}

/// The force (and its tangents when asked) and ṗ at every quadrature point
/// ([`at_quadrature_points`]).
fn quadrature_forces<S: PeriodicSystem + ?Sized>(
    system: &S,
    xi: &DVector<f64>,
    nt: usize,
    quad: &ElementQuadrature,
    with_jacobian: bool,
) -> Vec<(DVector<f64>, ForceEval)> {
    at_quadrature_points(xi, system.dim(), nt, quad, |psi, p, pd| {
        // Forces with tangents only when the Jacobian is wanted.
        let ev = if with_jacobian {
            system.force(psi, &p, &pd)
        } else {
            ForceEval {
                f: system.force_value(psi, &p, &pd),
                df_dp: DMatrix::zeros(0, 0),
                df_dpdot: DMatrix::zeros(0, 0),
            }
        };
        (pd, ev)
    })
}

/// Assemble the weak-form residual R and Jacobian J at ξ.
fn assemble<S: PeriodicSystem + ?Sized>(
    system: &S,
    xi: &DVector<f64>,
    nt: usize,
    quad: &ElementQuadrature,
    with_jacobian: bool,
) -> Result<(DVector<f64>, DMatrix<f64>), FetError> {
    let n = system.dim();
    let n_nodes = 4 * nt;
    let size = n_nodes * n;
    let m = system.mass();
    let mut r = DVector::zeros(size);
    let mut jac = if with_jacobian {
        DMatrix::zeros(size, size)
    } else {
        DMatrix::zeros(0, 0)
    };
    let forces = quadrature_forces(system, xi, nt, quad, with_jacobian);
    let nq = quad.s.len();
    for (k, (pd, ev)) in forces.iter().enumerate() {
        let (e, q) = (k / nq, k % nq);
        let (h, dh, w) = (&quad.h[q], &quad.dh[q], quad.w[q]);
        if with_jacobian {
            check_force(ev, n)?;
        } else if ev.f.len() != n {
            return Err(FetError::Dimension {
                what: "force",
                expected: n,
                found: ev.f.len(),
            });
        }
        let f = &ev.f;
        let mpd = m * pd;
        for j in 0..5 {
            let gj = global_node(e, j, n_nodes);
            let mut rows = r.rows_mut(gj * n, n);
            rows.axpy(w * h[j], f, 1.0);
            rows.axpy(w * dh[j], &mpd, 1.0);
        }
        if with_jacobian {
            let (kp, kv) = (&ev.df_dp, &ev.df_dpdot);
            for j in 0..5 {
                let gj = global_node(e, j, n_nodes);
                for k in 0..5 {
                    let gk = global_node(e, k, n_nodes);
                    let (a, b, c) = (w * h[j] * h[k], w * h[j] * dh[k], w * dh[j] * dh[k]);
                    // blk += K_p a + K_v b + M c, entry by entry (no temporaries).
                    let mut blk = jac.view_mut((gj * n, gk * n), (n, n));
                    for col in 0..n {
                        for row in 0..n {
                            blk[(row, col)] +=
                                kp[(row, col)] * a + kv[(row, col)] * b + m[(row, col)] * c;
                        }
                    }
                }
            }
        }
    }
    Ok((r, jac))
}

fn inf_norm(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0_f64, |a, x| a.max(x.abs()))
}

fn all_finite(v: &DVector<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The weak-form residual R(ξ) and (if `with_jacobian`) its Jacobian J = ∂R/∂ξ at any nodal
/// vector ξ (node-major, length 4N_t·n), with the quadrature of `settings`. Exposed for coupled
/// solvers (trim: ∂R/∂x by evaluating with perturbed or dual-number controls) and for checks.
pub fn residual<S: PeriodicSystem + ?Sized>(
    system: &S,
    settings: &FetSettings,
    xi: &DVector<f64>,
    with_jacobian: bool,
) -> Result<(DVector<f64>, DMatrix<f64>), FetError> {
    settings.validate()?;
    let size = 4 * settings.time_elements * system.dim();
    if xi.len() != size {
        return Err(FetError::Dimension {
            what: "nodal vector",
            expected: size,
            found: xi.len(),
        });
    }
    let quad = ElementQuadrature::new(settings.time_elements, settings.gauss_points);
    assemble(system, xi, settings.time_elements, &quad, with_jacobian)
}

/// The weak-form residual R(ξ) alone, in the generic scalar, for M p̈ = F with the force given
/// by `force(ψ, p, ṗ)` (n coordinates): with dual ξ, M and F it is the directional derivative
/// of R used by the implicit sensitivities (§9.3).
pub fn residual_generic<T: Scalar>(
    n: usize,
    mass: &DMatrix<T>,
    mut force: impl FnMut(f64, &DVector<T>, &DVector<T>) -> DVector<T>,
    settings: &FetSettings,
    xi: &DVector<T>,
) -> Result<DVector<T>, FetError> {
    settings.validate()?;
    let nt = settings.time_elements;
    let n_nodes = 4 * nt;
    if xi.len() != n_nodes * n {
        return Err(FetError::Dimension {
            what: "nodal vector",
            expected: n_nodes * n,
            found: xi.len(),
        });
    }
    let quad = ElementQuadrature::new(nt, settings.gauss_points);
    let mut r = DVector::<T>::zeros(n_nodes * n);
    for e in 0..nt {
        let psi_e = e as f64 * quad.dpsi;
        for q in 0..quad.s.len() {
            let (h, dh, w) = (&quad.h[q], &quad.dh[q], quad.w[q]);
            let psi = psi_e + quad.s[q] * quad.dpsi;
            let (p, pd) = interpolate(xi, e, h, dh, n, n_nodes);
            let f = force(psi, &p, &pd);
            let mpd = mass * &pd;
            for j in 0..5 {
                let gj = global_node(e, j, n_nodes);
                for i in 0..n {
                    r[gj * n + i] += f[i] * (w * h[j]) + mpd[i] * (w * dh[j]);
                }
            }
        }
    }
    Ok(r)
}

/// The converged periodic response.
#[derive(Debug, Clone)]
pub struct FetSolution {
    /// Number of time elements N_t.
    pub time_elements: usize,
    /// Number of generalized coordinates n.
    pub dim: usize,
    /// Nodal values ξ_g, g = 0..4N_t, node g at ψ_g = 2πg/(4N_t).
    pub nodes: Vec<DVector<f64>>,
    pub info: FetInfo,
    gauss_points: usize,
    jacobian: DMatrix<f64>,
    /// Whether `jacobian` and `factor` were assembled at the solution (the last iteration was a
    /// Newton step) rather than reused from a neighbouring state (chord steps).
    jacobian_current: bool,
    /// The factorized `jacobian` (shared by clones; `None` for [`FetSolution::with_nodes`]).
    factor: Option<Arc<FetFactor>>,
}

/// Solve M p̈ = F(ψ, p, ṗ) periodically by the FET, starting from ξ = 0.
pub fn solve<S: PeriodicSystem + ?Sized>(
    system: &S,
    settings: &FetSettings,
) -> Result<FetSolution, FetError> {
    let size = 4 * settings.time_elements * system.dim();
    solve_from(system, settings, &DVector::zeros(size))
}

/// Solve starting from the nodal vector `xi0` (node-major, length 4N_t·n), e.g. the previous
/// trim iterate, by full Newton.
pub fn solve_from<S: PeriodicSystem + ?Sized>(
    system: &S,
    settings: &FetSettings,
    xi0: &DVector<f64>,
) -> Result<FetSolution, FetError> {
    newton(system, settings, xi0, None, false)
}

/// Largest contraction ‖Δξ_k‖/‖Δξ_{k−1}‖ accepted from a reused (chord) factorization before
/// the Jacobian is re-assembled at the current iterate.
const CHORD_CONTRACTION: f64 = 0.3;

/// Solve from `xi0`, first by chord iterations with `reuse` — the factorized Jacobian of a
/// nearby solution (the previous trim iterate) — and by full Newton from the first iterate where
/// the chord iteration contracts by less than [`CHORD_CONTRACTION`] per step (§5.4).
///
/// A chord step costs one residual (forces without tangents) and one back-substitution instead of
/// an assembly with tangents and a factorization. Its convergence is linear with ratio θ; with
/// θ ≤ 0.3 the remaining error after a step of size ‖Δξ‖ is at most θ/(1−θ)‖Δξ‖ < ‖Δξ‖, so the
/// stopping test ‖Δξ‖∞ < tolerance means what it means for Newton. The returned solution then
/// carries the reused factorization, which belongs to a neighbouring state: callers that need
/// the Jacobian at the solution (implicit sensitivities, §9.5 rule 2) check
/// [`FetSolution::jacobian_is_current`] and re-solve by full Newton from it (one iteration).
pub fn solve_with_factor<S: PeriodicSystem + ?Sized>(
    system: &S,
    settings: &FetSettings,
    xi0: &DVector<f64>,
    reuse: Option<Arc<FetFactor>>,
) -> Result<FetSolution, FetError> {
    newton(system, settings, xi0, reuse, true)
}

/// The Newton iteration: full Newton (`chord` false: every iteration assembles and factors),
/// or chord steps on the last factorization while they contract ([`solve_with_factor`]).
fn newton<S: PeriodicSystem + ?Sized>(
    system: &S,
    settings: &FetSettings,
    xi0: &DVector<f64>,
    reuse: Option<Arc<FetFactor>>,
    chord: bool,
) -> Result<FetSolution, FetError> {
    settings.validate()?;
    let n = system.dim();
    if n == 0 {
        return Err(FetError::Dimension {
            what: "system",
            expected: 1,
            found: 0,
        });
    }
    if system.mass().shape() != (n, n) {
        return Err(FetError::Dimension {
            what: "mass rows",
            expected: n,
            found: system.mass().nrows(),
        });
    }
    let nt = settings.time_elements;
    let size = 4 * nt * n;
    if xi0.len() != size {
        return Err(FetError::Dimension {
            what: "initial nodal vector",
            expected: size,
            found: xi0.len(),
        });
    }
    if !all_finite(xi0) {
        return Err(FetError::NonFinite { iteration: 0 });
    }
    let quad = ElementQuadrature::new(nt, settings.gauss_points);
    let mut xi = xi0.clone();
    let mut step = f64::INFINITY;
    // The factorization in use and its dense Jacobian (empty for a reused one).
    let mut factor: Option<(Arc<FetFactor>, DMatrix<f64>)> =
        reuse.map(|f| (f, DMatrix::zeros(0, 0)));
    let mut last_step = f64::INFINITY;
    for it in 1..=settings.max_iterations {
        // `fresh`: the factorization is of the Jacobian at this iterate (a Newton step).
        let (r, fresh) = match &factor {
            Some(_) => (assemble(system, &xi, nt, &quad, false)?.0, false),
            None => {
                let (r, jac) = assemble(system, &xi, nt, &quad, true)?;
                if jac.iter().any(|x| !x.is_finite()) {
                    return Err(FetError::NonFinite { iteration: it });
                }
                let f = FetFactor::new(&jac, n, nt)
                    .ok_or(FetError::SingularJacobian { iteration: it })?;
                factor = Some((Arc::new(f), jac));
                (r, true)
            }
        };
        if !all_finite(&r) {
            return Err(FetError::NonFinite { iteration: it });
        }
        let delta = factor
            .as_ref()
            .and_then(|(f, _)| f.solve(&(-&r)))
            .ok_or(FetError::SingularJacobian { iteration: it })?;
        if !all_finite(&delta) {
            return Err(FetError::SingularJacobian { iteration: it });
        }
        let norm = inf_norm(&delta);
        if !fresh && norm > CHORD_CONTRACTION * last_step {
            // The chord iteration contracts too slowly here: discard this step and take a
            // Newton step from the same iterate.
            factor = None;
            continue;
        }
        xi += &delta;
        step = norm;
        last_step = norm;
        if step < settings.tolerance {
            let Some((f, jac)) = factor.take() else {
                return Err(FetError::SingularJacobian { iteration: it });
            };
            // After a Newton step the Jacobian and residual belong to ξ − Δξ with
            // ‖Δξ‖∞ < tolerance (≤ 1e-8 by validation): the Jacobian at the converged ξ to that
            // accuracy, which is what exact implicit sensitivities need (§9.5 rule 2:
            // re-factorizing is only required when the last update was not negligible).
            let nodes = (0..4 * nt)
                .map(|g| xi.rows(g * n, n).into_owned())
                .collect();
            return Ok(FetSolution {
                time_elements: nt,
                dim: n,
                nodes,
                info: FetInfo {
                    iterations: it,
                    residual_norm: inf_norm(&r),
                    step_norm: step,
                },
                gauss_points: settings.gauss_points,
                jacobian: jac,
                jacobian_current: fresh,
                factor: Some(f),
            });
        }
        if !chord {
            factor = None;
        }
    }
    Err(FetError::NotConverged {
        iterations: settings.max_iterations,
        residual: step,
    })
}

impl FetSolution {
    /// The solution with nodal vector `xi` (node-major) on the discretization of `settings`,
    /// `dim` coordinates per node, without a Jacobian (e.g. a coupled trim's state). A vector of
    /// the wrong length is a dimension error.
    pub fn from_nodal(
        settings: &FetSettings,
        dim: usize,
        xi: &DVector<f64>,
    ) -> Result<FetSolution, FetError> {
        let nt = settings.time_elements;
        if xi.len() != 4 * nt * dim {
            return Err(FetError::Dimension {
                what: "nodal vector",
                expected: 4 * nt * dim,
                found: xi.len(),
            });
        }
        Ok(FetSolution {
            time_elements: nt,
            dim,
            nodes: (0..4 * nt)
                .map(|g| xi.rows(g * dim, dim).into_owned())
                .collect(),
            info: FetInfo {
                iterations: 0,
                residual_norm: f64::NAN,
                step_norm: f64::NAN,
            },
            gauss_points: settings.gauss_points,
            jacobian: DMatrix::zeros(0, 0),
            jacobian_current: false,
            factor: None,
        })
    }

    /// This solution with a (neighbouring state's) factorization and solver statistics.
    pub fn with_factor(mut self, factor: Arc<FetFactor>, info: FetInfo) -> FetSolution {
        self.factor = Some(factor);
        self.jacobian_current = false;
        self.info = info;
        self
    }

    /// Azimuths of the nodes ψ_g = 2πg/(4N_t).
    pub fn node_azimuths(&self) -> Vec<f64> {
        let n_nodes = 4 * self.time_elements;
        (0..n_nodes)
            .map(|g| 2.0 * PI * g as f64 / n_nodes as f64)
            .collect()
    }

    /// The stacked nodal vector ξ (node-major).
    pub fn xi(&self) -> DVector<f64> {
        let n = self.dim;
        let mut xi = DVector::zeros(self.nodes.len() * n);
        for (g, v) in self.nodes.iter().enumerate() {
            xi.rows_mut(g * n, n).copy_from(v);
        }
        xi
    }

    /// The same time discretization with nodal vector `xi` (node-major) and no Jacobian: e.g. a
    /// tangent dξ/dD, whose [`Self::state`] is then (dp/dD, dṗ/dD) since p is linear in ξ.
    pub fn with_nodes(&self, xi: &DVector<f64>) -> FetSolution {
        let n = self.dim;
        FetSolution {
            time_elements: self.time_elements,
            dim: n,
            nodes: (0..self.nodes.len())
                .map(|g| xi.rows(g * n, n).into_owned())
                .collect(),
            info: self.info,
            gauss_points: self.gauss_points,
            jacobian: DMatrix::zeros(0, 0),
            jacobian_current: false,
            factor: None,
        }
    }

    /// The Newton Jacobian J = ∂R/∂ξ of the last Newton iteration (empty if the solve reused a
    /// factorization and took only chord steps).
    pub fn jacobian(&self) -> &DMatrix<f64> {
        &self.jacobian
    }

    /// The factorized Newton Jacobian of the last iteration (`None` for a tangent made by
    /// [`FetSolution::with_nodes`]): of the converged solution when
    /// [`FetSolution::jacobian_is_current`], else a neighbouring state's (chord steps).
    pub fn factor(&self) -> Option<&FetFactor> {
        self.factor.as_deref()
    }

    /// The shared factorization, for reuse by the next solve of a nearby state.
    pub fn shared_factor(&self) -> Option<Arc<FetFactor>> {
        self.factor.clone()
    }

    /// Whether [`FetSolution::jacobian`] and [`FetSolution::factor`] belong to the solution
    /// (to the tolerance of the last Newton update), as exact implicit sensitivities require.
    pub fn jacobian_is_current(&self) -> bool {
        self.jacobian_current
    }

    /// (p, ṗ) at azimuth ψ (any real ψ; wrapped into [0, 2π)). ṗ is taken from the element
    /// to the right at element ends (it may jump there: p is only C⁰).
    pub fn state(&self, psi: f64) -> (DVector<f64>, DVector<f64>) {
        let mut p = DVector::zeros(self.dim);
        let mut pd = DVector::zeros(self.dim);
        self.state_into(psi, &mut p, &mut pd);
        (p, pd)
    }

    /// [`Self::state`] written into `p` and `pd` (resized if needed), bitwise the same: for a
    /// caller that samples the response at many azimuths (the Floquet transition, at every RK4
    /// stage point) without allocating.
    pub fn state_into(&self, psi: f64, p: &mut DVector<f64>, pd: &mut DVector<f64>) {
        let nt = self.time_elements;
        let dpsi = 2.0 * PI / nt as f64;
        let psi = psi.rem_euclid(2.0 * PI);
        let e = ((psi / dpsi).floor() as usize).min(nt - 1);
        let s = ((psi - e as f64 * dpsi) / dpsi).clamp(0.0, 1.0);
        let (h, d) = quartic_shape(s);
        let dh = d.map(|v| v / dpsi);
        for v in [&mut *p, &mut *pd] {
            if v.len() == self.dim {
                v.fill(0.0);
            } else {
                *v = DVector::zeros(self.dim);
            }
        }
        for j in 0..5 {
            let g = global_node(e, j, 4 * nt);
            p.axpy(h[j], &self.nodes[g], 1.0);
            pd.axpy(dh[j], &self.nodes[g], 1.0);
        }
    }

    /// p̈ at ψ by the equation-of-motion route of §5.3: p̈ = M⁻¹ F(ψ, p, ṗ), with p and ṗ from
    /// the shape functions (never d²H/dψ²).
    pub fn acceleration<S: PeriodicSystem + ?Sized>(
        &self,
        system: &S,
        psi: f64,
    ) -> Result<DVector<f64>, FetError> {
        let (p, pd) = self.state(psi);
        let f = system.force_value(psi, &p, &pd);
        if f.len() != self.dim {
            return Err(FetError::Dimension {
                what: "force",
                expected: self.dim,
                found: f.len(),
            });
        }
        let a = system
            .mass()
            .clone()
            .lu()
            .solve(&f)
            .ok_or(FetError::SingularJacobian { iteration: 0 })?;
        if !all_finite(&a) {
            return Err(FetError::NonFinite { iteration: 0 });
        }
        Ok(a)
    }

    /// ∂R/∂D = Σ_e ∫_e Hᵀ ∂F/∂D dψ for a closure `df_dd(ψ, p, ṗ)` returning ∂F/∂D (n × n_d),
    /// evaluated along the converged response with the solver's quadrature.
    pub fn residual_derivative<G>(&self, n_d: usize, df_dd: G) -> Result<DMatrix<f64>, FetError>
    where
        G: Fn(f64, &DVector<f64>, &DVector<f64>) -> DMatrix<f64> + Sync + Send,
    {
        let n = self.dim;
        let nt = self.time_elements;
        let n_nodes = 4 * nt;
        let quad = ElementQuadrature::new(nt, self.gauss_points);
        let xi = self.xi();
        let nq = quad.s.len();
        // ∂F/∂D at every quadrature point, on the pool, accumulated below in element and point
        // order.
        let derivatives = at_quadrature_points(&xi, n, nt, &quad, |psi, p, pd| df_dd(psi, &p, &pd));
        let mut rd = DMatrix::zeros(n_nodes * n, n_d);
        for e in 0..nt {
            for q in 0..nq {
                let (h, w) = (&quad.h[q], quad.w[q]);
                let g = &derivatives[e * nq + q];
                if g.shape() != (n, n_d) {
                    return Err(FetError::Dimension {
                        what: "dF/dD rows",
                        expected: n,
                        found: g.nrows(),
                    });
                }
                for (j, hj) in h.iter().enumerate() {
                    let gj = global_node(e, j, n_nodes);
                    let mut blk = rd.view_mut((gj * n, 0), (n, n_d));
                    blk += g * (w * hj);
                }
            }
        }
        if rd.iter().any(|x| !x.is_finite()) {
            return Err(FetError::NonFinite { iteration: 0 });
        }
        Ok(rd)
    }

    /// Implicit sensitivity of the nodal vector (§9.3): dξ/dD = −J⁻¹ ∂R/∂D, with J the
    /// Jacobian at the converged solution. Rows are node-major like [`FetSolution::xi`];
    /// columns are the n_d design variables.
    pub fn sensitivity<G>(&self, n_d: usize, df_dd: G) -> Result<DMatrix<f64>, FetError>
    where
        G: Fn(f64, &DVector<f64>, &DVector<f64>) -> DMatrix<f64> + Sync + Send,
    {
        if !self.jacobian_current {
            return Err(FetError::StaleJacobian);
        }
        let rd = self.residual_derivative(n_d, df_dd)?;
        let out = self
            .factor()
            .and_then(|f| f.solve_matrix(&(-rd)))
            .ok_or(FetError::SingularJacobian { iteration: 0 })?;
        if out.iter().any(|x| !x.is_finite()) {
            return Err(FetError::NonFinite { iteration: 0 });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_degree_2n_minus_1() {
        // Closed form: ∫_{−1}^{1} x^k dx = 2/(k+1) for even k, 0 for odd; exact up to 2n−1.
        for n in [1, 2, 6, 8, 13] {
            let (x, w) = gauss_legendre(n);
            for k in 0..2 * n {
                let num: f64 = x
                    .iter()
                    .zip(&w)
                    .map(|(xi, wi)| wi * xi.powi(k as i32))
                    .sum();
                let exact = if k % 2 == 0 {
                    2.0 / (k as f64 + 1.0)
                } else {
                    0.0
                };
                assert!((num - exact).abs() < 1e-13, "n={n} k={k}: {num} vs {exact}");
            }
        }
    }

    #[test]
    fn quartic_shapes_are_cardinal_and_sum_to_one() {
        // Lagrange property H_j(s_k) = δ_jk; partition of unity Σ H_j = 1, Σ H_j′ = 0.
        for (k, sk) in [0.0, 0.25, 0.5, 0.75, 1.0].iter().enumerate() {
            let (h, _) = quartic_shape(*sk);
            for (j, hj) in h.iter().enumerate() {
                let expect = if j == k { 1.0 } else { 0.0 };
                assert!((hj - expect).abs() < 1e-14);
            }
        }
        let (h, d) = quartic_shape(0.37);
        assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        assert!(d.iter().sum::<f64>().abs() < 1e-12);
        // Derivative against central differences (step 1e-6, truncation ~1e-11).
        let e = 1e-6;
        let (hp, _) = quartic_shape(0.37 + e);
        let (hm, _) = quartic_shape(0.37 - e);
        for j in 0..5 {
            assert!(((hp[j] - hm[j]) / (2.0 * e) - d[j]).abs() < 1e-8);
        }
    }

    #[test]
    fn settings_validation() {
        let s = FetSettings {
            gauss_points: 3,
            ..Default::default()
        };
        assert!(matches!(
            s.validate(),
            Err(FetError::InvalidSettings {
                field: "gauss_points",
                ..
            })
        ));
    }
}
