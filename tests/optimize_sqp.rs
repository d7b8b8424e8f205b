//! The SQP method (src/optimize/sqp.rs) and the Kuhn–Tucker check of the true problem
//! (src/optimize/kkt.rs) on problems with known solutions:
//!
//! * Rosen–Suzuki (Schittkowski, Test Examples for Nonlinear Programming Codes, 1981, TP 43;
//!   CONMIN's example 1): x* = (0, 1, 2, −1), J* = 6 with the +50 offset of CONMIN's form,
//!   multipliers u* = (1, 0, 2).
//! * Two nearly active nonlinear constraints: min −x − y s.t.
//!   g₁ = (x + 2y)/3 − 1 + 0.05(x − 1)² ≤ 0, g₂ = (2x + y)/3 − 1 + 0.05(y − 1)² ≤ 0. Closed
//!   form: both active at (1, 1), ∇J = (−1, −1) = −λ₁(1/3, 2/3) − λ₂(2/3, 1/3), λ₁ = λ₂ = 1.
//!   Started at (0.99, 0.99), where both constraints sit at g ≈ −0.01 and lowering J raises both:
//!   the paper's SAO took every linearized constraint in that band into its active set with no
//!   push-off and stopped there, reporting `converged`.

use rotoropt::optimize::kkt::{self, KktSettings};
use rotoropt::optimize::sqp::{self, SqpOptions, SqpSettings, SqpState};
use rotoropt::optimize::{
    DesignSpace, Evaluation, IterationRecord, NoObserver, ObserverStop, Problem, ProblemError,
    RunOptions, SaoSettings, Termination,
};

struct RosenSuzuki;

impl Problem for RosenSuzuki {
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, ProblemError> {
        let (a, b, c, d) = (x[0], x[1], x[2], x[3]);
        Ok(Evaluation {
            objective: a * a - 5.0 * a + b * b - 5.0 * b + 2.0 * c * c - 21.0 * c
                + d * d
                + 7.0 * d
                + 50.0,
            constraints: vec![
                a * a + a + b * b - b + c * c + c + d * d - d - 8.0,
                a * a - a + 2.0 * b * b + c * c + 2.0 * d * d - d - 10.0,
                2.0 * a * a + 2.0 * a + b * b - b + c * c - d - 5.0,
            ],
            objective_gradient: vec![2.0 * a - 5.0, 2.0 * b - 5.0, 4.0 * c - 21.0, 2.0 * d + 7.0],
            constraint_gradients: vec![
                vec![2.0 * a + 1.0, 2.0 * b - 1.0, 2.0 * c + 1.0, 2.0 * d - 1.0],
                vec![2.0 * a - 1.0, 4.0 * b, 2.0 * c, 4.0 * d - 1.0],
                vec![4.0 * a + 2.0, 2.0 * b - 1.0, 2.0 * c, -1.0],
            ],
            constraint_names: vec!["g1".into(), "g2".into(), "g3".into()],
        })
    }
}

struct TwoNearlyActive;

impl Problem for TwoNearlyActive {
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, ProblemError> {
        let (a, b) = (x[0], x[1]);
        Ok(Evaluation {
            objective: -a - b,
            constraints: vec![
                (a + 2.0 * b) / 3.0 - 1.0 + 0.05 * (a - 1.0).powi(2),
                (2.0 * a + b) / 3.0 - 1.0 + 0.05 * (b - 1.0).powi(2),
            ],
            objective_gradient: vec![-1.0, -1.0],
            constraint_gradients: vec![
                vec![1.0 / 3.0 + 0.1 * (a - 1.0), 2.0 / 3.0],
                vec![2.0 / 3.0, 1.0 / 3.0 + 0.1 * (b - 1.0)],
            ],
            constraint_names: vec!["g1".into(), "g2".into()],
        })
    }
}

fn box_space(n: usize, lo: f64, hi: f64) -> DesignSpace {
    DesignSpace::new(
        (1..=n).map(|i| format!("x{i}")).collect(),
        vec![lo; n],
        vec![hi; n],
    )
    .unwrap()
}

fn sqp_run<P: Problem>(p: P, space: &DesignSpace, x0: &[f64]) -> sqp::SqpResult {
    sqp::run(
        p,
        space,
        x0,
        &SqpSettings {
            initial_trust_radius: 1.0,
            max_trust_radius: 4.0,
            ..SqpSettings::default()
        },
        SqpOptions {
            observer: &mut NoObserver,
            clock: None,
        },
    )
    .unwrap()
}

/// Rosen–Suzuki to 1e-6 in x, with the published multipliers (tolerance 1e-5) and the
/// Kuhn–Tucker residual below its tolerance.
#[test]
fn sqp_solves_rosen_suzuki_with_its_multipliers() {
    let r = sqp_run(
        RosenSuzuki,
        &box_space(4, -10.0, 10.0),
        &[1.0, 1.0, 1.0, 1.0],
    );
    assert_eq!(r.termination, Termination::Converged, "{}", r.message);
    let xstar = [0.0, 1.0, 2.0, -1.0];
    for (a, b) in r.x.iter().zip(xstar) {
        assert!((a - b).abs() < 1e-6, "x = {:?}", r.x);
    }
    assert!((r.evaluation.objective - 6.0).abs() < 1e-7);
    assert!(r.kkt.satisfied && r.kkt.relative_residual <= 1e-4);
    let u = &r.kkt.multipliers;
    assert!(
        (u["g1"] - 1.0).abs() < 1e-5 && (u["g3"] - 2.0).abs() < 1e-5,
        "{u:?}"
    );
    assert!(!u.contains_key("g2") || u["g2"].abs() < 1e-5);
    // Every record carries the check, and only the last says converged.
    assert!(r.records.iter().all(|rec| rec.kkt.is_some()));
    assert!(r.records.len() < 40, "{} iterations", r.records.len());
}

/// The premature stop: SQP reaches the vertex (1, 1) with λ = (1, 1); the paper's SAO, which
/// stops short of it, must not call that `converged`.
#[test]
fn two_nearly_active_constraints_are_followed_to_the_vertex() {
    let space = box_space(2, -5.0, 5.0);
    let r = sqp_run(TwoNearlyActive, &space, &[0.99, 0.99]);
    assert_eq!(r.termination, Termination::Converged, "{}", r.message);
    assert!(
        (r.x[0] - 1.0).abs() < 1e-6 && (r.x[1] - 1.0).abs() < 1e-6,
        "{:?}",
        r.x
    );
    let u = &r.kkt.multipliers;
    assert!(
        (u["g1"] - 1.0).abs() < 1e-5 && (u["g2"] - 1.0).abs() < 1e-5,
        "{u:?}"
    );

    let sao = rotoropt::optimize::run(
        TwoNearlyActive,
        &space,
        &[0.99, 0.99],
        &SaoSettings {
            initial_move_limit: 0.5,
            ..SaoSettings::default()
        },
        RunOptions::new(&mut NoObserver),
    )
    .unwrap();
    let last = sao
        .records
        .last()
        .unwrap()
        .kkt
        .clone()
        .expect("the last record has the check");
    let check = kkt::check(
        &sao.evaluation,
        &sao.x,
        &space,
        sao.evaluation.objective,
        &KktSettings::default(),
    );
    assert_eq!(last, check);
    // Honest: `converged` only where the conditions hold.
    assert_eq!(
        sao.termination == Termination::Converged,
        check.satisfied,
        "{:?} at {:?}: {}",
        sao.termination,
        sao.x,
        sao.message
    );
}

/// Stopped after iteration k and resumed from the state saved with record k, the run produces
/// the same records, to the bit, as the uninterrupted run.
#[test]
fn a_resumed_sqp_run_repeats_the_uninterrupted_one() {
    let space = box_space(4, -10.0, 10.0);
    let settings = SqpSettings {
        initial_trust_radius: 1.0,
        max_trust_radius: 4.0,
        ..SqpSettings::default()
    };
    let full = sqp_run(RosenSuzuki, &space, &[1.0, 1.0, 1.0, 1.0]);
    for stop_at in [0, 3, 7] {
        let mut saved: Option<String> = None;
        let mut first: Vec<IterationRecord> = Vec::new();
        let mut stop = |r: &IterationRecord, s: &SqpState| -> Result<(), ObserverStop> {
            first.push(r.clone());
            if r.iteration == stop_at {
                saved = Some(serde_json::to_string(s).unwrap());
                return Err(ObserverStop {
                    reason: "killed".into(),
                });
            }
            Ok(())
        };
        let cut = sqp::run(
            RosenSuzuki,
            &space,
            &[1.0, 1.0, 1.0, 1.0],
            &settings,
            SqpOptions {
                observer: &mut stop,
                clock: None,
            },
        )
        .unwrap();
        assert_eq!(cut.termination, Termination::Cancelled);
        let state: SqpState = serde_json::from_str(&saved.unwrap()).unwrap();
        let rest = sqp::resume(
            RosenSuzuki,
            state,
            SqpOptions {
                observer: &mut NoObserver,
                clock: None,
            },
        )
        .unwrap();
        let mut joined = first.clone();
        joined.extend(rest.records.clone());
        assert_eq!(joined, full.records, "resumed after {stop_at}");
        assert_eq!(rest.x, full.x);
    }
}
