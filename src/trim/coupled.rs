//! The coupled trim: the FET response and the trim unknowns iterated together (PHYSICS.md §7.3,
//! §5.4), instead of converging the response at every trim evaluation.
//!
//! Unknowns: the FET nodal vector ξ (4N_t·n) and the trim unknowns x (θ₀, θ_1c, θ_1s, α_s, φ_s, λ);
//! equations: the FET residual R(ξ, x) = 0 and the trim residual r(ξ, x) = 0. With the FET
//! Jacobian J = ∂R/∂ξ factorized once, the response tangent B = dξ/dx|_R=0 = −J⁻¹ ∂R/∂x (∂R/∂x
//! in closed form from the rotor's section tangents) and the total trim Jacobian
//! S = ∂r/∂x + ∂r/∂ξ B (forward differences along (B_k, e_k), h = `perturbation_deg`),
//! one iteration is a block Gauss–Seidel sweep:
//!
//! ```text
//! ξ ← ξ − J⁻¹ R(ξ, x)                 (chord step of the response at fixed x)
//! r = r(ξ, x);  converged if ‖Δξ‖∞ < tol_FET and ‖r‖∞ < tol_trim
//! Δx = −β S⁻¹ r;  x ← x + Δx;  ξ ← ξ + B Δx   (trim step, the response moved with it to first order)
//! ```
//!
//! Each sweep costs one force-only FET residual and one hub-load evaluation. A cold start steps
//! on the coarse trim residual (the quadrature S is built from, [`CoupledProblem::
//! trim_residual_for_jacobian`]) while that is above `coarse_residual_above` (a tolerance far
//! above the two residuals' difference), then on the full one; only the full one is tested for
//! convergence, so the solution is the full residual's. The rotor response is
//! nearly linear in ξ (a chord step contracts the response error about 25-fold on the paper's
//! case), so the sweep converges at the rate set by how much S and B change along the way; if a
//! sweep fails to halve the trim residual after the first two, J, B and S are rebuilt at the
//! current state. The solution is the same as that of the nested iteration
//! ([`super::newton`] around converged responses) — the equations are — only cheaper to reach.

use super::newton::{TrimError, TrimInfo, TrimSettings};
use crate::response::fet_factor::FetFactor;
use nalgebra::{DMatrix, DVector};
use std::sync::Arc;

/// The coupled problem, evaluated by the analysis.
pub trait CoupledProblem {
    type Error;
    /// R(ξ, x) (forces without tangents).
    fn fet_residual(&self, x: &[f64], xi: &DVector<f64>) -> Result<DVector<f64>, Self::Error>;
    /// R(ξ, x) and the factorized J = ∂R/∂ξ.
    fn fet_factor(
        &self,
        x: &[f64],
        xi: &DVector<f64>,
    ) -> Result<(DVector<f64>, FetFactor), Self::Error>;
    /// ∂R/∂x (rows as ξ, one column per trim unknown) if the problem has it in closed form;
    /// `None` lets the iteration take forward differences of R.
    fn fet_control_derivative(
        &self,
        _x: &[f64],
        _xi: &DVector<f64>,
    ) -> Option<Result<DMatrix<f64>, Self::Error>> {
        None
    }
    /// r(ξ, x): the equilibrium and inflow residuals.
    fn trim_residual(&self, x: &[f64], xi: &DVector<f64>) -> Result<Vec<f64>, Self::Error>;
    /// r(ξ, x) as the forward differences of S take it: a problem may evaluate it on a coarser
    /// quadrature than [`Self::trim_residual`] (S only steers the sweeps; every residual they
    /// step on and the convergence test use `trim_residual`). The default is `trim_residual`.
    fn trim_residual_for_jacobian(
        &self,
        x: &[f64],
        xi: &DVector<f64>,
    ) -> Result<Vec<f64>, Self::Error> {
        self.trim_residual(x, xi)
    }
    /// The error for a singular FET Jacobian at a sweep.
    fn singular(&self, iteration: usize) -> Self::Error;
}

/// Where the coupled iteration starts; the optional parts come from a converged neighbour.
#[derive(Debug, Clone)]
pub struct CoupledStart {
    pub x: Vec<f64>,
    pub xi: DVector<f64>,
    pub factor: Option<Arc<FetFactor>>,
    /// dξ/dx (4N_t·n × 6) and S (6 × 6); used only when both are given.
    pub tangents: Option<(DMatrix<f64>, DMatrix<f64>)>,
}

/// The converged coupled state.
#[derive(Debug, Clone)]
pub struct CoupledSolution {
    pub x: Vec<f64>,
    pub xi: DVector<f64>,
    /// The FET factorization last used (of a state near the solution, not at it).
    pub factor: Arc<FetFactor>,
    /// Trim iterations (sweeps), analyses (hub-load evaluations), last residuals.
    pub info: TrimInfo,
    /// ‖Δξ‖∞ of the last response step.
    pub fet_step: f64,
    /// Times J, B and S were built.
    pub rebuilds: usize,
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, a| m.max(a.abs()))
}

fn finite_or<E>(r: Vec<f64>, n: usize, iteration: usize) -> Result<Vec<f64>, TrimError<E>> {
    if r.len() != n || r.iter().any(|v| !v.is_finite()) {
        return Err(TrimError::NonFinite {
            iteration,
            residual: r,
        });
    }
    Ok(r)
}

/// (B, S): the response tangent and the total trim Jacobian.
type Tangents = (DMatrix<f64>, DMatrix<f64>);

/// B = −J⁻¹ ∂R/∂x (∂R/∂x from the problem when it has it, else forward differences) and
/// S = ∂r/∂x + ∂r/∂ξ B by forward differences of [`CoupledProblem::trim_residual_for_jacobian`]
/// along (B_k, e_k), at (ξ, x).
fn tangents<P: CoupledProblem>(
    p: &P,
    factor: &FetFactor,
    x: &[f64],
    xi: &DVector<f64>,
    h: f64,
    iteration: usize,
    evaluations: &mut usize,
) -> Result<Tangents, TrimError<P::Error>> {
    let n = x.len();
    let dr_dx = match p.fet_control_derivative(x, xi) {
        Some(d) => Some(d.map_err(TrimError::Analysis)?),
        None => None,
    };
    let r0 = match dr_dx {
        Some(_) => DVector::zeros(0),
        None => p.fet_residual(x, xi).map_err(TrimError::Analysis)?,
    };
    let t0 = finite_or(
        p.trim_residual_for_jacobian(x, xi)
            .map_err(TrimError::Analysis)?,
        n,
        iteration,
    )?;
    *evaluations += 1;
    let mut b = DMatrix::zeros(xi.len(), n);
    let mut s = DMatrix::zeros(n, n);
    for k in 0..n {
        let mut xk = x.to_vec();
        xk[k] += h;
        let dr = match &dr_dx {
            Some(d) => d.column(k).into_owned(),
            None => (p.fet_residual(&xk, xi).map_err(TrimError::Analysis)? - &r0) / h,
        };
        let bk = factor
            .solve(&(-dr))
            .ok_or_else(|| TrimError::Analysis(p.singular(iteration)))?;
        let xi_k = xi + &bk * h;
        let tk = finite_or(
            p.trim_residual_for_jacobian(&xk, &xi_k)
                .map_err(TrimError::Analysis)?,
            n,
            iteration,
        )?;
        *evaluations += 1;
        for i in 0..n {
            s[(i, k)] = (tk[i] - t0[i]) / h;
        }
        b.set_column(k, &bk);
    }
    Ok((b, s))
}

/// One chord step of the response at fixed x: ξ ← ξ − J⁻¹R(ξ, x); returns ‖Δξ‖∞.
fn chord_step<P: CoupledProblem>(
    p: &P,
    factor: &FetFactor,
    x: &[f64],
    xi: &mut DVector<f64>,
    iteration: usize,
) -> Result<f64, TrimError<P::Error>> {
    let res = p.fet_residual(x, xi).map_err(TrimError::Analysis)?;
    let d = factor
        .solve(&(-res))
        .ok_or_else(|| TrimError::Analysis(p.singular(iteration)))?;
    let step = d.amax();
    *xi += d;
    Ok(step)
}

/// One Newton step of the response at fixed x (assemble, factor, step); returns the factor.
fn newton_step<P: CoupledProblem>(
    p: &P,
    x: &[f64],
    xi: &mut DVector<f64>,
    iteration: usize,
) -> Result<Arc<FetFactor>, TrimError<P::Error>> {
    let (r, f) = p.fet_factor(x, xi).map_err(TrimError::Analysis)?;
    let d = f
        .solve(&(-r))
        .ok_or_else(|| TrimError::Analysis(p.singular(iteration)))?;
    *xi += d;
    Ok(Arc::new(f))
}

/// Where the sweeps are, for the error of an analysis that fails inside them.
#[derive(Debug, Default)]
struct Progress {
    iteration: usize,
    residual: Vec<f64>,
    x: Vec<f64>,
}

/// Solve R = 0, r = 0 from `start` with FET tolerance `fet_tolerance` (on ‖Δξ‖∞) and the trim
/// settings (tolerance on ‖r‖∞, iteration bound, relaxation β, difference step). An analysis
/// error inside the sweeps (e.g. a response that turns non-finite as the trim diverges) comes
/// back as [`TrimError::AnalysisFailed`] with the sweep and the last residuals.
pub fn solve<P: CoupledProblem>(
    p: &P,
    start: CoupledStart,
    settings: &TrimSettings,
    fet_tolerance: f64,
) -> Result<CoupledSolution, TrimError<P::Error>> {
    let mut progress = Progress::default();
    let result = solve_tracked(p, start, settings, fet_tolerance, &mut progress);
    result.map_err(|e| match e {
        TrimError::Analysis(error) => TrimError::AnalysisFailed {
            iteration: progress.iteration,
            residual: progress.residual,
            variables: progress.x,
            error,
        },
        other => other,
    })
}

fn solve_tracked<P: CoupledProblem>(
    p: &P,
    start: CoupledStart,
    settings: &TrimSettings,
    fet_tolerance: f64,
    progress: &mut Progress,
) -> Result<CoupledSolution, TrimError<P::Error>> {
    progress.x = start.x.clone();
    let n = start.x.len();
    let h = settings.perturbation_deg.to_radians();
    let mut x = start.x;
    let mut xi = start.xi;
    let mut evaluations = 0usize;
    let mut rebuilds = 0usize;
    let given = start
        .tangents
        .filter(|(b, s)| b.shape() == (xi.len(), n) && s.shape() == (n, n))
        .filter(|_| !settings.full_newton);
    // Cold: one Newton step of the response at the starting controls.
    let mut factor = match start.factor.filter(|_| !settings.full_newton) {
        Some(f) => f,
        None => newton_step(p, &x, &mut xi, 0)?,
    };
    // A cold start (no neighbour's tangents) steps on the coarse residual while it is large.
    let mut coarse_until = settings.coarse_residual_above.filter(|_| given.is_none());
    let (mut b, mut s) = match given {
        Some(t) => t,
        None => {
            rebuilds += 1;
            tangents(p, &factor, &x, &xi, h, 0, &mut evaluations)?
        }
    };
    let mut last_fet = f64::INFINITY;
    let mut last_r = f64::INFINITY;
    let mut slow_sweeps = 0usize;
    let mut r = vec![f64::INFINITY; n];
    // The previous sweep's trim step and residual, for Broyden's update of S.
    let mut previous: Option<(DVector<f64>, Vec<f64>)> = None;
    for iteration in 0..settings.max_iterations {
        progress.iteration = iteration;
        progress.x.clone_from(&x);
        if r.iter().all(|v| v.is_finite()) {
            progress.residual.clone_from(&r);
        }
        let fet_step = chord_step(p, &factor, &x, &mut xi, iteration)?;
        let mut on_coarse = false;
        if let Some(above) = coarse_until {
            r = finite_or(
                p.trim_residual_for_jacobian(&x, &xi)
                    .map_err(TrimError::Analysis)?,
                n,
                iteration,
            )?;
            evaluations += 1;
            on_coarse = max_abs(&r) > above.max(settings.tolerance);
            if !on_coarse {
                // From here on the full residual. Its difference from the coarse one is not
                // progress or divergence of the sweeps, and Broyden's secant must not span it.
                coarse_until = None;
                previous = None;
                last_r = f64::INFINITY;
                last_fet = f64::INFINITY;
            }
        }
        if !on_coarse {
            r = finite_or(
                p.trim_residual(&x, &xi).map_err(TrimError::Analysis)?,
                n,
                iteration,
            )?;
            evaluations += 1;
        }
        if let Some((dx, r_prev)) = previous.take() {
            // Broyden's "good" update S += (Δr − S Δx) Δxᵀ / (Δxᵀ Δx): the residual change over
            // a sweep measures the total derivative along the step (the response has followed).
            let denom = dx.dot(&dx);
            if denom > 0.0 {
                let dr = DVector::from_iterator(n, r.iter().zip(&r_prev).map(|(a, b)| a - b));
                let corr = (dr - &s * &dx) * dx.transpose() / denom;
                s += corr;
            }
        }
        let r_norm = max_abs(&r);
        if !on_coarse && r_norm < settings.tolerance {
            // The trim is satisfied: finish the response by chord steps at fixed x (each
            // contracts like the FET's own chord iteration), then check r once more there.
            let mut step = fet_step;
            let mut chord_steps = 0;
            while step >= fet_tolerance && chord_steps < settings.max_iterations {
                let next = chord_step(p, &factor, &x, &mut xi, iteration)?;
                chord_steps += 1;
                if next > 0.5 * step {
                    step = next;
                    break;
                }
                step = next;
            }
            if step < fet_tolerance {
                if chord_steps > 0 {
                    r = finite_or(
                        p.trim_residual(&x, &xi).map_err(TrimError::Analysis)?,
                        n,
                        iteration,
                    )?;
                    evaluations += 1;
                }
                if max_abs(&r) < settings.tolerance {
                    return Ok(CoupledSolution {
                        x,
                        xi,
                        factor,
                        info: TrimInfo {
                            iterations: iteration,
                            evaluations,
                            residual: r,
                        },
                        fet_step: step,
                        rebuilds,
                    });
                }
            }
        }
        // Rebuild J, B, S where the sweep stopped contracting (or every sweep for full Newton).
        slow_sweeps = if r_norm > 0.5 * last_r && r_norm > settings.tolerance {
            slow_sweeps + 1
        } else {
            0
        };
        // The response diverging under the chord steps (a factorization from too far away, e.g.
        // another design's) or the trim residual growing: rebuild at once.
        let diverging = iteration >= 1
            && (r_norm > last_r || (fet_step > 4.0 * last_fet && r_norm > 0.1 * last_r));
        last_fet = fet_step;
        if settings.full_newton || diverging || (iteration >= 2 && slow_sweeps >= 2) {
            factor = newton_step(p, &x, &mut xi, iteration)?;
            // The tangents' base point is this state: its trim residual is the one to step on.
            (b, s) = tangents(p, &factor, &x, &xi, h, iteration, &mut evaluations)?;
            r = finite_or(
                p.trim_residual(&x, &xi).map_err(TrimError::Analysis)?,
                n,
                iteration,
            )?;
            evaluations += 1;
            rebuilds += 1;
            slow_sweeps = 0;
            previous = None;
            // The rebuild stepped on the full residual: the coarse phase is over.
            coarse_until = None;
        }
        last_r = max_abs(&r);
        let dx = s
            .clone()
            .lu()
            .solve(&(-DVector::from_column_slice(&r)))
            .ok_or(TrimError::SingularJacobian { iteration })?
            * settings.relaxation;
        for (xk, d) in x.iter_mut().zip(dx.iter()) {
            *xk += d;
        }
        xi += &b * &dx;
        if !settings.full_newton {
            previous = Some((dx, r.clone()));
        }
    }
    Err(TrimError::NotConverged {
        iterations: settings.max_iterations,
        residual: r,
        variables: x,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small coupled problem with a known root: R(ξ, x) = A ξ + 0.05 ξ³ − C x (componentwise
    /// cube, A banded with the FET ring shape for N_t = 1, n = 1 → 4 unknowns) and
    /// r = mean(ξ)·(1, 1) + D x − t. The coupled iteration must reach R = 0, r = 0 to the
    /// tolerances (checked on the returned state by re-evaluating both residuals).
    struct Toy;
    fn a() -> DMatrix<f64> {
        DMatrix::from_row_slice(
            4,
            4,
            &[
                4.0, 1.0, 0.0, 1.0, 1.0, 4.0, 1.0, 0.0, 0.0, 1.0, 4.0, 1.0, 1.0, 0.0, 1.0, 4.0,
            ],
        )
    }
    fn c() -> DMatrix<f64> {
        DMatrix::from_row_slice(4, 2, &[1.0, 0.2, 0.5, -0.3, -0.4, 0.1, 0.3, 0.6])
    }
    impl CoupledProblem for Toy {
        type Error = ();
        fn fet_residual(&self, x: &[f64], xi: &DVector<f64>) -> Result<DVector<f64>, ()> {
            let xv = DVector::from_column_slice(x);
            Ok(a() * xi + xi.map(|v| 0.05 * v * v * v) - c() * xv)
        }
        fn fet_factor(
            &self,
            x: &[f64],
            xi: &DVector<f64>,
        ) -> Result<(DVector<f64>, FetFactor), ()> {
            let j = a() + DMatrix::from_diagonal(&xi.map(|v| 0.15 * v * v));
            Ok((
                self.fet_residual(x, xi)?,
                FetFactor::new(&j, 1, 1).ok_or(())?,
            ))
        }
        fn trim_residual(&self, x: &[f64], xi: &DVector<f64>) -> Result<Vec<f64>, ()> {
            let m = xi.mean();
            Ok(vec![
                m + 2.0 * x[0] + 0.1 * x[1] * x[1] - 0.7,
                m - x[1] + 0.3 * x[0] - 0.2,
            ])
        }
        fn singular(&self, _: usize) {}
    }

    /// The toy problem whose coarse trim residual is off by 1e-4 (a quadrature error far above
    /// the tolerance 1e-6): a cold start steps on it first, yet the returned state must satisfy
    /// the full residual to the tolerance, also when `coarse_residual_above` lies below the
    /// tolerance (the coarse phase then ends at the tolerance, not at that value).
    struct CoarseToy;
    impl CoupledProblem for CoarseToy {
        type Error = ();
        fn fet_residual(&self, x: &[f64], xi: &DVector<f64>) -> Result<DVector<f64>, ()> {
            Toy.fet_residual(x, xi)
        }
        fn fet_factor(
            &self,
            x: &[f64],
            xi: &DVector<f64>,
        ) -> Result<(DVector<f64>, FetFactor), ()> {
            Toy.fet_factor(x, xi)
        }
        fn trim_residual(&self, x: &[f64], xi: &DVector<f64>) -> Result<Vec<f64>, ()> {
            Toy.trim_residual(x, xi)
        }
        fn trim_residual_for_jacobian(&self, x: &[f64], xi: &DVector<f64>) -> Result<Vec<f64>, ()> {
            Ok(Toy.trim_residual(x, xi)?.iter().map(|r| r + 1e-4).collect())
        }
        fn singular(&self, _: usize) {}
    }

    #[test]
    fn coarse_first_sweeps_end_on_the_full_residual() {
        for above in [Some(1e-2), Some(1e-12), None] {
            let settings = TrimSettings {
                coarse_residual_above: above,
                ..TrimSettings::default()
            };
            let start = CoupledStart {
                x: vec![0.0, 0.0],
                xi: DVector::zeros(4),
                factor: None,
                tangents: None,
            };
            let sol = solve(&CoarseToy, start, &settings, 1e-12).unwrap();
            let tr = Toy.trim_residual(&sol.x, &sol.xi).unwrap();
            assert!(max_abs(&tr) < 1e-6, "{above:?}: r = {tr:?}");
            assert!(sol.info.iterations < 20, "{above:?}: {:?}", sol.info);
        }
    }

    /// The toy problem whose FET residual fails (say, turns non-finite) from its fifth
    /// evaluation on: the error must name the sweep it failed in, carry the last trim residuals
    /// evaluated before it and the trim unknowns there, and wrap the analysis' own error.
    struct FailingToy(std::cell::Cell<usize>);
    impl CoupledProblem for FailingToy {
        type Error = &'static str;
        fn fet_residual(&self, x: &[f64], xi: &DVector<f64>) -> Result<DVector<f64>, Self::Error> {
            self.0.set(self.0.get() + 1);
            if self.0.get() >= 5 {
                return Err("non-finite response");
            }
            Toy.fet_residual(x, xi).map_err(|()| "toy residual")
        }
        fn fet_factor(
            &self,
            x: &[f64],
            xi: &DVector<f64>,
        ) -> Result<(DVector<f64>, FetFactor), Self::Error> {
            Toy.fet_factor(x, xi).map_err(|_| "singular")
        }
        fn trim_residual(&self, x: &[f64], xi: &DVector<f64>) -> Result<Vec<f64>, Self::Error> {
            Toy.trim_residual(x, xi).map_err(|()| "toy trim residual")
        }
        fn singular(&self, _: usize) -> Self::Error {
            "singular"
        }
    }

    #[test]
    fn analysis_failure_inside_the_sweeps_reports_the_sweep_and_residuals() {
        let start = CoupledStart {
            x: vec![0.0, 0.0],
            xi: DVector::zeros(4),
            factor: None,
            tangents: None,
        };
        // The toy has ∂R/∂x by differences: evaluations 1–3 build B (base and two columns),
        // 4 is sweep 0's chord step, 5 (sweep 1's) fails.
        let err = solve(
            &FailingToy(Default::default()),
            start,
            &TrimSettings::default(),
            1e-12,
        )
        .unwrap_err();
        match err {
            TrimError::AnalysisFailed {
                iteration,
                residual,
                variables,
                error,
            } => {
                assert_eq!(iteration, 1);
                assert_eq!(error, "non-finite response");
                assert_eq!(residual.len(), 2);
                assert!(residual.iter().all(|r| r.is_finite() && *r != 0.0));
                assert_eq!(variables.len(), 2);
            }
            other => panic!("expected AnalysisFailed, got {other:?}"),
        }
    }

    #[test]
    fn converges_on_nonlinear_toy_problem() {
        let settings = TrimSettings::default();
        let start = CoupledStart {
            x: vec![0.0, 0.0],
            xi: DVector::zeros(4),
            factor: None,
            tangents: None,
        };
        let sol = solve(&Toy, start, &settings, 1e-12).unwrap();
        let rr = Toy.fet_residual(&sol.x, &sol.xi).unwrap();
        let tr = Toy.trim_residual(&sol.x, &sol.xi).unwrap();
        assert!(rr.amax() < 1e-10, "R = {rr}");
        assert!(max_abs(&tr) < 1e-6, "r = {tr:?}");
        assert!(sol.info.iterations < 20, "{:?}", sol.info);
    }
}
